"""
Analysis of seed-002 (DLES) bags.

Per-run measures, per-variant statistics, comparisons, summary.json.

``analyze_dles(dirs, out_dir)`` reads every DLES bag under ``dirs`` (runs still being written,
``*.work``, are listed under ``in_progress``, not read), groups them by experiment name (one bag =
one repetition), and writes the figures (:mod:`.figures`) and ``summary.json``:

- per variant: ``n``, best fitness of the outer loop per generation (mean, sd, 90 % CI), mean
  population fitness, diversity D (eq. 2) per generation, the inner loop's learning curve (see
  :func:`run_measures`), ``final_best_fitness_mean`` with ``final_best_fitness_ci90`` (t-interval
  over repetitions, clipped to [0, 1]), body outcomes, and the component distributions of the
  working individuals (assigned fitness > 0.3, P Sec. V-B);
- per arena: Welch tests of the final best fitness between every pair of variants (Holm-corrected
  within the arena; :func:`.summary.comparisons`), with the difference's 90 % Welch interval, and
  the improvement of Lamarckian over each other variant per generation (Fig. 8);
- ablation: runs of one arena and variant whose budgets differ from Table I's in one parameter
  (Table II), compared with the Table I runs (Fig. 13-16).

May import numpy, scipy, matplotlib, the bags and this package's stats/summary/labels.
"""

from __future__ import annotations

import math
import warnings
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

import numpy as np
from scipy import stats as _st

from thymio_adapt.bags.bagio import BagReadError, find_bags
from thymio_adapt.studies.seed002.bag import WORK_SUFFIX, find_dles_bags
from thymio_adapt.studies.seed002.load import DlesRun, read_dles_run
from thymio_adapt.analysis.labels import unique_labels
from thymio_adapt.analysis.load import AnalysisError
from thymio_adapt.analysis.stats import mean_ci, mean_ci_columns
from thymio_adapt.analysis.summary import ci_pair, comparisons, num, write_summary

LEVEL = 0.9
#: P Sec. V-B: individuals above this fitness are 'working' (moving towards the target)
WORKING_THRESHOLD = 0.3
COMPONENTS = ("wheels", "sensors", "joints", "casters")
BUDGET_FIELDS = ("outer_population", "outer_generations", "inner_population", "inner_generations")
FITNESS_BOUNDS = (0.0, 1.0)


@dataclass
class RunMeasures:
    """What one repetition contributes (all lists per outer generation unless said otherwise)."""

    path: Path
    seed: int | None
    best: list[float]  # assigned fitness of the generation's best individual
    mean: list[float]  # mean assigned fitness of the population
    diversity: list[float]  # eq. (2)
    overwritten: list[int]  # Lamarckian controller overwrites
    inner_best: list[float] | None  # per learning generation (learning variants), see run_measures
    inner_best_max: list[float] | None
    individuals: list[tuple[int, int, float, tuple[int, int, int, int]]] = field(
        default_factory=list
    )
    reasons: dict[str, int] = field(default_factory=dict)
    evaluations: int = 0
    reached: int = 0  # evaluations with fitness >= 1 - target_radius / d_max


