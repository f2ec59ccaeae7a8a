"""
NEAT's compatibility distance, compiled: one genome's genes as one sorted array, a merge per pair.

Why: speciation compares every genome with species representatives until one is compatible
(:func:`first_compatible`, up to one pair per genome and species each generation), and the
dictionary-and-set version cost about 6 us a pair, with the Python loop around it a large share
of NEAT's time in a 20 000-evaluation run. Here each genome is packed once
(:func:`pack`, cached on the genome) and a pair is one compiled merge over the two sorted
innovation lists (0.6 us). The formula is :meth:`~.genome.SeedGenome.distance`'s; only the
order in which the weight differences of matching genes are added differs (ascending innovation
number instead of a set's order), so values agree to rounding (tested against the reference
formula).

Layout of a packed genome (float64; integers are exact): connection count c, hidden-node count h,
gene count (connections + nodes), largest number (innovation or hidden id, -1 if none), then the
c innovation numbers ascending, their c weights, the h hidden-node ids ascending.

May import numpy, numba and :mod:`thymio_adapt.numba_cache`.
"""

from __future__ import annotations

import numpy as np

from thymio_adapt.numba_cache import ensure_cache_dir

ensure_cache_dir()

from numba import njit  # noqa: E402

HEAD = 4


def pack(weights: dict, hidden, n_genes: int) -> np.ndarray:
    """Pack ``{innovation: weight}``, the hidden node ids and the gene count (see the layout)."""
    inn = sorted(weights)
    hid = sorted(hidden)
    top = max(inn[-1] if inn else -1, hid[-1] if hid else -1)
    return np.array(
        [len(inn), len(hid), n_genes, top] + inn + [weights[k] for k in inn] + hid,
        dtype=np.float64,
    )


@njit(cache=True, error_model="numpy", _nrt=False)
def _beyond(a, start, n, top):
    """How many of the n ascending values a[start:start+n] exceed top."""
    k = 0
    for j in range(n - 1, -1, -1):
        if a[start + j] > top:
            k += 1
        else:
            break
    return k


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def _matches(a, oa, na, wa, b, ob, nb, wb):
    """
    Count the values a[oa:oa+na] and b[ob:ob+nb] (both ascending) share, by a merge.

    With weight offsets ``wa``, ``wb`` >= 0 also the sum of |a[wa+i] - b[wb+j]| over the matches,
    in ascending order; else 0.
    """
    i = 0
    j = 0
    m = 0
    wsum = 0.0
    while i < na and j < nb:
        x = a[oa + i]
        y = b[ob + j]
        if x == y:
            if wa >= 0:
                wsum += abs(a[wa + i] - b[wb + j])
            m += 1
            i += 1
            j += 1
        elif x < y:
            i += 1
        else:
            j += 1
    return m, wsum


@njit(cache=True, error_model="numpy", _nrt=False)
def compatibility(a, b, c_excess, c_disjoint, c_weight):
    """Return the compatibility δ of two packed genomes (``SeedGenome.distance``'s formula)."""
    ca = int(a[0])
    ha = int(a[1])
    cb = int(b[0])
    hb = int(b[1])
    top_a = a[3]
    top_b = b[3]
    # matching connection genes (with their weight differences), then shared hidden nodes
    m, wsum = _matches(a, HEAD, ca, HEAD + ca, b, HEAD, cb, HEAD + cb)
    oa = HEAD + 2 * ca
    ob = HEAD + 2 * cb
    shared, _ = _matches(a, oa, ha, -1, b, ob, hb, -1)
    beyond = (
        _beyond(a, HEAD, ca, top_b)
        + _beyond(b, HEAD, cb, top_a)
        + _beyond(a, oa, ha, top_b)
        + _beyond(b, ob, hb, top_a)
    )
    unmatched = (ca - m) + (cb - m) + (ha - shared) + (hb - shared)
    w_bar = wsum / m if m > 0 else 0.0
    n = max(a[2], b[2], 1.0)
    return c_excess * beyond / n + c_disjoint * (unmatched - beyond) / n + c_weight * w_bar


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
