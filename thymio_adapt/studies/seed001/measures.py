"""
Seed 001's measures (Heinerman, Haasdijk & Eiben 2019, sec. 2 and 5) on plain arrays.

Inputs are fitness values, never bags: ``final`` is a sequence of runs, each the fitness of every
individual of the run's final generation (with several robots: all robots' individuals pooled,
as the seed does for Fig. 3); ``curves`` is a (runs × generations) array of *performance*, the
median fitness of a generation's individuals (:func:`performance`).

- quality of a configuration: median over runs of the final generation's performance; ties are
  broken by the higher third quartile of the same per-run values (sec. 5.1); ranking: best first.
- SR: share of runs with an individual of fitness >= 75 % of the maximum observed fitness in the
  final generation. Sec. 2: "75 % of the maximum observed fitness over all runs. The maximum
  observed fitness in all runs is 12, resulting in a good fitness of 9": the maximum is of every
  evaluation (any generation) of every run of the study, so a run whose best came mid-run sets
  it (:func:`max_observed`); the paper's own threshold, 9, is :data:`PAPER_GOOD_THRESHOLD`.
  SRR = SR(robot-to-robot) / SR(individual).
- PF: median over runs of the share of zero-fitness individuals in the final generation;
  PFR = PF(individual) / PF(robot-to-robot).
- LS: area under the median (over runs) performance curve, over generations, divided by the
  rectangle of the curve's maximum over the same span; LSI = LS(robot-to-robot) − LS(individual).
- the correlation of LSI with 2 and with 4 robots over the configurations (sec. 5.3). Both LSIs
  subtract the same 1-robot LS, whose sampling error enters both with the same sign, so their
  Pearson r is positive with no configuration effect at all (:func:`lsi_relation` reports that
  naive r as biased, next to two tests without the shared error: disjoint halves of the 1-robot
  runs as the two baselines, and a permutation null that keeps the shared baseline).
- tests with the run as the unit, one p-value per configuration and group size (corrected over
  the study by the caller): Fisher's exact test of the successful runs, Mann–Whitney's U of the
  runs' zero shares, a permutation test of the LSI over the runs' group labels.
- the number of species a generation holds (its distinct species ids), against the design's
  ``speciesCount`` (sec. 2, Appendix).

Shares are fractions in [0, 1] (the seed prints percentages). A measure that cannot be computed
(a ratio with a zero denominator, an empty or flat curve) is a :class:`Value` with ``value`` None
and a ``reason``, never a number. Quartiles are numpy's default (linear interpolation).
Permutation tests draw from a ``numpy.random.Generator`` seeded by the caller (default 0), so the
same data give the same p-values.

May import numpy and scipy only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Hashable, Mapping, Sequence

import numpy as np
from scipy import integrate as _integrate
from scipy import stats as _st

GOOD_FRACTION = 0.75  # sec. 2: "a fitness equal to or higher than 75 % of the maximum observed"
PAPER_MAX_FITNESS = 12.0  # sec. 2: "The maximum observed fitness in all runs is 12"
PAPER_GOOD_THRESHOLD = GOOD_FRACTION * PAPER_MAX_FITNESS  # sec. 2: "a good fitness of 9 or higher"
PERMUTATIONS = 9999  # permutations of a correlation's permutation test (p resolves 1e-4)
LSI_PERMUTATIONS = 1999  # of the per-comparison LSI test (each draw: two median curves)
BEST_RANKS = range(1, 11)  # sec. 2: best configurations, ranks 1–10
MEDIAN_RANKS = range(21, 31)  # sec. 2: median configurations, ranks 21–30


@dataclass(frozen=True)
class Value:
    """A measure's value, or None with the reason it cannot be computed."""

    value: float | None
    reason: str | None = None

    @property
    def defined(self) -> bool:
        return self.value is not None

    def to_json(self) -> dict[str, Any]:
        return {"value": self.value, "reason": self.reason}

    @staticmethod
    def undefined(reason: str) -> "Value":
        return Value(None, reason)


def _runs(final: Sequence[Sequence[float]], what: str) -> list[np.ndarray]:
    runs = [np.asarray(r, dtype=float).ravel() for r in final]
    if not runs:
        raise ValueError(f"{what}: no runs")
    for i, r in enumerate(runs):
        if r.size == 0:
            raise ValueError(f"{what}: run {i} has no individuals")
        if not np.all(np.isfinite(r)):
            raise ValueError(f"{what}: run {i} has a non-finite fitness")
    return runs


