"""
Aggregate per-run measures into per-variant statistics and write ``summary.json``.

All numbers are plain JSON types; NaN/undefined values (e.g. a CI from one repetition) are
``null``. Keys are sorted when written, so the same bags always give a byte-identical file.

Confidence bands are t-intervals clipped to each metric's range (:data:`METRICS`); pairwise
Welch tests of the final fitness are corrected for multiple comparisons (Holm by default, or
Benjamini–Hochberg) and a variant is called ``better`` only when its corrected p < ``ALPHA``.

Trends over generations (active sensors, agreement) take the run as the unit: each run's
least-squares slope over the generations, then per variant the mean slope with its t-interval and
a one-sample t-test against 0 (``<metric>_slope``), and ``trend_comparisons``: Welch's test of the
per-run slopes of every evolution variant against each neutral control (tournament of one: no
selection) and of social against individual learning, corrected per metric. Robots within a run
interact and a generation repeats robots, so pooling robots × generations (``<metric>_fit``, kept
as a description) would overstate the evidence.
"""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from thymio_adapt.records import N_SENSORS, StepKind
from thymio_adapt.analysis.labels import ROLES, unique_labels, variant_role
from thymio_adapt.analysis.metrics import RunMetrics
from thymio_adapt.analysis.stats import (
    CORRECTIONS,
    Correction,
    Metric,
    adjust_pvalues,
    mean_ci,
    mean_ci_columns,
    one_sample_test,
    trend,
    welch_test,
)

LEVEL = 0.9
ALPHA = 0.05
SCHEMA_VERSION = 3

#: the measures with a trend over generations
TREND_METRICS = ("active_sensors", "agreement")

#: The range of every summarised quantity; bands are clipped to it.
METRICS: dict[str, Metric] = {
    "fitness": Metric(
        "fitness", -1.0, 1.0, "current_fitness / max_fitness (backwards driving scores below 0)"
    ),
    "active_sensors": Metric(
        "active_sensors", 0.0, float(N_SENSORS), "active sensors per individual"
    ),
    "agreement": Metric(
        "agreement", 0.0, float(N_SENSORS), "sensors with the same status on all robots"
    ),
}


def num(x) -> float | None:
    """float, or None for NaN/inf/None."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def ci_pair(low, high) -> list[float] | None:
    lo, hi = num(low), num(high)
    return None if lo is None or hi is None else [lo, hi]


def _fit(x: Sequence[float], y: Sequence[float]) -> dict[str, Any]:
    """
    Least-squares line through all robots × generations × runs: a description, not a test.

    Slope, intercept, r, and linregress's p-value, which treats the pooled points as independent
    (they are not); the trend test is :func:`slope_summary`.
    """
    t = trend(x, y)
    return {
        "slope": num(t.slope),
        "intercept": num(t.intercept),
        "r": num(t.r),
        "p_value_pooled": num(t.p_value),
        "stderr": num(t.stderr),
        "n": t.n,
        "method": "scipy.stats.linregress over pooled points (descriptive; the test is "
                  "<metric>_slope)",
    }


def run_slope(generations: Sequence[int], values: Sequence[float]) -> float | None:
    """One run's least-squares slope of ``values`` over ``generations``; None below 2 of them."""
    if len(generations) < 2:
        return None
    return num(trend(generations, values).slope)


def slope_summary(per_run: Sequence[float | None]) -> dict[str, Any]:
    """
    Per-variant trend with the run as the unit.

    Mean of the per-run slopes, its 90 % t-interval, and the one-sample t-test against 0 (its
    ``p_adjusted`` and ``direction`` are filled in over the family of variants by
    :func:`trend_tests`).
    """
    slopes = [s for s in per_run if s is not None]
    m, lo, hi = mean_ci(slopes, LEVEL) if slopes else (math.nan, math.nan, math.nan)
    t, p = one_sample_test(slopes)
    return {
        "mean": num(m),
        "ci90": ci_pair(lo, hi),
        "per_run": [num(s) for s in per_run],
        "n": len(slopes),
        "t": num(t),
        "p_value": num(p),
        "method": "per-run least-squares slope per generation; one-sample t-test of the runs' "
                  "slopes against 0",
    }


