"""
Seed 001's analysis from its bags.

Per configuration and group size the paper's measures, the figures, and ``summary.json`` with every
number.

:func:`analyze_r2r` reads every seed-001 bag under the given directories
(:func:`.bag.read_neat_run`), takes per run the final generation's fitness
(every individual of every robot, pooled: Fig. 3) and the performance curve (median pooled
fitness per generation), groups runs by (configuration, robots) -- the configuration is the
design's ``config_id`` from the bag's metadata, else the experiment name -- and computes with
:mod:`.measures`:

- quality (Fig. 2) of every 1-robot configuration and their ranking (best 10 / median 10 when at
  least 30 are ranked); the convergence check (increase of the median curve over the last 5 %);
- SR and PF of every experiment against the good threshold 75 % × the maximum fitness observed
  over all analysed runs; LS of every experiment;
- for every configuration with 1 robot and k > 1 robots: SRR, PFR, LSI (undefined ratios are
  reported with their reason, never as numbers); the Pearson correlation of LSI 2 vs 4 robots;
- figures: quality (Fig. 2), final-generation strips (Fig. 3), SRR/PFR (Fig. 4), LSI (Fig. 5),
  fitness curves.

The final generation's fitness is each individual's *measured* fitness in that generation (what
the robots scored on-line), before the last exchange. ``summary.json`` is deterministic (sorted
keys, no dates, paths relative to the output directory when possible).

May import numpy, scipy, matplotlib, yaml, :mod:`thymio_adapt.bags` and
:mod:`thymio_adapt.analysis`.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from thymio_adapt.analysis.load import AnalysisError
from thymio_adapt.studies.seed001 import measures as M

SUMMARY = "summary.json"


# ------------------------------------------------------------------ per run


def run_curves(
    robot: np.ndarray, generation: np.ndarray, fitness: np.ndarray
) -> tuple[list[float], list[float]]:
    """Return Return (final generation's pooled fitness, performance per generation) of one run."""
    if fitness.size == 0:
        raise ValueError("a run without fitness records")
    gens = np.unique(generation)
    if not np.array_equal(gens, np.arange(gens.size)):
        raise ValueError(f"generations are not 0..{gens.size - 1}")
    order = np.argsort(generation, kind="stable")
    g_sorted, f_sorted = generation[order], fitness[order]
    bounds = np.searchsorted(g_sorted, np.arange(gens.size + 1))
    curve = [float(np.median(f_sorted[bounds[g]:bounds[g + 1]])) for g in range(gens.size)]
    final = [float(v) for v in np.sort(f_sorted[bounds[-2]:bounds[-1]])]
    return final, curve


def run_measures(records, robots: int) -> dict[str, Any]:
    """Per-run data from the runner's EvaluationRecords (what the results table keeps)."""
    robot = np.array([r.robot_index for r in records], dtype=np.int64)
    gen = np.array([r.generation for r in records], dtype=np.int64)
    fit = np.array([r.fitness for r in records], dtype=float)
    final, curve = run_curves(robot, gen, fit)
    return {
        "final_fitness": final,
        "curve": curve,
        "generations": len(curve),
        "final_performance": float(np.median(final)),
        "max_fitness": float(fit.max()),
    }


def _config_key(meta: dict, config: dict):
    cid = meta.get("config_id")
    if isinstance(cid, int) and not isinstance(cid, bool):
        return cid
    name = str(config.get("name", "experiment"))
    robots = config.get("robots", 1)
    suffix = f"_r{robots}"
    return name[: -len(suffix)] if name.endswith(suffix) else name


def _table_runs(study_dir: Path, groups: dict) -> bool:
    """
    Add the runs of a study directory's results table.

    These are the per-run measures the run function stored, computed from the same records as the
    bag; returns False when there is no table.

    These are the per-run measures the run function stored, computed from the same records as the
    bag; returns False when there is no table.

    These are the per-run measures the run function stored, computed from the same records as the
    bag; returns False when there is no table.
    """
    table = study_dir / "results.sqlite"
    if not table.is_file():
        return False
    from thymio_adapt.running.results_table import iter_rows

    for row in iter_rows(table):
        m = row["measures"]
        if "final_fitness" not in m or "curve" not in m:
            return False
    for row in sorted(iter_rows(table), key=lambda r: str(r["bag"] or r["run_id"])):
        m = row["measures"]
        exp = row["config"].get("experiment", {})
        cid = m.get("config_id")
        key = (cid if isinstance(cid, int) else _config_key({}, exp), int(m["robots"]))
        path = study_dir / (row["bag"] or row["run_id"])
        groups.setdefault(key, []).append(
            {
                "path": path,
                "seed": row["seed"],
                "final": [float(v) for v in m["final_fitness"]],
                "curve": [float(v) for v in m["curve"]],
                "accepted": int(m.get("accepted_exchanges", 0)),
                "exchanges": int(
                    m.get(
                        "exchanges",
                        (m["generations"] * int(m["robots"])) if m["robots"] > 1 else 0,
                    )
                ),
                "name": m.get("variant"),
            }
        )
    return True


def load_r2r_runs(
    dirs: Iterable[str | Path], prefer_tables: bool = False
) -> tuple[dict[tuple, list[dict]], list[dict]]:
    """
    {(config key, robots): [run data]} from every seed-001 bag under ``dirs`` (bag-path order).

    And the bags skipped (unreadable, or not seed 001) with the reason. ``prefer_tables``: a study
    directory's results table stands for its bags (same numbers, no bag to decode).
    """
    from thymio_adapt.bags.bagio import BagReadError, find_bags
    from thymio_adapt.studies.seed001.bag import is_neat_bag, read_neat_run

    groups: dict[tuple, list[dict]] = {}
    skipped: list[dict] = []
    if prefer_tables:
        dirs = [d for d in dirs if not (Path(d).is_dir() and _table_runs(Path(d), groups))]
        if not dirs:
            return _sorted_groups(groups), skipped
    for path in find_bags(list(dirs)):
        if path.is_dir() and not is_neat_bag(path):
            continue
        try:
            data = read_neat_run(path)
            f = data.fitness
            final, curve = run_curves(f["robot"].astype(np.int64), f["generation"], f["fitness"])
        except (BagReadError, ValueError) as exc:
            skipped.append({"path": str(path), "error": str(exc)})
            continue
        robots = int(data.config.get("robots", len(data.robots) or 1))
        key = (_config_key(data.meta, data.config), robots)
        groups.setdefault(key, []).append(
            {
                "path": path,
                "seed": data.config.get("seed"),
                "final": final,
                "curve": curve,
                "accepted": sum(1 for e in data.exchanges if e["accepted"]),
                "exchanges": len(data.exchanges),
                "name": data.config.get("name"),
            }
        )
    return _sorted_groups(groups), skipped


def _sorted_groups(groups: dict) -> dict:
    """Return the runs of a group in bag-path order, whatever they were read from."""
    return {k: sorted(v, key=lambda r: str(r["path"])) for k, v in groups.items()}


# ------------------------------------------------------------------ the study


def _label(c) -> str:
    return f"c{c:02d}" if isinstance(c, int) else str(c)


def _curves_matrix(runs: list[dict]) -> np.ndarray:
    n = min(len(r["curve"]) for r in runs)
    return np.array([r["curve"][:n] for r in runs], dtype=float)


def _rel(path: Path, base: Path) -> str:
    try:
        return str(Path(path).resolve().relative_to(base.resolve()))
    except ValueError:
        return str(path)


def build_r2r_summary(
    groups: dict[tuple, list[dict]], skipped: list[dict] | None = None, base: Path | None = None
) -> tuple[dict[str, Any], dict[str, Any]]:
    """(summary, figure data) for grouped runs (see module docstring)."""
    if not groups:
        raise AnalysisError("no seed-001 bags found")
    base = base or Path(".")
    all_final = [r["final"] for runs in groups.values() for r in runs]
    top = M.max_observed(all_final)
    threshold = M.good_threshold(top)
    configs = sorted({c for c, _ in groups}, key=M.id_key)
    sizes = sorted({k for _, k in groups})
    experiments: dict[str, Any] = {}
    ls: dict[tuple, M.Value] = {}
    for c, k in sorted(groups, key=lambda ck: (M.id_key(ck[0]), ck[1])):
        runs = groups[(c, k)]
        final = [r["final"] for r in runs]
        curves = _curves_matrix(runs)
        ls[(c, k)] = M.learning_speed(curves)
        q = M.quality(final)
        experiments[f"{_label(c)}_r{k}"] = {
            "config": c,
            "robots": k,
            "runs": len(runs),
            "seeds": [r["seed"] for r in runs],
            "bags": [_rel(r["path"], base) for r in runs],
            "quality": q.to_json(),
            "SR": M.success_rate(final, threshold),
            "PF": M.population_failure(final),
            "LS": ls[(c, k)].to_json(),
            "generations": int(curves.shape[1]),
            "median_curve": [float(v) for v in M.median_curve(curves)],
            "late_increase": M.late_increase(curves),
            "accepted_exchanges_per_run": [r["accepted"] for r in runs],
            "exchanges_per_run": [r["exchanges"] for r in runs],
        }
    # ranking of the individual-learning (1-robot) experiments
    qualities = {
        c: M.quality([r["final"] for r in groups[(c, 1)]]) for c in configs if (c, 1) in groups
    }
    ranking = M.rank_configurations(qualities) if qualities else []
    groups_sel = M.select_groups(ranking) if len(ranking) >= M.MEDIAN_RANKS[-1] else {}
    late = [experiments[f"{_label(c)}_r1"]["late_increase"] for c in ranking]
    comparisons: dict[str, dict[str, Any]] = {}
    for k in sizes:
        if k == 1:
            continue
        table = {}
        for c in configs:
            if (c, 1) in groups and (c, k) in groups:
                ind, r2r = groups[(c, 1)], groups[(c, k)]
                row = M.compare(
                    [r["final"] for r in ind],
                    [r["final"] for r in r2r],
                    threshold,
                    _curves_matrix(ind),
                    _curves_matrix(r2r),
                )
                row["rank"] = ranking.index(c) + 1 if c in ranking else None
                table[_label(c)] = row
        if table:
            comparisons[str(k)] = table
    lsi = {
        k: {
            c: M.Value(**comparisons[str(k)][_label(c)]["LSI"])
            for c in configs
            if _label(c) in comparisons.get(str(k), {})
        }
        for k in (2, 4)
    }
    corr = M.lsi_correlation(lsi[2], lsi[4])
    summary = {
        "seed": "001",
        "measures": "Heinerman, Haasdijk & Eiben 2019, sec. 2 "
                    "(thymio_adapt.studies.seed001.measures)",
        "runs": sum(len(v) for v in groups.values()),
        "max_observed_fitness": top,
        "good_fraction": M.GOOD_FRACTION,
        "good_threshold": threshold,
        "configurations": list(configs),
        "group_sizes": sizes,
        "ranking": ranking,
        "ranks": {_label(c): i + 1 for i, c in enumerate(ranking)},
        "groups": {g: list(v) for g, v in groups_sel.items()},
        "convergence_late_increase": (
            {
                "median": float(np.median(late)),
                "q1": float(np.percentile(late, 25)),
                "q3": float(np.percentile(late, 75)),
                "n": len(late),
            }
            if late
            else None
        ),
        "experiments": experiments,
        "comparisons": comparisons,
        "lsi_correlation_2_vs_4": corr.to_json(),
        "skipped": skipped or [],
    }
    figdata = {
        "qualities": qualities,
        "ranking": ranking,
        "groups": groups_sel,
        "groups_runs": groups,
        "comparisons": comparisons,
        "sizes": sizes,
        "configs": configs,
        "top": top,
    }
    return summary, figdata


def _column_order(figdata) -> list:
    """
    Return the configurations for Figs. 3-5.

    The compared ones in rank order (else all ranked).
    """
    ranking = figdata["ranking"]
    compared = {c for t in figdata["comparisons"].values() for c in t}
    ordered = [c for c in ranking if _label(c) in compared] or list(ranking)
    rest = [c for c in figdata["configs"] if c not in ordered and _label(c) in compared]
    return ordered + rest


def draw_r2r_figures(figdata, out: Path) -> list[str]:
    from thymio_adapt.studies.seed001.figures import (
        plot_curves,
        plot_lsi,
        plot_quality,
        plot_ratios,
        plot_strips,
    )

    written: list[Path] = []
    ranking = figdata["ranking"]

    def col(c):
        return f"{ranking.index(c) + 1}" if c in ranking else _label(c)

    if figdata["qualities"]:
        quals = {col(c): figdata["qualities"][c] for c in ranking}
        groups = {g: [col(c) for c in v] for g, v in figdata["groups"].items()}
        written += plot_quality(quals, out / "fig2_quality", groups or None)
    cols = _column_order(figdata)
    g = figdata["groups_runs"]
    strips = {
        k: {col(c): [r["final"] for r in g[(c, k)]] for c in cols if (c, k) in g}
        for k in figdata["sizes"]
    }
    strips = {k: v for k, v in strips.items() if v}
    if strips:
        written += plot_strips(strips, out / "fig3_final_generation", vmax=figdata["top"] or None)
    comps = figdata["comparisons"]
    if comps:
        by_label = {c_lab: c for c in figdata["configs"] for c_lab in [_label(c)]}
        ratios = {
            int(k): {
                col(by_label[lab]): {"SRR": t[lab]["SRR"], "PFR": t[lab]["PFR"]}
                for lab in sorted(t, key=lambda lab: cols.index(by_label[lab]))
            }
            for k, t in comps.items()
        }
        written += plot_ratios(ratios, out / "fig4_srr_pfr")
        lsi = {
            int(k): {
                col(by_label[lab]): t[lab]["LSI"]
                for lab in sorted(t, key=lambda lab: cols.index(by_label[lab]))
            }
            for k, t in comps.items()
        }
        written += plot_lsi(lsi, out / "fig5_lsi")
    curve_cols = (cols or list(ranking) or figdata["configs"])[:4]
    curves = {
        f"{_label(c)} ({k} robot{'s' if k > 1 else ''})": _curves_matrix(g[(c, k)])
        for c in curve_cols
        for k in figdata["sizes"]
        if (c, k) in g
    }
    if curves:
        written += plot_curves(curves, out / "fitness_curves")
    return sorted(_rel(p, out) for p in written if p.suffix == ".png")


def _json_safe(obj):
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {str(k): _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def analyze_r2r(
    dirs: Iterable[str | Path],
    out: str | Path,
    figures: bool = True,
    extra: dict[str, Any] | None = None,
    prefer_tables: bool = False,
) -> dict[str, Any]:
    """
    Analyse every seed-001 bag under ``dirs`` into ``out`` (summary.json, figures).

    Returns the summary. ``prefer_tables``: read a study directory's results table instead of its
    bags.
    """
    out = Path(out)
    dirs = [Path(d) for d in dirs]
    groups, skipped = load_r2r_runs(dirs, prefer_tables)
    summary, figdata = build_r2r_summary(groups, skipped, out)
    summary["inputs"] = [_rel(d, out) for d in dirs]
    if extra:
        summary.update(extra)
    out.mkdir(parents=True, exist_ok=True)
    if figures:
        summary["figures"] = draw_r2r_figures(figdata, out)
    (out / SUMMARY).write_text(json.dumps(_json_safe(summary), indent=1, sort_keys=True) + "\n")
    return summary


def table_rows(summary: dict[str, Any]) -> list[dict[str, Any]]:
    """
    One row per (configuration, group size > 1).

    Rank, SR/PF of both, SRR, PFR, LSI (for printing).
    """
    rows = []
    for k, table in sorted(summary.get("comparisons", {}).items(), key=lambda kv: int(kv[0])):
        for lab, t in table.items():
            rows.append(
                {
                    "config": lab,
                    "robots": int(k),
                    "rank": t.get("rank"),
                    "SR_1": t["SR_individual"],
                    "SR_k": t["SR_r2r"],
                    "SRR": t["SRR"]["value"],
                    "PF_1": t["PF_individual"],
                    "PF_k": t["PF_r2r"],
                    "PFR": t["PFR"]["value"],
                    "LSI": t["LSI"]["value"] if "LSI" in t else None,
                }
            )
    return rows


def format_table(summary: dict[str, Any]) -> str:
    """Return the SRR / PFR / LSI table as text (n/a for an undefined ratio)."""

    def f(v, fmt="{:.2f}"):
        return "n/a" if v is None else fmt.format(v)

    lines = [
        f"{'config':<8} {'rank':>4} {'robots':>6} {'SR(1)':>6} {'SR(k)':>6} {'SRR':>6} "
        f"{'PF(1)':>6} {'PF(k)':>6} {'PFR':>6} {'LSI':>7}"
    ]
    for r in table_rows(summary):
        lines.append(
            f"{r['config']:<8} {f(r['rank'], '{:d}'):>4} {r['robots']:>6} {f(r['SR_1']):>6} "
            f"{f(r['SR_k']):>6} "
            f"{f(r['SRR']):>6} {f(r['PF_1']):>6} {f(r['PF_k']):>6} {f(r['PFR']):>6} "
            f"{f(r['LSI'], '{:+.3f}'):>7}"
        )
    corr = summary.get("lsi_correlation_2_vs_4") or {}
    lines.append(
        f"max observed fitness {summary['max_observed_fitness']:g}, good >= "
        f"{summary['good_threshold']:g}; "
        f"LSI correlation 2 vs 4 robots: "
        + (
            f"r = {corr['r']:.3f}, p = {corr['p_value']:.3g} (n = {corr['n']})"
            if corr.get("r") is not None
            else f"n/a ({corr.get('reason')})"
        )
    )
    return "\n".join(lines)


__all__ = [
    "analyze_r2r",
    "build_r2r_summary",
    "format_table",
    "load_r2r_runs",
    "run_curves",
    "run_measures",
    "table_rows",
]