def performance(*fitness: Sequence[float]) -> float:
    """
    Return the performance of a generation.

    The median fitness of its individuals (of all robots given).
    """
    pooled = (
        np.concatenate([np.asarray(f, dtype=float).ravel() for f in fitness])
        if fitness
        else np.array([])
    )
    if pooled.size == 0:
        raise ValueError("performance of a generation without individuals")
    return float(np.median(pooled))


# ------------------------------------------------------------------ quality and ranking


@dataclass(frozen=True)
class Quality:
    """
    Quality of a configuration (median of the runs' final performance).

    With the quartiles of the same values (Fig. 2's interquartile range; q3 breaks ties in the
    ranking).
    """

    median: float
    q1: float
    q3: float
    n_runs: int

    def to_json(self) -> dict[str, Any]:
        return {"median": self.median, "q1": self.q1, "q3": self.q3, "n_runs": self.n_runs}


def quality(final: Sequence[Sequence[float]]) -> Quality:
    """:class:`Quality` of one configuration from its runs' final-generation fitness."""
    perf = np.array([np.median(r) for r in _runs(final, "quality")])
    q1, med, q3 = np.percentile(perf, [25.0, 50.0, 75.0])
    return Quality(float(med), float(q1), float(q3), int(perf.size))


def id_key(c: Hashable) -> tuple:
    """Sort key for configuration ids: numbers numerically, before any other id (by text)."""
    if isinstance(c, (int, float, np.integer, np.floating)) and not isinstance(c, bool):
        return (0, float(c), "")
    return (1, 0.0, str(c))


def rank_configurations(qualities: Mapping[Hashable, Quality]) -> list[Hashable]:
    """
    Return the configuration ids, rank 1 (highest quality) first; equal medians: higher q3 first.

    Still equal: by id (so the order is deterministic).
    """
    return sorted(qualities, key=lambda c: (-qualities[c].median, -qualities[c].q3, id_key(c)))


def select_groups(ranking: Sequence[Hashable]) -> dict[str, list[Hashable]]:
    """Return the seed's best (ranks 1–10) and median (ranks 21–30) configurations of a ranking."""
    if len(ranking) < MEDIAN_RANKS[-1]:
        raise ValueError(
            f"need at least {MEDIAN_RANKS[-1]} ranked configurations, got {len(ranking)}"
        )
    return {
        "best": [ranking[r - 1] for r in BEST_RANKS],
        "median": [ranking[r - 1] for r in MEDIAN_RANKS],
    }


# ------------------------------------------------------------------ performance: SR, PF


def max_observed(*studies: Sequence[Sequence[float]]) -> float:
    """
    Return the maximum fitness over every run given (each argument: one experiment's runs).

    Pass each run's fitness of *every* evaluation (or its maximum), not only its final
    generation: sec. 2 takes "the maximum observed fitness over all runs", and its 12 is over all
    runs and generations.
    """
    values = [float(np.max(r)) for final in studies for r in _runs(final, "max_observed")]
    return max(values)


def good_threshold(max_fitness: float, fraction: float = GOOD_FRACTION) -> float:
    """Return the threshold: a *good* fitness is >= this (the seed: 75 % of 12 = 9)."""
    if not (math.isfinite(max_fitness) and max_fitness >= 0):
        raise ValueError(f"max_fitness must be a finite number >= 0, got {max_fitness}")
    if not 0.0 < fraction <= 1.0:
        raise ValueError(f"fraction must lie in (0, 1], got {fraction}")
    return fraction * max_fitness


def success_rate(final: Sequence[Sequence[float]], threshold: float) -> float:
    """SR: share of runs whose final generation has an individual with fitness >= ``threshold``."""
    runs = _runs(final, "success_rate")
    return float(np.mean([bool(np.any(r >= threshold)) for r in runs]))


def population_failure(final: Sequence[Sequence[float]]) -> float:
    """PF: median over runs of the share of individuals with fitness 0 in the final generation."""
    runs = _runs(final, "population_failure")
    return float(np.median([np.mean(r == 0.0) for r in runs]))