def run_measures(run: DlesRun) -> RunMeasures:
    """
    Measures of one run.

    Assigned fitness of an individual (what selection saw): its outer evaluation without learning,
    else the best fitness its learner reached (learner.py). Inner learning curve: for
    every learning generation k, the best fitness among that generation's controllers, averaged
    over all learners of the run (``inner_best``: every individual of every outer generation,
    bodies that cannot move included) and the best of all the run's learners (``inner_best_max``,
    the curve of Fig. 7's middle column).
    """
    if not run.bests:
        raise ValueError(f"{run.path}: no finished outer generation")
    gens = len(run.bests)
    dles = run.dles
    learning = dles.get("variant", "lamarckian") != "evolution_only"
    outer: dict[tuple[int, int], float] = {}
    desc: dict[tuple[int, int], tuple] = {}
    inner_max: dict[tuple[int, int], float] = {}
    per_gen: dict[tuple[int, int, int], float] = {}
    for e in run.evaluations:
        key = (e.outer_generation, e.individual)
        desc[key] = e.descriptor
        if e.inner_generation is None:
            outer[key] = e.fitness
        else:
            inner_max[key] = max(inner_max.get(key, -math.inf), e.fitness)
            k3 = (*key, e.inner_generation)
            per_gen[k3] = max(per_gen.get(k3, -math.inf), e.fitness)
    individuals = []
    for key in sorted(desc):
        if key[0] >= gens:
            continue
        f = inner_max.get(key, outer.get(key)) if learning else outer.get(key)
        if f is not None:
            individuals.append((key[0], key[1], float(f), tuple(desc[key])))
    inner_best = inner_best_max = None
    if learning and per_gen:
        n_inner = 1 + max(k[2] for k in per_gen)
        cols = [
            [v for (g, _, k), v in per_gen.items() if k == kk and g < gens]
            for kk in range(n_inner)
        ]
        inner_best = [float(np.mean(c)) if c else math.nan for c in cols]
        inner_best_max = [float(np.max(c)) if c else math.nan for c in cols]
    reasons: Counter = Counter()
    for b in run.bests:
        reasons.update(dict(b.reasons))
    radius = (
        (run.config.dles.physics.target_radius / run.config.dles.d_max)
        if hasattr(run.config, "dles")
        else 0.0
    )
    seed = (
        getattr(run.config, "seed", None)
        if not isinstance(run.config, dict)
        else run.config.get("seed")
    )
    return RunMeasures(
        path=run.path,
        seed=seed,
        best=[b.fitness for b in run.bests],
        mean=[b.mean_fitness for b in run.bests],
        diversity=[b.diversity for b in run.bests],
        overwritten=[b.overwritten for b in run.bests],
        inner_best=inner_best,
        inner_best_max=inner_best_max,
        individuals=individuals,
        reasons=dict(reasons),
        evaluations=len(run.evaluations),
        reached=sum(1 for e in run.evaluations if e.fitness >= 1.0 - radius - 1e-9),
    )


# --------------------------------------------------------------------------------------------
# per variant


def _columns(rows: list[list[float]]) -> np.ndarray:
    """Equal-length prefix of per-run series as a (runs x points) array."""
    n = min(len(r) for r in rows)
    return np.array([r[:n] for r in rows], dtype=float)


def _series(rows: list[list[float]], bounds=FITNESS_BOUNDS) -> dict[str, Any]:
    m = _columns(rows)
    mean, lo, hi = mean_ci_columns(m, LEVEL, bounds)
    sd = m.std(axis=0, ddof=1) if m.shape[0] > 1 else np.full(m.shape[1], np.nan)
    return {
        "mean": [num(x) for x in mean],
        "sd": [num(x) for x in sd],
        "ci90": [ci_pair(a, b) for a, b in zip(lo, hi)],
    }


def component_distribution(individuals, threshold: float = WORKING_THRESHOLD) -> dict[str, Any]:
    """
    Histogram (counts 0..16) of each component over the individuals with fitness > threshold.

    And the mean count per outer generation.
    """
    working = [i for i in individuals if i[2] > threshold]
    hist = {c: [0] * 17 for c in COMPONENTS}
    by_gen: dict[int, list] = defaultdict(list)
    for g, _, _, d in working:
        for c, k in zip(COMPONENTS, d):
            hist[c][int(k)] += 1
        by_gen[g].append(d)
    gens = sorted(by_gen)
    return {
        "threshold": threshold,
        "n_working": len(working),
        "n_individuals": len(individuals),
        "histogram": hist,
        "generations": gens,
        "mean_by_generation": {
            c: [float(np.mean([d[j] for d in by_gen[g]])) for g in gens]
            for j, c in enumerate(COMPONENTS)
        },
    }


