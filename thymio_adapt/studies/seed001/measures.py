"""
Seed 001's measures (Heinerman, Haasdijk & Eiben 2019, sec. 2 and 5) on plain arrays.

Inputs are fitness values, never bags: ``final`` is a sequence of runs, each the fitness of every
individual of the run's final generation (with several robots: all robots' individuals pooled,
as the seed does for Fig. 3); ``curves`` is a (runs × generations) array of *performance*, the
median fitness of a generation's individuals (:func:`performance`).

- quality of a configuration: median over runs of the final generation's performance; ties are
  broken by the higher third quartile of the same per-run values (sec. 5.1); ranking: best first.
- SR: share of runs with an individual of fitness >= 75 % of the maximum observed fitness (over
  all runs of the study) in the final generation; SRR = SR(robot-to-robot) / SR(individual).
- PF: median over runs of the share of zero-fitness individuals in the final generation;
  PFR = PF(individual) / PF(robot-to-robot).
- LS: area under the median (over runs) performance curve, over generations, divided by the
  rectangle of the curve's maximum over the same span; LSI = LS(robot-to-robot) − LS(individual).
- the Pearson correlation of LSI with 2 and with 4 robots over the configurations.

Shares are fractions in [0, 1] (the seed prints percentages). A measure that cannot be computed
(a ratio with a zero denominator, an empty or flat curve) is a :class:`Value` with ``value`` None
and a ``reason``, never a number. Quartiles are numpy's default (linear interpolation).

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

    With the quartiles of the same values (Fig. 2's interquartile range; q3 breaks ties in the
    ranking).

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
    """Maximum fitness over every run given (each argument: one experiment's runs)."""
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
    """Pearson's r over the configurations where both values are defined, df = n − 2."""

    r: float | None
    p_value: float | None
    n: int
    reason: str | None = None

    def to_json(self) -> dict[str, Any]:
        return {
            "r": self.r,
            "p_value": self.p_value,
            "n": self.n,
            "df": max(self.n - 2, 0),
            "reason": self.reason,
        }


def lsi_correlation(
    lsi_a: Mapping[Hashable, Value | float | None], lsi_b: Mapping[Hashable, Value | float | None]
) -> Correlation:
    """
    Pearson correlation of the LSI with one group size (e.g. 2 robots) against another (4).

    Paired by configuration; configurations with an undefined LSI in either are left out.
    """

    def val(v):
        return v.value if isinstance(v, Value) else v

    keys = sorted(
        (
            k
            for k in lsi_a
            if k in lsi_b and val(lsi_a[k]) is not None and val(lsi_b[k]) is not None
        ),
        key=id_key,
    )
    a = np.array([val(lsi_a[k]) for k in keys], dtype=float)
    b = np.array([val(lsi_b[k]) for k in keys], dtype=float)
    if a.size < 3:
        return Correlation(
            None, None, int(a.size), "fewer than three configurations with both LSI defined"
        )
    if np.ptp(a) == 0 or np.ptp(b) == 0:
        return Correlation(None, None, int(a.size), "an LSI series is constant")
    res = _st.pearsonr(a, b)
    return Correlation(float(res.statistic), float(res.pvalue), int(a.size))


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


# ------------------------------------------------------------------ one comparison


def compare(
    individual: Sequence[Sequence[float]],
    r2r: Sequence[Sequence[float]],
    threshold: float,
    curves_individual=None,
    curves_r2r=None,
) -> dict[str, Any]:
    """
    Every measure of one configuration and group size.

    SR, PF (and LS when curves are given) of both experiments and their SRR, PFR, LSI, as
    JSON-ready values.
    """
    sr_i, sr_r = success_rate(individual, threshold), success_rate(r2r, threshold)
    pf_i, pf_r = population_failure(individual), population_failure(r2r)
    out: dict[str, Any] = {
        "good_threshold": threshold,
        "SR_individual": sr_i,
        "SR_r2r": sr_r,
        "SRR": success_rate_ratio(sr_r, sr_i).to_json(),
        "PF_individual": pf_i,
        "PF_r2r": pf_r,
        "PFR": population_failure_ratio(pf_i, pf_r).to_json(),
    }
    if curves_individual is not None and curves_r2r is not None:
        ls_i, ls_r = learning_speed(curves_individual), learning_speed(curves_r2r)
        out.update(
            {
                "LS_individual": ls_i.to_json(),
                "LS_r2r": ls_r.to_json(),
                "LSI": learning_speed_increase(ls_r, ls_i).to_json(),
            }
        )
    return out


__all__ = [
    "BEST_RANKS",
    "Correlation",
    "GOOD_FRACTION",
    "MEDIAN_RANKS",
    "Quality",
    "Value",
    "compare",
    "good_threshold",
    "id_key",
    "late_increase",
    "learning_speed",
    "learning_speed_increase",
    "lsi_correlation",
    "max_observed",
    "median_curve",
    "performance",
    "population_failure",
    "population_failure_ratio",
    "quality",
    "rank_configurations",
    "select_groups",
    "strip_order",
    "success_rate",
    "success_rate_ratio",
]
