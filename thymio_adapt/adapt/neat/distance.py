"""
NEAT4J's compatibility δ, compiled: one genome's chromosome as one array, a walk per pair.

Why compiled: speciation compares every genome with species representatives until one is
compatible (:func:`first_compatible`, up to one pair per genome and species each generation);
each genome is packed once (:func:`pack`, cached on the genome) and a pair is one compiled walk.

What the walk is: ``NEATSpecieManager.compatibilityScore`` (NEATSpecieManager.java:15-78), line
for line. It was written for chromosomes sorted by innovation number, and NEAT4J's are not (an
add-node puts the new node, with a new number, in the split link's slot), so its counts are not
the textbook ones: a gene out of order makes the walk count the other genome's genes after it as
disjoint and its own as excess; when the longer genome runs out first, the shorter one's genes
beyond it are not counted at all; N is the longer genome's gene count, pins included; W̄ divides
the matching links' weight differences by all matches, the node genes (pins too) among them.
``test/adapt/neat/test_neat4j_replay.py`` checks it against the seed's own class (cases replayed
with a JDK by ``tools/neat4j_replay.py``).

Layout of a packed genome (float64; integers are exact): gene count n, then the n innovation
numbers in chromosome order (pins first), then the n weights (NaN for a node gene).

May import numpy, numba and :mod:`thymio_adapt.numba_cache`.
"""

from __future__ import annotations

import numpy as np

from thymio_adapt.numba_cache import ensure_cache_dir

ensure_cache_dir()

from numba import njit  # noqa: E402

HEAD = 1


def pack(labels, weights) -> np.ndarray:
    """Pack a chromosome: its innovation numbers in order and its weights (None: a node gene)."""
    n = len(labels)
    out = np.empty(HEAD + 2 * n, dtype=np.float64)
    out[0] = n
    out[HEAD:HEAD + n] = labels
    out[HEAD + n:] = [np.nan if w is None else w for w in weights]
    return out


@njit(cache=True, error_model="numpy", _nrt=False)
def compatibility(a, b, c_excess, c_disjoint, c_weight):
    """
    Return δ of applicant ``a`` and representative ``b`` (packed), as NEAT4J computes it.

    ``NEATSpecieManager.compatibilityScore`` step by step (see the module docstring).
    """
    la = int(a[0])
    lb = int(b[0])
    n = la if la > lb else lb
    i = 0
    j = 0
    a_ended = False
    b_ended = False
    disjoint = 0
    excess = 0
    wsum = 0.0
    while True:
        x = a[HEAD + i]
        y = b[HEAD + j]
        if x == y:
            wa = a[HEAD + la + i]
            wb = b[HEAD + lb + j]
            if wa == wa and wb == wb:  # both links
                wsum += abs(wa - wb)
            i += 1
            j += 1
        elif x > y:
            if not b_ended:
                j += 1
                disjoint += 1
            else:
                i += 1
                excess += 1
        else:
            if not a_ended:
                i += 1
                disjoint += 1
            else:
                j += 1
                excess += 1
        if i == n or j == n:
            break
        if i == la:
            i = 0
            a_ended = True
        elif j == lb:
            j = 0
            b_ended = True
    matched = n - disjoint - excess
    w_bar = 0.0 if matched == 0 else wsum / matched
    return c_excess * excess / n + c_disjoint * disjoint / n + c_weight * w_bar


@njit(cache=True, error_model="numpy", _nrt=False)
def _first_compatible(flat, off, n_old, thresholds, rep_fitness, fitness, c_excess, c_disjoint,
                      c_weight, threshold, rep_row, rep_fit, thr, new_rep, slot):
    """Fill ``slot`` and ``new_rep`` (see :func:`first_compatible`); return the slot count."""
    n_pop = off.shape[0] - 1 - n_old
    for s in range(n_old):
        rep_row[s] = s
        thr[s] = thresholds[s]
        rep_fit[s] = rep_fitness[s]
        new_rep[s] = -1
    n_slots = n_old
    for g in range(n_pop):
        row = n_old + g
        b = flat[off[row]:off[row + 1]]
        found = -1
        for s in range(n_slots):
            r = rep_row[s]
            d = compatibility(b, flat[off[r]:off[r + 1]], c_excess, c_disjoint, c_weight)
            if d < thr[s]:
                found = s
                break
        if found < 0:
            found = n_slots
            n_slots += 1
            thr[found] = threshold
            rep_fit[found] = fitness[g]
            rep_row[found] = row
            new_rep[found] = g
        elif fitness[g] > rep_fit[found]:
            rep_fit[found] = fitness[g]
            rep_row[found] = row
            new_rep[found] = g
        slot[g] = found
    return n_slots


def first_compatible(flat, off, thresholds, rep_fitness, fitness, c_excess, c_disjoint, c_weight,
                     threshold):
    """
    Run the seed's speciation pass (``NEATGeneticAlgorithm.speciatePopulation``), compiled.

    Packed genome k is ``flat[off[k]:off[k + 1]]``: first the representatives of the species
    already listed (in list order, with their own ``thresholds`` and the ``rep_fitness`` they were
    taken with), then the population in its order (with its ``fitness``). Each genome joins the
    first species whose representative is closer than that species' threshold
    (``NEATSpecie.isCompatable``: δ < threshold), and becomes its representative when strictly
    fitter than it (``Specie.addSpecieMember``), so later genomes are compared with it; a genome
    compatible with none founds a species at the end of the list with ``threshold``.

    Returns (slot, new_rep): every genome's species slot (listed species first, then new ones in
    the order they were founded) and, per slot, the population index of its final
    representative, or -1 where the listed representative stays.
    """
    n_old = len(thresholds)
    n_pop = len(off) - 1 - n_old
    n = n_old + n_pop
    rep_row = np.empty(n, np.int64)
    new_rep = np.empty(n, np.int64)
    slot = np.empty(n_pop, np.int64)
    rep_fit = np.empty(n)
    thr = np.empty(n)
    n_slots = _first_compatible(
        flat, off, n_old, np.asarray(thresholds, np.float64),
        np.asarray(rep_fitness, np.float64), np.asarray(fitness, np.float64),
        float(c_excess), float(c_disjoint), float(c_weight), float(threshold),
        rep_row, rep_fit, thr, new_rep, slot,
    )
    return slot, new_rep[:n_slots]


__all__ = ["compatibility", "first_compatible", "pack"]
