"""Aggregate per-run measures into per-variant statistics and write ``summary.json``.

All numbers are plain JSON types; NaN/undefined values (e.g. a CI from one repetition) are
``null``. Keys are sorted when written, so the same bags always give a byte-identical file.
"""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..records import StepKind
from .metrics import RunMetrics
from .stats import linear_fit, mean_ci, mean_ci_columns, welch_test

LEVEL = 0.9
SCHEMA_VERSION = 1


def num(x) -> float | None:
    """float, or None for NaN/inf/None."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _ci_pair(low, high) -> list[float] | None:
    lo, hi = num(low), num(high)
    return None if lo is None or hi is None else [lo, hi]


def _fit(x: Sequence[float], y: Sequence[float]) -> dict[str, float | None]:
    slope, intercept = linear_fit(x, y)
    return {"slope": num(slope), "intercept": num(intercept)}


def variant_summary(runs: list[RunMetrics], lifetime: int | None = None) -> dict[str, Any]:
    """Statistics of one variant; each run is one repetition.

    The mean curve uses the evaluation indices that every run has; ``final_fitness`` of a run is
    its curve's last value (mean over its survivors at its last common evaluation).
    """
    if not runs:
        raise ValueError("variant without runs")
    n = len(runs)
    finals = [r.final_fitness for r in runs]
    fmean, flo, fhi = mean_ci(finals, LEVEL)

    evals = sorted(set.intersection(*(set(r.evaluations) for r in runs)))
    if evals:
        lookups = [dict(zip(r.evaluations, r.curve)) for r in runs]
        mat = np.array([[lk[k] for k in evals] for lk in lookups])
        cmean, clo, chi = mean_ci_columns(mat, LEVEL)
    else:
        cmean = clo = chi = np.array([])

    out: dict[str, Any] = {
        "n": n,
        "bags": [r.bag for r in runs],
        "evolution": all(r.evolution for r in runs),
        "final_fitness_mean": num(fmean),
        "final_fitness_ci90": _ci_pair(flo, fhi),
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
    for g in gens:
        idx = [r.generations.index(g) for r in runs]
        m, lo, hi = mean_ci([r.generation_fitness[i] for r, i in zip(runs, idx)], LEVEL)
        gf_mean.append(num(m))
        gf_ci.append(_ci_pair(lo, hi))
        counts = [c for r, i in zip(runs, idx) for c in r.active_sensors[i]]
        m, lo, hi = mean_ci(counts, LEVEL)
        as_mean.append(num(m))
        as_ci.append(_ci_pair(lo, hi))
        as_n.append(len(counts))
        as_x += [g] * len(counts)
        as_y += counts
        agr = [r.agreement[i] for r, i in zip(runs, idx)]
        m, lo, hi = mean_ci(agr, LEVEL)
        ag_mean.append(num(m))
        ag_ci.append(_ci_pair(lo, hi))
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
            "agreement_mean": ag_mean,
            "agreement_ci90": ag_ci,
            "agreement_fit": _fit(ag_x, ag_y),
        }
    )

    steps = {k.name: sum(r.step_counts.get(k.name, 0) for r in runs) for k in StepKind}
    acc = {k.name: sum(r.accepted_counts.get(k.name, 0) for r in runs) for k in StepKind}
    out["step_counts"] = steps
    out["acceptance_rate"] = {
        k: (acc[k] / steps[k] if steps[k] else None) for k in (StepKind.INDIVIDUAL.name, StepKind.SOCIAL.name)
    }
    out["rejected_messages"] = int(sum(r.rejected_messages for r in runs))
    out["rejected_messages_per_run"] = [int(r.rejected_messages) for r in runs]
    out["broadcasts"] = {
        "genome": int(sum(r.genome_broadcasts for r in runs)),
        "memome": int(sum(r.memome_broadcasts for r in runs)),
    }
    return out


def comparisons(variants: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    """Every pair of variants (names in sorted order): means, difference, Welch's t and p-value
    of the final fitness (null unless both have n >= 2)."""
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
                "better": None if diff is None or diff == 0 else (a if diff > 0 else b),
                "welch_t": num(t),
                "p_value": num(p),
            }
        )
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
) -> dict[str, Any]:
    lifetimes = lifetimes or {}
    variants = {name: variant_summary(runs, lifetimes.get(name)) for name, runs in sorted(per_variant.items())}
    return {
        "schema_version": SCHEMA_VERSION,
        "confidence_level": LEVEL,
        "fitness": "mean over surviving robots of current_fitness / max_fitness",
        "variants": variants,
        "ranking": ranking(variants),
        "comparisons": comparisons(variants),
        "skipped": sorted(skipped or [], key=lambda s: (s.get("path", ""), s.get("error", ""))),
    }


def dumps(summary: dict[str, Any]) -> str:
    return json.dumps(summary, indent=2, sort_keys=True, allow_nan=False) + "\n"


def write_summary(summary: dict[str, Any], out_dir: str | Path) -> Path:
    path = Path(out_dir) / "summary.json"
    path.write_text(dumps(summary))
    return path