def variant_summary(name: str, runs: list[DlesRun], measures: list[RunMeasures]) -> dict[str, Any]:
    d = runs[0].dles
    budget = {k: (d.get("budget") or {}).get(k) for k in BUDGET_FIELDS}
    best = _series([m.best for m in measures])
    finals = [m.best[-1] for m in measures]
    fmean, flo, fhi = mean_ci(finals, LEVEL, FITNESS_BOUNDS)
    out: dict[str, Any] = {
        "arena": d.get("arena"),
        "variant": d.get("variant"),
        "budget": budget,
        "n": len(measures),
        "seeds": [m.seed for m in measures],
        "bags": [str(m.path) for m in measures],
        "generations": list(range(len(best["mean"]))),
        "best_fitness_mean": best["mean"],
        "best_fitness_sd": best["sd"],
        "best_fitness_ci90": best["ci90"],
        "mean_fitness_mean": _series([m.mean for m in measures])["mean"],
        "diversity_mean": _series([m.diversity for m in measures], (0.0, 1.0))["mean"],
        "diversity_sd": _series([m.diversity for m in measures], (0.0, 1.0))["sd"],
        "overwritten_mean": _series([[float(x) for x in m.overwritten] for m in measures], None)[
            "mean"
        ],
        "final_best_fitness_mean": num(fmean),
        "final_best_fitness_ci90": ci_pair(flo, fhi),
        "final_best_fitness_sd": num(np.std(finals, ddof=1)) if len(finals) > 1 else None,
        "final_best_fitness_per_run": [num(x) for x in finals],
        "best_overall_fitness_mean": num(np.mean([max(m.best) for m in measures])),
        "final_diversity_mean": num(np.mean([m.diversity[-1] for m in measures])),
        "evaluations_per_run": [m.evaluations for m in measures],
        "target_reached_evaluations": sum(m.reached for m in measures),
        "reasons": dict(sum((Counter(m.reasons) for m in measures), Counter())),
        "components": component_distribution([i for m in measures for i in m.individuals]),
    }
    inner = [m.inner_best for m in measures if m.inner_best]
    if inner:
        s = _series(inner)
        smax = _series([m.inner_best_max for m in measures if m.inner_best_max])
        out.update(
            inner_generations=list(range(len(s["mean"]))),
            inner_best_mean=s["mean"],
            inner_best_sd=s["sd"],
            inner_best_ci90=s["ci90"],
            inner_best_max_mean=smax["mean"],
            inner_best_max_sd=smax["sd"],
            inner_best_max_ci90=smax["ci90"],
        )
    else:
        out.update(
            inner_generations=[],
            inner_best_mean=[],
            inner_best_sd=[],
            inner_best_ci90=[],
            inner_best_max_mean=[],
            inner_best_max_sd=[],
            inner_best_max_ci90=[],
        )
    return out


# --------------------------------------------------------------------------------------------
# comparisons