def variant_summary(runs: list[RunMetrics], lifetime: int | None = None) -> dict[str, Any]:
    """
    Statistics of one variant; each run is one repetition.

    The mean curve uses the evaluation indices that every run has; ``final_fitness`` of a run is
    its curve's last value (mean over its survivors at its last common evaluation).
    """
    if not runs:
        raise ValueError("variant without runs")
    n = len(runs)
    fit_b = METRICS["fitness"].bounds
    finals = [r.final_fitness for r in runs]
    fmean, flo, fhi = mean_ci(finals, LEVEL, fit_b)

    evals = sorted(set.intersection(*(set(r.evaluations) for r in runs)))
    if evals:
        lookups = [dict(zip(r.evaluations, r.curve)) for r in runs]
        mat = np.array([[lk[k] for k in evals] for lk in lookups])
        cmean, clo, chi = mean_ci_columns(mat, LEVEL, fit_b)
    else:
        cmean = clo = chi = np.array([])

    out: dict[str, Any] = {
        "n": n,
        "bags": [r.bag for r in runs],
        "evolution": all(r.evolution for r in runs),
        "final_fitness_mean": num(fmean),
        "final_fitness_ci90": ci_pair(flo, fhi),
        "final_fitness_per_run": [num(f) for f in finals],
        "final_evaluation_per_run": [int(r.evaluations[-1]) for r in runs],
        "evaluations": [int(k) for k in evals],
        "mean_curve": [num(v) for v in cmean],
        "curve_ci90_low": [num(v) for v in clo],
        "curve_ci90_high": [num(v) for v in chi],
        "robots_per_run": [len(r.survivors) for r in runs],
        "dropped_robots": [list(r.dropped) for r in runs],
        "lifetime": lifetime,
    }

    # evolution: per complete generation shared by all runs
    gens: list[int] = []
    if out["evolution"]:
        gens = sorted(set.intersection(*(set(r.generations) for r in runs)))
    gf_mean, gf_ci, as_mean, as_ci, as_n, ag_mean, ag_ci = [], [], [], [], [], [], []
    as_x: list[float] = []
    as_y: list[float] = []
    ag_x: list[float] = []
    ag_y: list[float] = []
    # each run's series over the generations, for its slope
    as_runs: list[list[float]] = [[] for _ in runs]
    ag_runs: list[list[float]] = [[] for _ in runs]
    for g in gens:
        idx = [r.generations.index(g) for r in runs]
        m, lo, hi = mean_ci([r.generation_fitness[i] for r, i in zip(runs, idx)], LEVEL, fit_b)
        gf_mean.append(num(m))
        gf_ci.append(ci_pair(lo, hi))
        counts = [c for r, i in zip(runs, idx) for c in r.active_sensors[i]]
        run_means = [float(np.mean(r.active_sensors[i])) for r, i in zip(runs, idx)]
        m, lo, hi = mean_ci(run_means, LEVEL, METRICS["active_sensors"].bounds)
        as_mean.append(num(m))
        as_ci.append(ci_pair(lo, hi))
        as_n.append(len(counts))
        as_x += [g] * len(counts)
        as_y += counts
        agr = [r.agreement[i] for r, i in zip(runs, idx)]
        for series, value in zip(as_runs, run_means):
            series.append(value)
        for series, value in zip(ag_runs, agr):
            series.append(value)
        m, lo, hi = mean_ci(agr, LEVEL, METRICS["agreement"].bounds)
        ag_mean.append(num(m))
        ag_ci.append(ci_pair(lo, hi))
        ag_x += [g] * len(agr)
        ag_y += agr
    out.update(
        {
            "generations": gens,
            "generation_fitness_mean": gf_mean,
            "generation_fitness_ci90": gf_ci,
            "active_sensors_mean": as_mean,
            "active_sensors_ci90": as_ci,
            "active_sensors_n": as_n,
            "active_sensors_fit": _fit(as_x, as_y),
            "active_sensors_slope": slope_summary([run_slope(gens, s) for s in as_runs]),
            "agreement_mean": ag_mean,
            "agreement_ci90": ag_ci,
            "agreement_fit": _fit(ag_x, ag_y),
            "agreement_slope": slope_summary([run_slope(gens, s) for s in ag_runs]),
        }
    )

    steps = {k.name: sum(r.step_counts.get(k.name, 0) for r in runs) for k in StepKind}
    acc = {k.name: sum(r.accepted_counts.get(k.name, 0) for r in runs) for k in StepKind}
    out["step_counts"] = steps
    out["acceptance_rate"] = {
        k: (acc[k] / steps[k] if steps[k] else None)
        for k in (StepKind.INDIVIDUAL.name, StepKind.SOCIAL.name)
    }
    out["rejected_messages"] = int(sum(r.rejected_messages for r in runs))
    out["rejected_messages_per_run"] = [int(r.rejected_messages) for r in runs]
    out["broadcasts"] = {
        "genome": int(sum(r.genome_broadcasts for r in runs)),
        "memome": int(sum(r.memome_broadcasts for r in runs)),
    }
    return out