def _ratio(num: float, den: float, what: str, den_name: str) -> Value:
    if den == 0.0:
        both = " and so is the numerator" if num == 0.0 else ""
        return Value.undefined(f"{what} undefined: {den_name} is 0{both}")
    return Value(float(num / den))


def success_rate_ratio(sr_r2r: float, sr_individual: float) -> Value:
    """
    SRR = SR(robot-to-robot) / SR(individual).

    > 1: more successful runs with robot-to-robot learning. Undefined when the individual-learning
    SR is 0 (the seed's configuration 29).
    """
    return _ratio(sr_r2r, sr_individual, "SRR", "the individual-learning SR")


def population_failure_ratio(pf_individual: float, pf_r2r: float) -> Value:
    """
    PFR = PF(individual) / PF(robot-to-robot).

    > 1: fewer failing individuals with robot-to-robot learning. Undefined when the robot-to-robot
    PF is 0.
    """
    return _ratio(pf_individual, pf_r2r, "PFR", "the robot-to-robot PF")


# ------------------------------------------------------------------ learning speed: LS, LSI


def median_curve(curves) -> np.ndarray:
    """Median over runs (rows) of the performance per generation (columns)."""
    m = np.asarray(curves, dtype=float)
    if m.ndim != 2 or m.shape[0] == 0 or m.shape[1] == 0:
        raise ValueError(
            f"curves must be a non-empty (runs × generations) array, got shape {m.shape}"
        )
    if not np.all(np.isfinite(m)):
        raise ValueError("curves hold a non-finite performance")
    return np.median(m, axis=0)


def learning_speed(curves, generations: Sequence[float] | None = None) -> Value:
    """
    Return LS, the normalised area under the median performance curve.

    LS: trapezoidal area under the median performance curve divided by the area of the rectangle
    max(median curve) × (last − first generation); in [0, 1].

    ``generations`` are the x positions (default 0, 1, …). Undefined with fewer than two
    generations or when the median curve is 0 throughout (no rectangle to normalise by).
    """
    med = median_curve(curves)
    x = (
        np.arange(med.size, dtype=float)
        if generations is None
        else np.asarray(generations, dtype=float)
    )
    if x.shape != med.shape:
        raise ValueError(f"generations has {x.size} entries, the curves {med.size}")
    if med.size < 2:
        return Value.undefined("LS undefined: fewer than two generations")
    if np.any(np.diff(x) <= 0):
        raise ValueError("generations must increase strictly")
    top = float(med.max())
    if top <= 0.0:
        return Value.undefined("LS undefined: the median performance is 0 in every generation")
    area = float(_integrate.trapezoid(med, x))
    return Value(area / (top * float(x[-1] - x[0])))


def learning_speed_increase(ls_r2r: Value, ls_individual: Value) -> Value:
    """LSI = LS(robot-to-robot) − LS(individual); > 0: faster learning with robot-to-robot."""
    for v, who in ((ls_r2r, "robot-to-robot"), (ls_individual, "individual-learning")):
        if not v.defined:
            return Value.undefined(f"LSI undefined: {who} LS is undefined ({v.reason})")
    return Value(float(ls_r2r.value - ls_individual.value))


@dataclass(frozen=True)
class Correlation:
    """
    Pearson's r over the configurations where both values are defined, df = n − 2.

    ``p_value``: the t-test of r (None where that test is not valid); ``p_permutation``: the
    two-sided p-value of a permutation null (``permutations`` draws), when one was run.
    """

    r: float | None
    p_value: float | None
    n: int
    reason: str | None = None
    p_permutation: float | None = None
    permutations: int = 0

    def to_json(self) -> dict[str, Any]:
        return {
            "r": self.r,
            "p_value": self.p_value,
            "p_permutation": self.p_permutation,
            "permutations": self.permutations,
            "n": self.n,
            "df": max(self.n - 2, 0),
            "reason": self.reason,
        }


def _val(v) -> float | None:
    return v.value if isinstance(v, Value) else v


def _paired(lsi_a: Mapping, lsi_b: Mapping) -> tuple[list, np.ndarray, np.ndarray]:
    keys = sorted(
        (k for k in lsi_a if k in lsi_b and _val(lsi_a[k]) is not None
         and _val(lsi_b[k]) is not None),
        key=id_key,
    )
    a = np.array([_val(lsi_a[k]) for k in keys], dtype=float)
    b = np.array([_val(lsi_b[k]) for k in keys], dtype=float)
    return keys, a, b