def welch_difference(a, b, level: float = LEVEL) -> dict[str, Any]:
    """
    mean(a) - mean(b) with its Welch interval.

    T and p (nulls when a group has < 2 values or neither varies).
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    out = {
        "difference": num(a.mean() - b.mean()) if a.size and b.size else None,
        "difference_ci90": None,
        "welch_t": None,
        "p_value": None,
    }
    if a.size < 2 or b.size < 2 or (a.std(ddof=1) == 0 and b.std(ddof=1) == 0):
        return out
    res = _st.ttest_ind(a, b, equal_var=False)
    ci = res.confidence_interval(level)
    out.update(
        difference_ci90=ci_pair(ci.low, ci.high),
        welch_t=num(res.statistic),
        p_value=num(res.pvalue),
    )
    return out


def _final_runs(v):
    return {
        "n": v["n"],
        "final_fitness_per_run": v["final_best_fitness_per_run"],
        "final_fitness_mean": v["final_best_fitness_mean"],
    }


def _same_budget(variants, names) -> dict[tuple, list[str]]:
    groups: dict[tuple, list[str]] = defaultdict(list)
    for n in names:
        groups[
            tuple(
                variants[n]["budget"][k]
                for k in (
                    "outer_population",
                    "outer_generations",
                    "inner_population",
                    "inner_generations",
                )
            )
        ].append(n)
    return groups


def arena_comparisons(
    variants: dict[str, dict[str, Any]],
    finals: dict[str, list[float]],
    per_gen: dict[str, np.ndarray],
) -> dict[str, Any]:
    """
    Per arena (and budget).

    Welch tests of the final best fitness between variants (Holm within the family) and
    Lamarckian's improvement per generation over the others (Fig. 8).
    """
    by_arena: dict[str, list[str]] = defaultdict(list)
    for name, v in sorted(variants.items()):
        by_arena[v["arena"]].append(name)
    out: dict[str, Any] = {}
    for arena, names in sorted(by_arena.items()):
        groups = _same_budget(variants, names)
        # the family compared: the budget with the most variants (ties: Table I's first)
        budget, members = max(
            groups.items(),
            key=lambda kv: (
                len({variants[n]["variant"] for n in kv[1]}),
                kv[0] == (50, 10, 25, 10),
            ),
        )
        if len({variants[n]["variant"] for n in members}) < 2:
            out[arena] = {
                "variants": names,
                "budget": list(budget),
                "compared": members,
                "comparisons": [],
                "improvement": {},
            }
            continue
        rows = comparisons({n: _final_runs(variants[n]) for n in members}, "holm")
        for r in rows:
            r.update(
                {
                    k: v
                    for k, v in welch_difference(finals[r["a"]], finals[r["b"]]).items()
                    if k == "difference_ci90"
                }
            )
            r["metric"] = "final_best_fitness"
            r["generation"] = len(variants[r["a"]]["generations"]) - 1
        improvement = {}
        lam = [n for n in members if variants[n]["variant"] == "lamarckian"]
        for ln in lam:
            for other in members:
                if other == ln or variants[other]["variant"] == "lamarckian":
                    continue
                a, b = per_gen[ln], per_gen[other]
                g = min(a.shape[1], b.shape[1])
                cols = [welch_difference(a[:, k], b[:, k]) for k in range(g)]
                improvement[other] = {
                    "lamarckian": ln,
                    "generations": list(range(g)),
                    "difference_mean": [c["difference"] for c in cols],
                    "difference_ci90": [c["difference_ci90"] for c in cols],
                    "p_value": [c["p_value"] for c in cols],
                }
        out[arena] = {
            "variants": names,
            "budget": list(budget),
            "compared": members,
            "comparisons": rows,
            "improvement": improvement,
        }
    return out


def _setup_name(budget: dict) -> str | None:
    from thymio_adapt.studies.seed002.config import BUDGET_PRESETS

    for name, b in BUDGET_PRESETS.items():
        if all(budget.get(k) == v for k, v in b.items()):
            return name
    return None


def ablation(
    variants: dict[str, dict[str, Any]], finals: dict[str, list[float]]
) -> dict[str, Any]:
    """
    Compare the budget groups that differ from Table I's in exactly one parameter.

    Groups of one arena and variant with budgets that differ from Table I's in exactly one
    parameter: one entry per changed parameter (baseline vs changed), keyed by the parameter.
    """
    from thymio_adapt.studies.seed002.config import BUDGET_PRESETS

    base_budget = BUDGET_PRESETS["setup1"]
    out: dict[str, Any] = {}
    by_kind: dict[tuple, list[str]] = defaultdict(list)
    for name, v in variants.items():
        by_kind[(v["arena"], v["variant"])].append(name)
    for (arena, variant), names in sorted(by_kind.items()):
        base = [n for n in names if variants[n]["budget"] == base_budget]
        if not base or len(names) < 2:
            continue
        b0 = sorted(base)[0]
        for n in sorted(names):
            diff = [k for k in BUDGET_FIELDS if variants[n]["budget"][k] != base_budget[k]]
            if len(diff) != 1:
                continue
            key = diff[0] if len(by_kind) == 1 else f"{arena}_{variant}_{diff[0]}"
            row = {
                "parameter": diff[0],
                "arena": arena,
                "variant": variant,
                "baseline": b0,
                "changed": n,
                "baseline_value": base_budget[diff[0]],
                "changed_value": variants[n]["budget"][diff[0]],
                "setup_baseline": _setup_name(variants[b0]["budget"]),
                "setup_changed": _setup_name(variants[n]["budget"]),
                "final_best_fitness_mean": {
                    b0: variants[b0]["final_best_fitness_mean"],
                    n: variants[n]["final_best_fitness_mean"],
                },
            }
            row.update(welch_difference(finals[n], finals[b0]))
            out.setdefault(key, row)
    return out


# --------------------------------------------------------------------------------------------
# the whole analysis


def _in_progress(dirs) -> list[str]:
    out = []
    for p in find_bags(dirs):
        if any(part.endswith(WORK_SUFFIX) for part in p.parts):
            out.append(str(p))
    return sorted(out)


def build_dles_summary(runs: list[DlesRun], skipped: list[dict] | None = None) -> dict[str, Any]:
    groups: dict[str, list[DlesRun]] = defaultdict(list)
    for r in runs:
        groups[r.name].append(r)
    skipped = list(skipped or [])
    variants: dict[str, dict[str, Any]] = {}
    finals: dict[str, list[float]] = {}
    per_gen: dict[str, np.ndarray] = {}
    configs = {}
    for name, rs in sorted(groups.items()):
        kept, measures = [], []
        for r in sorted(rs, key=lambda r: str(r.path)):
            try:
                measures.append(run_measures(r))
                kept.append(r)
            except ValueError as exc:
                warnings.warn(f"skipping run: {exc}", stacklevel=2)
                skipped.append({"path": str(r.path), "error": str(exc)})
        if not measures:
            continue
        variants[name] = variant_summary(name, kept, measures)
        finals[name] = [m.best[-1] for m in measures]
        per_gen[name] = _columns([m.best for m in measures])
        from thymio_adapt.studies.seed002.experiment import dles_label

        cfg = kept[0].config
        configs[name] = {"label": dles_label(cfg if hasattr(cfg, "dles") else dict(cfg))}
    if not variants:
        raise AnalysisError(
            "no DLES bag holds a finished generation: " + "; ".join(s["error"] for s in skipped)
        )
    labels = unique_labels(configs)
    from thymio_adapt.studies.seed002.experiment import VARIANT_LABELS

    same = Counter((v["arena"], v["variant"]) for v in variants.values())
    for name, v in variants.items():
        v["label"] = labels[name]
        v["short_label"] = VARIANT_LABELS.get(v["variant"], name)
        if same[(v["arena"], v["variant"])] > 1:  # e.g. ablation budgets: say which budget
            v["short_label"] += " " + "/".join(str(v["budget"][k]) for k in BUDGET_FIELDS)
    return {
        "kind": "dles",
        "level": LEVEL,
        "working_threshold": WORKING_THRESHOLD,
        "variants": variants,
        "arenas": arena_comparisons(variants, finals, per_gen),
        "ablation": ablation(variants, finals),
        "skipped": sorted(skipped, key=lambda s: s.get("path", "")),
        # records a bag held that could not be read (hostile or corrupt JSON), left out
        "rejected_records": {str(r.path): r.rejected for r in runs if r.rejected},
    }


def analyze_dles(dirs: Iterable[str | Path] | str | Path, out_dir: str | Path) -> dict[str, Any]:
    """
    Analyse every DLES bag under ``dirs``.

    Writes figures and ``summary.json`` into ``out_dir`` and returns the summary (``figures`` lists
    the files written).
    """
    from thymio_adapt.studies.seed002.figures import draw_dles

    if isinstance(dirs, (str, Path)):
        dirs = [dirs]
    dirs = list(dirs)
    runs, skipped = [], []
    for p in find_dles_bags(dirs):
        try:
            runs.append(read_dles_run(p))
        except BagReadError as exc:
            skipped.append({"path": str(p), "error": str(exc)})
    if not runs:
        raise AnalysisError(
            "no seed-002 (DLES) bag found under "
            + ", ".join(str(d) for d in dirs)
            + ("; unreadable: " + "; ".join(s["error"] for s in skipped) if skipped else "")
        )
    summary = build_dles_summary(runs, skipped)
    summary["in_progress"] = _in_progress(dirs)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary["figures"] = draw_dles(summary, out)
    write_summary(summary, out)
    return summary


__all__ = [
    "RunMeasures",
    "analyze_dles",
    "build_dles_summary",
    "component_distribution",
    "run_measures",
    "variant_summary",
    "welch_difference",
]