def correct(rows: list[dict[str, Any]], correction: Correction) -> list[dict[str, Any]]:
    """
    Correct the ``p_value`` of ``rows`` as one family, in place; return the rows.

    Sets ``p_adjusted``, ``correction`` and ``significant`` (corrected p < ``ALPHA``).
    """
    adjusted = adjust_pvalues(
        [math.nan if r["p_value"] is None else r["p_value"] for r in rows], correction
    )
    for row, padj in zip(rows, adjusted):
        row["p_adjusted"] = num(padj)
        row["correction"] = correction
        row["significant"] = row["p_adjusted"] is not None and row["p_adjusted"] < ALPHA
    return rows


def comparisons(
    variants: dict[str, dict[str, Any]], correction: Correction = "holm"
) -> list[dict[str, Any]]:
    """
    Every pair of variants (names in sorted order).

    Means, difference, Welch's t and p-value of the final fitness (null unless both have n >= 2),
    the p-value corrected over the family of all pairs that could be tested (``correction``: holm
    or bh), and ``better``: the variant with the higher mean only when the corrected p < ALPHA,
    else null (``higher_mean`` says which mean is higher regardless).
    """
    rows = []
    for a, b in itertools.combinations(sorted(variants), 2):
        va, vb = variants[a], variants[b]
        fa = [x for x in va["final_fitness_per_run"] if x is not None]
        fb = [x for x in vb["final_fitness_per_run"] if x is not None]
        t, p = welch_test(fa, fb) if len(fa) >= 2 and len(fb) >= 2 else (math.nan, math.nan)
        ma, mb = va["final_fitness_mean"], vb["final_fitness_mean"]
        diff = None if ma is None or mb is None else ma - mb
        rows.append(
            {
                "a": a,
                "b": b,
                "n_a": va["n"],
                "n_b": vb["n"],
                "mean_a": ma,
                "mean_b": mb,
                "difference": diff,
                "higher_mean": None if diff is None or diff == 0 else (a if diff > 0 else b),
                "welch_t": num(t),
                "p_value": num(p),
            }
        )
    correct(rows, correction)
    for row in rows:
        row["better"] = row["higher_mean"] if row["significant"] else None
    return rows


