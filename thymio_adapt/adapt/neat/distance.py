"""
NEAT's compatibility distance, compiled: one genome's genes as one sorted array, a merge per pair.

Why: speciation compares every genome with every species representative (about 225 pairs per
generation at a population of 20, 10 species), and the dictionary-and-set version cost about
6 us a pair, half of NEAT's time in a 20 000-evaluation run. Here each genome is packed once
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


@njit(cache=True, error_model="numpy")
def assign_species(flat, off, n_old, c_excess, c_disjoint, c_weight, threshold):
    """
    ``DefaultSpeciesSet.speciate``'s two passes over packed genomes, compiled.

    Packed genome k is ``flat[off[k]:off[k + 1]]``: first the ``n_old`` species' representatives
    (ascending species id), then the population (ascending genome key). Pass 1: each species'
    new representative is the first genome, in the order of those not yet taken, closest to its
    old one. Pass 2: every other genome in key order joins the first closest representative
    (old species first, then new ones in creation order) nearer than ``threshold``, else founds a
    new species. Returns (rep, assign, pairs, dists): the population index of every species
    slot's representative (old species, then new), every genome's slot, and the (rep, genome)
    pairs measured with their distances (rep < 0: old representative -1 - rep), or ``rep`` empty
    when there are more old species than genomes.
    """
    n_pop = off.shape[0] - 1 - n_old
    free = np.arange(n_pop)
    n_free = n_pop
    rep = np.empty(n_old + n_pop, np.int64)
    assign = np.full(n_pop, -1, np.int64)
    pairs = np.empty((n_old * n_pop + n_pop * (n_old + n_pop), 2), np.int64)
    dists = np.empty(pairs.shape[0])
    n_pairs = 0
    for s in range(n_old):
        if n_free == 0:
            return rep[:0], assign, pairs[:0], dists[:0]
        a = flat[off[s]:off[s + 1]]
        best = -1
        best_d = 0.0
        for t in range(n_free):
            g = free[t] + n_old
            d = compatibility(a, flat[off[g]:off[g + 1]], c_excess, c_disjoint, c_weight)
            pairs[n_pairs, 0] = -1 - s
            pairs[n_pairs, 1] = free[t]
            dists[n_pairs] = d
            n_pairs += 1
            if best < 0 or d < best_d:
                best = t
                best_d = d
        rep[s] = free[best]
        assign[free[best]] = s
        for t in range(best, n_free - 1):
            free[t] = free[t + 1]
        n_free -= 1
    n_slots = n_old
    for t in range(n_free):
        g = free[t]
        b = flat[off[g + n_old]:off[g + n_old + 1]]
        best = -1
        best_d = 0.0
        for slot in range(n_slots):
            r = rep[slot] + n_old
            d = compatibility(flat[off[r]:off[r + 1]], b, c_excess, c_disjoint, c_weight)
            pairs[n_pairs, 0] = rep[slot]
            pairs[n_pairs, 1] = g
            dists[n_pairs] = d
            n_pairs += 1
            if d < threshold and (best < 0 or d < best_d):
                best = slot
                best_d = d
        if best >= 0:
            assign[g] = best
        else:
            rep[n_slots] = g
            assign[g] = n_slots
            n_slots += 1
    return rep[:n_slots].copy(), assign, pairs[:n_pairs].copy(), dists[:n_pairs].copy()


__all__ = ["assign_species", "compatibility", "pack"]