def _pearson(a: np.ndarray, b: np.ndarray) -> Correlation:
    if a.size < 3:
        return Correlation(
            None, None, int(a.size), "fewer than three configurations with both LSI defined"
        )
    if np.ptp(a) == 0 or np.ptp(b) == 0:
        return Correlation(None, None, int(a.size), "an LSI series is constant")
    res = _st.pearsonr(a, b)
    return Correlation(float(res.statistic), float(res.pvalue), int(a.size))


def lsi_correlation(
    lsi_a: Mapping[Hashable, Value | float | None], lsi_b: Mapping[Hashable, Value | float | None]
) -> Correlation:
    """
    Pearson correlation of the LSI with one group size (e.g. 2 robots) against another (4).

    Paired by configuration; configurations with an undefined LSI in either are left out. The
    t-test's p-value assumes independent series: with both LSIs taken against the same 1-robot
    runs it is biased (see :func:`lsi_relation`).
    """
    _, a, b = _paired(lsi_a, lsi_b)
    return _pearson(a, b)


def _pearson_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pearson's r of each row of ``a`` with the same row of ``b`` (NaN where one is flat)."""
    a = a - a.mean(axis=-1, keepdims=True)
    b = b - b.mean(axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return (a * b).sum(axis=-1) / np.sqrt((a * a).sum(axis=-1) * (b * b).sum(axis=-1))


def permutation_p(observed: float, null: np.ndarray) -> float:
    """
    Two-sided p-value of ``observed`` against draws of its null distribution.

    Twice the smaller tail, each counted with the observed value itself ((1 + k) / (1 + N)), at
    most 1; NaN draws (an undefined statistic) are left out. The null need not be centred on 0.
    """
    null = np.asarray(null, dtype=float)
    null = null[np.isfinite(null)]
    n = null.size
    upper = (1 + int(np.sum(null >= observed))) / (n + 1)
    lower = (1 + int(np.sum(null <= observed))) / (n + 1)
    return float(min(1.0, 2.0 * min(upper, lower)))


def _permuted(values: np.ndarray, permutations: int, rng: np.random.Generator) -> np.ndarray:
    """``permutations`` independent permutations of ``values``, one per row."""
    return rng.permuted(np.broadcast_to(values, (permutations, values.size)), axis=1)


def split_halves(n_runs: int) -> tuple[np.ndarray, np.ndarray]:
    """
    Return two disjoint halves of ``n_runs`` runs: positions 0, 2, 4, … and 1, 3, 5, ….

    Fixed by position, never by outcome, so each half is a random sample of the runs (their seeds
    are independent).
    """
    if n_runs < 2:
        raise ValueError(f"splitting the 1-robot runs in two needs at least 2 runs, got {n_runs}")
    idx = np.arange(n_runs)
    return idx[0::2], idx[1::2]


@dataclass(frozen=True)
class LsiRelation:
    """
    The relation of the LSI with two group sizes over the configurations, three ways.

    ``naive``: the paper's Pearson r of LSI(a) vs LSI(b), both against all 1-robot runs, with its
    t-test: biased (the baseline's error is shared). ``split``: LSI(a) against one half of the
    1-robot runs, LSI(b) against the other half (:func:`split_halves`), so no error is shared;
    its t-test and a pairing-permutation p-value are valid. ``shared``: the naive r against a
    null that keeps the shared baseline (LS(a) and LS(b) permuted over the configurations,
    independently, the 1-robot LS fixed). ``lsi_split``: the split LSIs per configuration.
    """

    sizes: tuple[int, int]
    naive: Correlation
    split: Correlation
    shared: Correlation
    lsi_split: dict[int, dict[Hashable, Value]]

    def to_json(self) -> dict[str, Any]:
        a, b = self.sizes
        return {
            "sizes": list(self.sizes),
            "naive": {
                **self.naive.to_json(),
                "biased": True,
                "method": f"Pearson r of LSI({a}) and LSI({b}), both minus the LS of all 1-robot "
                "runs, t-test; biased: the baseline's sampling error enters both with the same "
                "sign, so r > 0 and p small without any configuration effect",
            },
            "split_baseline": {
                **self.split.to_json(),
                "biased": False,
                "method": f"Pearson r of LSI({a}) against the 1-robot runs at even positions "
                f"(bag-path order) and LSI({b}) against those at odd positions (disjoint "
                "halves, no shared error); t-test and a two-sided permutation test of the "
                "pairing of configurations",
            },
            "shared_baseline_permutation": {
                **self.shared.to_json(),
                "biased": False,
                "method": f"the naive r against a permutation null that keeps the shared "
                f"baseline: LS({a}) and LS({b}) permuted over the configurations independently, "
                "the 1-robot LS fixed; two-sided (twice the smaller tail); no t-test",
            },
        }


def lsi_relation(
    curves: Mapping[Hashable, Mapping[int, Any]],
    sizes: tuple[int, int] = (2, 4),
    permutations: int = PERMUTATIONS,
    seed: int = 0,
) -> LsiRelation:
    """
    Return the :class:`LsiRelation` of LSI(``sizes[0]``) and LSI(``sizes[1]``).

    ``curves``: configuration → {group size → (runs × generations) performance}; a configuration
    counts where 1 robot and both sizes are present (and, for the split, at least 2 1-robot runs).
    """
    a, b = sizes
    rng = np.random.default_rng(seed)
    ls: dict[int, dict[Hashable, Value]] = {1: {}, a: {}, b: {}}
    split: dict[int, dict[Hashable, Value]] = {a: {}, b: {}}
    for c, by_size in curves.items():
        if not all(k in by_size for k in (1, a, b)):
            continue
        for k in (1, a, b):
            ls[k][c] = learning_speed(by_size[k])
        base = np.asarray(by_size[1], dtype=float)
        if base.shape[0] >= 2:
            half_a, half_b = split_halves(base.shape[0])
            split[a][c] = learning_speed_increase(ls[a][c], learning_speed(base[half_a]))
            split[b][c] = learning_speed_increase(ls[b][c], learning_speed(base[half_b]))
    naive_a = {c: learning_speed_increase(ls[a][c], ls[1][c]) for c in ls[1]}
    naive_b = {c: learning_speed_increase(ls[b][c], ls[1][c]) for c in ls[1]}
    naive = lsi_correlation(naive_a, naive_b)

    _, xa, xb = _paired(split[a], split[b])
    sp = _pearson(xa, xb)
    if sp.r is not None:
        null = _pearson_rows(np.broadcast_to(xa, (permutations, xa.size)),
                             _permuted(xb, permutations, rng))
        sp = Correlation(sp.r, sp.p_value, sp.n, None, permutation_p(sp.r, null), permutations)

    keys = [c for c in ls[1] if all(ls[k][c].defined for k in (1, a, b))]
    keys.sort(key=id_key)
    l1, la, lb = (np.array([ls[k][c].value for c in keys], dtype=float) for k in (1, a, b))
    shared = Correlation(naive.r, None, naive.n, naive.reason)
    if naive.r is not None and len(keys) == naive.n:
        null = _pearson_rows(
            _permuted(la, permutations, rng) - l1, _permuted(lb, permutations, rng) - l1
        )
        shared = Correlation(
            naive.r, None, naive.n, None, permutation_p(naive.r, null), permutations
        )
    return LsiRelation((a, b), naive, sp, shared, split)


def late_increase(curves, fraction: float = 0.95) -> float:
    """
    Return the increase of the median performance over the last part of the budget.

    Increase of the median performance from ``fraction`` of the budget to its end (the seed's
    convergence check, sec. 5.1: median 0 over the 50 configurations).
    """
    med = median_curve(curves)
    i = min(int(math.floor(fraction * (med.size - 1) + 1e-9)), med.size - 1)
    return float(med[-1] - med[i])


# ------------------------------------------------------------------ Fig. 3 order


def strip_order(final: Sequence[Sequence[float]]) -> list[np.ndarray]:
    """
    Fig. 3's layout.

    Runs sorted by the sum of their individuals' fitness (ascending, ties by input order), each
    run's individuals sorted by fitness (ascending).
    """
    runs = _runs(final, "strip_order")
    order = sorted(range(len(runs)), key=lambda i: (float(runs[i].sum()), i))
    return [np.sort(runs[i]) for i in order]


# ------------------------------------------------------------------ species


def species_per_generation(generation, species, robot=None) -> np.ndarray:
    """
    Return the number of species each generation holds: its records' distinct species ids.

    ``generation``, ``species`` (and ``robot``): one entry per evaluation record; generations
    must be 0..G−1. With several robots (each speciates its own population) the count is the
    mean over the robots of each robot's distinct ids.
    """
    g = np.asarray(generation, dtype=np.int64).ravel()
    sp = np.asarray(species, dtype=np.int64).ravel()
    r = np.zeros_like(g) if robot is None else np.asarray(robot, dtype=np.int64).ravel()
    if not g.size == sp.size == r.size:
        raise ValueError("generation, species and robot need one entry per record")
    if g.size == 0:
        raise ValueError("species_per_generation: no records")
    gens = np.unique(g)
    if not np.array_equal(gens, np.arange(gens.size)):
        raise ValueError(f"generations are not 0..{gens.size - 1}")
    distinct = np.unique(np.stack([g, r, sp], axis=1), axis=0)
    robots = np.unique(np.stack([g, r], axis=1), axis=0)
    return np.bincount(distinct[:, 0], minlength=gens.size) / np.bincount(
        robots[:, 0], minlength=gens.size
    )


SPECIES_COUNT_MEDIAN = (
    "per run: the number of distinct species ids among the records of each generation (mean "
    "over robots with several), median over the second half of the generations (the last "
    "ceil(G/2) of G); then the median over the runs"
)


def species_count_median(runs: Sequence[Sequence[float]]) -> float:
    """
    Return the typical number of species of a configuration's runs (:data:`SPECIES_COUNT_MEDIAN`).

    ``runs``: per run the species count per generation (:func:`species_per_generation`). The
    second half skips the first generations, where the adaptive threshold has not yet moved the
    count towards the target.
    """
    per_run = []
    for i, counts in enumerate(runs):
        x = np.asarray(counts, dtype=float).ravel()
        if x.size == 0:
            raise ValueError(f"species_count_median: run {i} has no generations")
        per_run.append(float(np.median(x[x.size // 2:])))
    if not per_run:
        raise ValueError("species_count_median: no runs")
    return float(np.median(per_run))


# ------------------------------------------------------------------ tests, run as the unit


def success_test(
    individual: Sequence[Sequence[float]], r2r: Sequence[Sequence[float]], threshold: float
) -> float:
    """Fisher's exact two-sided p-value of successful vs failed runs, individual vs r2r."""
    s_i = sum(bool(np.any(r >= threshold)) for r in _runs(individual, "success_test"))
    s_r = sum(bool(np.any(r >= threshold)) for r in _runs(r2r, "success_test"))
    table = [[s_i, len(individual) - s_i], [s_r, len(r2r) - s_r]]
    return float(_st.fisher_exact(table).pvalue)


def failure_test(
    individual: Sequence[Sequence[float]], r2r: Sequence[Sequence[float]]
) -> float:
    """Mann–Whitney U two-sided p-value of the runs' shares of zero-fitness individuals."""
    z_i = [float(np.mean(r == 0.0)) for r in _runs(individual, "failure_test")]
    z_r = [float(np.mean(r == 0.0)) for r in _runs(r2r, "failure_test")]
    return float(_st.mannwhitneyu(z_i, z_r, alternative="two-sided").pvalue)


def _ls_rows(med: np.ndarray) -> np.ndarray:
    """LS of each row of a (draws × generations) array of median curves (NaN: undefined)."""
    top = med.max(axis=1)
    area = _integrate.trapezoid(med, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(top > 0.0, area / (top * (med.shape[1] - 1)), np.nan)


def lsi_test(
    curves_individual, curves_r2r, permutations: int = LSI_PERMUTATIONS, seed: int = 0
) -> float | None:
    """
    Permutation p-value of the LSI: the runs' group labels (1 robot / k robots) permuted.

    Both groups' curves are cut to their common length (equal in the design: the same
    evaluations per generation). None when the LSI itself is undefined or there is one
    generation.
    """
    ci, cr = (np.asarray(c, dtype=float) for c in (curves_individual, curves_r2r))
    g = min(ci.shape[1], cr.shape[1])
    if g < 2:
        return None
    pooled = np.concatenate([ci[:, :g], cr[:, :g]])
    n_i = ci.shape[0]
    observed = _ls_rows(np.median(pooled[n_i:], axis=0)[None]) - _ls_rows(
        np.median(pooled[:n_i], axis=0)[None]
    )
    if not np.isfinite(observed[0]):
        return None
    rng = np.random.default_rng(seed)
    chunk = max(1, 2_000_000 // pooled.size)  # draws per batch: at most ~16 MB of curves
    null = []
    for start in range(0, permutations, chunk):
        m = min(chunk, permutations - start)
        order = _permuted(np.arange(pooled.shape[0]), m, rng)
        draws = pooled[order]  # (m, runs, generations)
        ls_i = _ls_rows(np.median(draws[:, :n_i], axis=1))
        ls_r = _ls_rows(np.median(draws[:, n_i:], axis=1))
        null.append(ls_r - ls_i)
    return permutation_p(float(observed[0]), np.concatenate(null))


# ------------------------------------------------------------------ one comparison


def compare(
    individual: Sequence[Sequence[float]],
    r2r: Sequence[Sequence[float]],
    threshold: float,
    curves_individual=None,
    curves_r2r=None,
    tests: bool = False,
    permutations: int = LSI_PERMUTATIONS,
) -> dict[str, Any]:
    """
    Every measure of one configuration and group size.

    SR, PF (and LS when curves are given) of both experiments and their SRR, PFR, LSI, as
    JSON-ready values; SR and SRR also at the paper's threshold 9 (``sr_at_9``, ``srr_at_9``).
    ``tests``: the uncorrected p-values of the run-level tests (``p_values``: SR, SR at 9, PF,
    LSI; None where a test cannot run).
    """
    sr_i, sr_r = success_rate(individual, threshold), success_rate(r2r, threshold)
    s9_i = success_rate(individual, PAPER_GOOD_THRESHOLD)
    s9_r = success_rate(r2r, PAPER_GOOD_THRESHOLD)
    pf_i, pf_r = population_failure(individual), population_failure(r2r)
    out: dict[str, Any] = {
        "good_threshold": threshold,
        "SR_individual": sr_i,
        "SR_r2r": sr_r,
        "SRR": success_rate_ratio(sr_r, sr_i).to_json(),
        "sr_at_9": {"individual": s9_i, "r2r": s9_r},
        "srr_at_9": success_rate_ratio(s9_r, s9_i).to_json(),
        "PF_individual": pf_i,
        "PF_r2r": pf_r,
        "PFR": population_failure_ratio(pf_i, pf_r).to_json(),
    }
    have_curves = curves_individual is not None and curves_r2r is not None
    if have_curves:
        ls_i, ls_r = learning_speed(curves_individual), learning_speed(curves_r2r)
        out.update(
            {
                "LS_individual": ls_i.to_json(),
                "LS_r2r": ls_r.to_json(),
                "LSI": learning_speed_increase(ls_r, ls_i).to_json(),
            }
        )
    if tests:
        out["p_values"] = {
            "SR": success_test(individual, r2r, threshold),
            "sr_at_9": success_test(individual, r2r, PAPER_GOOD_THRESHOLD),
            "PF": failure_test(individual, r2r),
            "LSI": (
                lsi_test(curves_individual, curves_r2r, permutations) if have_curves else None
            ),
        }
    return out


__all__ = [
    "BEST_RANKS",
    "Correlation",
    "GOOD_FRACTION",
    "LSI_PERMUTATIONS",
    "LsiRelation",
    "MEDIAN_RANKS",
    "PAPER_GOOD_THRESHOLD",
    "PAPER_MAX_FITNESS",
    "PERMUTATIONS",
    "SPECIES_COUNT_MEDIAN",
    "Quality",
    "Value",
    "compare",
    "failure_test",
    "good_threshold",
    "id_key",
    "late_increase",
    "learning_speed",
    "learning_speed_increase",
    "lsi_correlation",
    "lsi_relation",
    "lsi_test",
    "max_observed",
    "median_curve",
    "performance",
    "permutation_p",
    "population_failure",
    "population_failure_ratio",
    "quality",
    "rank_configurations",
    "select_groups",
    "species_count_median",
    "species_per_generation",
    "split_halves",
    "strip_order",
    "success_rate",
    "success_rate_ratio",
    "success_test",
]