def trend_tests(
    variants: dict[str, dict[str, Any]],
    roles: dict[str, str | None],
    correction: Correction = "holm",
) -> list[dict[str, Any]]:
    """
    Correct each variant's slope test and compare slopes between variants.

    Per metric, the one-sample tests of all variants are one family (their ``p_adjusted`` and
    ``direction`` are set in place), and the comparisons another: every non-neutral evolution
    variant against each neutral control, and every social-learning variant against each
    individual-learning one (Welch's test of the per-run slopes). Returns the comparison rows.
    """
    rows: list[dict[str, Any]] = []
    neutral, il, sl = ([n for n in sorted(roles) if roles[n] == r] for r in ROLES)
    pairs = [(a, b, "against the neutral control") for a in il + sl for b in neutral]
    pairs += [(a, b, "social against individual learning") for a in sl for b in il]
    for metric in TREND_METRICS:
        key = f"{metric}_slope"
        for entry in correct([variants[n][key] for n in sorted(variants) if key in variants[n]],
                             correction):
            entry["direction"] = (
                ("rises" if entry["mean"] > 0 else "falls") if entry["significant"] else
                "no significant trend"
            )
        family = []
        for a, b, kind in pairs:
            if key not in variants[a] or key not in variants[b]:
                continue
            sa = [x for x in variants[a][key]["per_run"] if x is not None]
            sb = [x for x in variants[b][key]["per_run"] if x is not None]
            t, p = welch_test(sa, sb)
            ma, mb = variants[a][key]["mean"], variants[b][key]["mean"]
            family.append(
                {
                    "metric": metric,
                    "comparison": kind,
                    "a": a,
                    "b": b,
                    "slope_a": ma,
                    "slope_b": mb,
                    "difference": None if ma is None or mb is None else ma - mb,
                    "welch_t": num(t),
                    "p_value": num(p),
                }
            )
        rows += correct(family, correction)
    return rows


def ranking(variants: dict[str, dict[str, Any]]) -> list[str]:
    """Variant names by final fitness, best first (ties and undefined means by name)."""

    def key(name):
        m = variants[name]["final_fitness_mean"]
        return (m is None, -(m or 0.0), name)

    return sorted(variants, key=key)


def build_summary(
    per_variant: dict[str, list[RunMetrics]],
    lifetimes: dict[str, int | None] | None = None,
    skipped: list[dict[str, str]] | None = None,
    configs: dict[str, Any] | None = None,
    correction: Correction = "holm",
) -> dict[str, Any]:
    """
    Build the whole summary.

    ``configs`` (variant name → one of its run configurations) gives the readable labels; without
    it a variant's label is its name.
    """
    if correction not in CORRECTIONS:
        raise ValueError(f"correction must be one of {', '.join(CORRECTIONS)}, got {correction!r}")
    lifetimes = lifetimes or {}
    variants = {
        name: variant_summary(runs, lifetimes.get(name))
        for name, runs in sorted(per_variant.items())
    }
    labels = unique_labels({name: (configs or {}).get(name) for name in variants})
    for name, v in variants.items():
        v["label"] = labels[name]
    rows = comparisons(variants, correction)
    roles = {name: variant_role((configs or {}).get(name)) for name in variants}
    for name, v in variants.items():
        v["role"] = roles[name]
    trend_rows = trend_tests(variants, roles, correction)
    return {
        "schema_version": SCHEMA_VERSION,
        "confidence_level": LEVEL,
        "fitness": "mean over surviving robots of current_fitness / max_fitness",
        "metric_ranges": {k: [m.low, m.high] for k, m in sorted(METRICS.items())},
        "multiple_comparisons": {
            "test": "Welch's two-sided t-test of the final fitness, every pair of variants",
            "correction": {
                "holm": "Holm-Bonferroni (step-down)",
                "bh": "Benjamini-Hochberg (scipy.stats.false_discovery_control)",
            }[correction],
            "family_size": sum(1 for r in rows if r["p_value"] is not None),
            "alpha": ALPHA,
        },
        "variants": variants,
        "ranking": ranking(variants),
        "comparisons": rows,
        "trend_comparisons": trend_rows,
        "trend_tests": {
            "unit": "run (per-run least-squares slope over the generations all runs completed)",
            "slope_test": "one-sample t-test of the per-run slopes against 0, corrected per "
                          "metric over the variants",
            "comparisons": "Welch's t-test of per-run slopes: each evolution variant against "
                           "each neutral control (tournament of one), social against individual "
                           "learning; corrected per metric",
        },
        "skipped": sorted(skipped or [], key=lambda s: (s.get("path", ""), s.get("error", ""))),
    }


def dumps(summary: dict[str, Any]) -> str:
    return json.dumps(summary, indent=2, sort_keys=True, allow_nan=False) + "\n"


def write_summary(summary: dict[str, Any], out_dir: str | Path) -> Path:
    path = Path(out_dir) / "summary.json"
    path.write_text(dumps(summary))
    return path
