"""
Seed 001's analysis from its bags.

Per configuration and group size the paper's measures, the figures, and ``summary.json`` with every
number.

:func:`analyze_r2r` reads every seed-001 bag under the given directories
(:func:`.bag.read_neat_run`), takes per run the final generation's fitness
(every individual of every robot, pooled: Fig. 3), the performance curve (median pooled
fitness per generation), the run's maximum fitness (any evaluation) and its species per
generation, groups runs by (configuration, robots) -- the configuration is the design's
``config_id`` from the bag's metadata, else the experiment name -- and computes with
:mod:`.measures`:

- quality (Fig. 2) of every 1-robot configuration and their ranking (best 10 / median 10 when at
  least 30 are ranked); the ranks are among the analysed configurations only (``rank_scope``);
  the convergence check (increase of the median curve over the last 5 %);
- SR and PF of every experiment against the good threshold, 75 % of the maximum fitness of any
  evaluation of any analysed run (sec. 2, "the maximum observed fitness over all runs";
  ``good_threshold_of`` says so in the summary), and SR against the paper's own threshold 9
  (``sr_at_9``); LS of every experiment;
- for every configuration with 1 robot and k > 1 robots: SRR, PFR, LSI (undefined ratios are
  reported with their reason, never as numbers), the same at 9, and run-level tests of SR, PF and
  LSI, Holm-corrected per measure over the study's comparisons;
- the relation of LSI with 2 and with 4 robots (sec. 5.3): the paper's Pearson r, flagged as
  biased (both LSIs share the 1-robot baseline), and two tests without that bias
  (:func:`.measures.lsi_relation`);
- per configuration its population size, the design's target species count and the median
  number of species of its 1-robot runs;
- figures: quality (Fig. 2), final-generation strips (Fig. 3), SRR/PFR (Fig. 4), LSI (Fig. 5),
  LSI 2 vs 4 robots, fitness curves over evaluations.

The final generation's fitness is each individual's *measured* fitness in that generation (what
the robots scored on-line), before the last exchange. ``summary.json`` is deterministic (sorted
keys, no dates, paths relative to the output directory when possible, seeded permutations).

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
    """Return (final generation's pooled fitness, performance per generation) of one run."""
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
    species = np.array([r.species for r in records], dtype=np.int64)
    final, curve = run_curves(robot, gen, fit)
    return {
        "final_fitness": final,
        "curve": curve,
        "generations": len(curve),
        "final_performance": float(np.median(final)),
        "max_fitness": float(fit.max()),
        "species_per_generation": [
            float(v) for v in M.species_per_generation(gen, species, robot)
        ],
    }


def _config_key(meta: dict, config: dict):
    cid = meta.get("config_id")
    if isinstance(cid, int) and not isinstance(cid, bool):
        return cid
    name = str(config.get("name", "experiment"))
    robots = config.get("robots", 1)
    suffix = f"_r{robots}"
    return name[: -len(suffix)] if name.endswith(suffix) else name


def _learning(config: dict, key: str):
    """Return a learning parameter of an experiment mapping (None when it has none)."""
    learning = config.get("learning") if isinstance(config, dict) else None
    value = learning.get(key) if isinstance(learning, dict) else None
    return value if isinstance(value, int) and not isinstance(value, bool) else None


#: per-run measures a results table must hold to stand for its bags
TABLE_MEASURES = ("final_fitness", "curve", "max_fitness", "species_per_generation")


def _table_runs(study_dir: Path, groups: dict) -> bool:
    """
    Add the runs of a study directory's results table.

    These are the per-run measures the run function stored, computed from the same records as the
    bag; returns False (nothing added) when there is no table or it lacks a measure.
    """
    table = study_dir / "results.sqlite"
    if not table.is_file():
        return False
    from thymio_adapt.running.results_table import iter_rows

    for row in iter_rows(table):
        if any(k not in row["measures"] for k in TABLE_MEASURES):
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
                "design_sha256": (row["config"].get("seed001") or {}).get("design_sha256"),
                "seed": row["seed"],
                "final": [float(v) for v in m["final_fitness"]],
                "curve": [float(v) for v in m["curve"]],
                "max_fitness": float(m["max_fitness"]),
                "species": [float(v) for v in m["species_per_generation"]],
                "species_target": _learning(exp, "species_count"),
                "population_size": _learning(exp, "population_size"),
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
            robot = f["robot"].astype(np.int64)
            final, curve = run_curves(robot, f["generation"], f["fitness"])
            species = M.species_per_generation(f["generation"], f["species"], robot)
        except (BagReadError, ValueError) as exc:
            skipped.append({"path": str(path), "error": str(exc)})
            continue
        robots = int(data.config.get("robots", len(data.robots) or 1))
        key = (_config_key(data.meta, data.config), robots)
        groups.setdefault(key, []).append(
            {
                "path": path,
                "design_sha256": data.meta.get("design_sha256"),
                "seed": data.config.get("seed"),
                "final": final,
                "curve": curve,
                "max_fitness": float(f["fitness"].max()),
                "species": [float(v) for v in species],
                "species_target": _learning(data.config, "species_count"),
                "population_size": _learning(data.config, "population_size"),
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


GOOD_THRESHOLD_OF = (
    "good_fraction x max_observed_fitness: the maximum fitness of any evaluation (any individual, "
    "robot and generation, not only the final one) of any analysed run, every configuration and "
    "group size (sec. 2: 75 % of 'the maximum observed fitness over all runs', there 12)"
)
PAPER_GOOD_THRESHOLD_OF = (
    "the paper's threshold: 0.75 x 12, the maximum it observed over all its runs (sec. 2); "
    "sr_at_9 / srr_at_9 use it"
)

#: the run-level tests of a comparison (:func:`.measures.compare`), by measure
TESTS = {
    "SR": "Fisher's exact test of successful vs failed runs, 1 robot vs k robots, two-sided",
    "sr_at_9": "the same with 'good' at the paper's threshold 9",
    "PF": "Mann-Whitney U of the runs' shares of zero-fitness individuals, two-sided",
    "LSI": f"permutation test of the runs' group labels ({M.LSI_PERMUTATIONS} draws), "
           "LS(k robots) - LS(1 robot), two-sided",
}

FIELD_DESCRIPTIONS = {
    "population_size": "the configuration's population size (1 robot; k robots: N/k each)",
    "species_target": "the design's speciesCount (target number of species, sec. 2 appendix)",
    "species_count_median": M.SPECIES_COUNT_MEDIAN + "; of the configuration's 1-robot runs",
    "species_count_runs": "the 1-robot runs species_count_median is over",
    "rank_scope": "which configurations the ranks (Fig. 2, the columns of Figs. 3-5) are among",
}


def _rank_scope(ranking: list) -> str | None:
    if not ranking:
        return None
    scope = f"among the {len(ranking)} configurations analysed with 1 robot"
    if len(ranking) < 50:
        scope += " only, not the paper's 50"
    return scope


def _only(values: Iterable) -> Any:
    """Return the one value the runs agree on, the sorted distinct values if not, or None."""
    found = sorted({v for v in values if v is not None})
    return found[0] if len(found) == 1 else (found or None)


def _configuration_facts(groups, configs) -> dict[str, dict[str, Any]]:
    facts = {}
    for c in configs:
        runs = [r for (cc, _), rs in groups.items() if cc == c for r in rs]
        base = groups.get((c, 1), [])
        facts[_label(c)] = {
            "population_size": _only(r.get("population_size") for r in runs),
            "species_target": _only(r.get("species_target") for r in runs),
            "species_count_median": (
                M.species_count_median([r["species"] for r in base]) if base else None
            ),
            "species_count_runs": len(base),
        }
    return facts


def _correct_tests(comparisons: dict[str, dict[str, Any]]) -> None:
    """Holm-correct each measure's p-values over every comparison of the study, in place."""
    from thymio_adapt.analysis.summary import correct

    for measure in TESTS:
        rows = []
        for table in comparisons.values():
            for row in table.values():
                test = {"test": TESTS[measure], "p_value": row["p_values"][measure]}
                row.setdefault("tests", {})[measure] = test
                rows.append(test)
        correct(rows, "holm")
    for table in comparisons.values():
        for row in table.values():
            del row["p_values"]


def build_r2r_summary(
    groups: dict[tuple, list[dict]], skipped: list[dict] | None = None, base: Path | None = None
) -> tuple[dict[str, Any], dict[str, Any]]:
    """(summary, figure data) for grouped runs (see module docstring)."""
    if not groups:
        raise AnalysisError("no seed-001 bags found")
    base = base or Path(".")
    every = sorted(
        ((r["max_fitness"], c, k, r) for (c, k), runs in groups.items() for r in runs),
        key=lambda t: (-t[0], M.id_key(t[1]), t[2], str(t[3]["path"])),
    )
    top = M.max_observed([[t[0]] for t in every])
    _, top_c, top_k, top_run = every[0]
    threshold = M.good_threshold(top)
    top_final = M.max_observed([r["final"] for runs in groups.values() for r in runs])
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
            "sr_at_9": M.success_rate(final, M.PAPER_GOOD_THRESHOLD),
            "PF": M.population_failure(final),
            "LS": ls[(c, k)].to_json(),
            "max_fitness_per_run": [r["max_fitness"] for r in runs],
            "species_count_median": M.species_count_median([r["species"] for r in runs]),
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
                    tests=True,
                )
                row["rank"] = ranking.index(c) + 1 if c in ranking else None
                table[_label(c)] = row
        if table:
            comparisons[str(k)] = table
    _correct_tests(comparisons)
    relation = M.lsi_relation(
        {c: {k: _curves_matrix(groups[(c, k)]) for k in sizes if (c, k) in groups}
         for c in configs}
    )
    facts = _configuration_facts(groups, configs)
    summary = {
        "seed": "001",
        "measures": "Heinerman, Haasdijk & Eiben 2019, sec. 2 "
                    "(thymio_adapt.studies.seed001.measures)",
        "runs": sum(len(v) for v in groups.values()),
        "max_observed_fitness": top,
        "max_observed_fitness_of": "every evaluation of every analysed run (all generations, "
                                   "configurations and group sizes)",
        "max_observed_in": {
            "experiment": f"{_label(top_c)}_r{top_k}",
            "bag": _rel(top_run["path"], base),
        },
        "max_final_generation_fitness": top_final,
        "good_fraction": M.GOOD_FRACTION,
        "good_threshold": threshold,
        "good_threshold_of": GOOD_THRESHOLD_OF,
        "paper_good_threshold": M.PAPER_GOOD_THRESHOLD,
        "paper_good_threshold_of": PAPER_GOOD_THRESHOLD_OF,
        "configurations": list(configs),
        "per_configuration": facts,
        "field_descriptions": FIELD_DESCRIPTIONS,
        "group_sizes": sizes,
        "ranking": ranking,
        # the designs the ranked configurations come from (a ranking is read for its design only)
        "design_sha256": sorted({
            r["design_sha256"] for runs in groups.values() for r in runs if r.get("design_sha256")
        }),
        "ranks": {_label(c): i + 1 for i, c in enumerate(ranking)},
        "rank_scope": _rank_scope(ranking),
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
        "statistics": {
            "unit": "the run (each test compares the runs of 1 robot with those of k robots)",
            "tests": TESTS,
            "correction": "Holm, per measure, over every (configuration, group size) "
                          "comparison of the analysis",
            "alpha": _alpha(),
        },
        "lsi_correlation_2_vs_4": relation.to_json(),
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
        "threshold": threshold,
        "facts": facts,
        "rank_scope": summary["rank_scope"],
        "relation": relation,
    }
    return summary, figdata


def _alpha() -> float:
    from thymio_adapt.analysis.summary import ALPHA

    return ALPHA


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
    """Draw every figure the data allow into ``out``; return the PNGs' names."""
    from thymio_adapt.studies.seed001 import figures as F

    written: list[Path] = []
    ranking = figdata["ranking"]
    scope = figdata["rank_scope"]
    info = {
        _label(c): {
            "rank": ranking.index(c) + 1 if c in ranking else None,
            "population": figdata["facts"][_label(c)]["population_size"],
        }
        for c in figdata["configs"]
    }
    if figdata["qualities"]:
        quals = {_label(c): figdata["qualities"][c] for c in ranking}
        groups = {g: [_label(c) for c in v] for g, v in figdata["groups"].items()}
        written += F.plot_quality(quals, out / "fig2_quality", groups or None, info, scope)
    cols = _column_order(figdata)
    g = figdata["groups_runs"]
    strips = {
        k: {_label(c): [r["final"] for r in g[(c, k)]] for c in cols if (c, k) in g}
        for k in figdata["sizes"]
    }
    strips = {k: v for k, v in strips.items() if v}
    threshold = figdata["threshold"]
    if strips:
        written += F.plot_strips(
            strips, out / "fig3_final_generation", figdata["top"] or None, threshold, info, scope
        )
    comps = figdata["comparisons"]
    order = {_label(c): i for i, c in enumerate(cols)}
    if comps:
        ratios = {
            int(k): {
                lab: {
                    "SRR": t[lab]["SRR"],
                    "PFR": t[lab]["PFR"],
                    "SR": (t[lab]["SR_individual"], t[lab]["SR_r2r"]),
                    "PF": (t[lab]["PF_individual"], t[lab]["PF_r2r"]),
                }
                for lab in sorted(t, key=lambda lab: order.get(lab, len(order)))
            }
            for k, t in comps.items()
        }
        text = (
            f"good: fitness >= {threshold:g} (0.75 x {figdata['top']:g}, the maximum observed "
            "over all runs and generations)"
        )
        written += F.plot_ratios(ratios, out / "fig4_srr_pfr", info, scope, text)
        lsi = {
            int(k): {
                lab: t[lab]["LSI"] for lab in sorted(t, key=lambda lab: order.get(lab, len(order)))
            }
            for k, t in comps.items()
        }
        written += F.plot_lsi(lsi, out / "fig5_lsi", info, scope)
        if "2" in comps and "4" in comps:
            rel = figdata["relation"]
            both = [lab for lab in comps["2"] if lab in comps["4"]]
            naive = {lab: (comps["2"][lab]["LSI"]["value"], comps["4"][lab]["LSI"]["value"])
                     for lab in both}
            split = {
                _label(c): (rel.lsi_split[2][c].value, rel.lsi_split[4][c].value)
                for c in rel.lsi_split[2] if c in rel.lsi_split[4]
            }
            written += F.plot_lsi_pairs(naive, split, rel.to_json(), out / "lsi_2_vs_4", info)
    curve_cols = cols or list(ranking) or figdata["configs"]
    curves = {
        _label(c): {k: _curves_matrix(g[(c, k)]) for k in figdata["sizes"] if (c, k) in g}
        for c in curve_cols
    }
    curves = {c: v for c, v in curves.items() if v}
    if curves:
        written += F.plot_curves(curves, out / "fitness_curves", info)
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

    Rank, SR/PF of both, SRR, PFR, LSI, SRR at 9 and the Holm-corrected p-values (for printing).
    """
    rows = []
    for k, table in sorted(summary.get("comparisons", {}).items(), key=lambda kv: int(kv[0])):
        for lab, t in table.items():
            tests = t.get("tests", {})
            rows.append(
                {
                    "config": lab,
                    "robots": int(k),
                    "rank": t.get("rank"),
                    "SR_1": t["SR_individual"],
                    "SR_k": t["SR_r2r"],
                    "SRR": t["SRR"]["value"],
                    "SRR_9": t.get("srr_at_9", {}).get("value"),
                    "PF_1": t["PF_individual"],
                    "PF_k": t["PF_r2r"],
                    "PFR": t["PFR"]["value"],
                    "LSI": t["LSI"]["value"] if "LSI" in t else None,
                    **{
                        f"p_{m}": tests.get(m, {}).get("p_adjusted")
                        for m in ("SR", "PF", "LSI")
                    },
                }
            )
    return rows


def format_table(summary: dict[str, Any]) -> str:
    """Return the SRR / PFR / LSI table as text (n/a for an undefined ratio)."""

    def f(v, fmt="{:.2f}"):
        return "n/a" if v is None else fmt.format(v)

    lines = [
        f"{'config':<8} {'rank':>4} {'robots':>6} {'SR(1)':>6} {'SR(k)':>6} {'SRR':>6} "
        f"{'SRR@9':>6} {'PF(1)':>6} {'PF(k)':>6} {'PFR':>6} {'LSI':>7}  Holm p: SR PF LSI"
    ]
    for r in table_rows(summary):
        lines.append(
            f"{r['config']:<8} {f(r['rank'], '{:d}'):>4} {r['robots']:>6} {f(r['SR_1']):>6} "
            f"{f(r['SR_k']):>6} {f(r['SRR']):>6} {f(r['SRR_9']):>6} {f(r['PF_1']):>6} "
            f"{f(r['PF_k']):>6} {f(r['PFR']):>6} {f(r['LSI'], '{:+.3f}'):>7}  "
            f"{f(r['p_SR'], '{:.2g}')} {f(r['p_PF'], '{:.2g}')} {f(r['p_LSI'], '{:.2g}')}"
        )
    lines.append(
        f"max observed fitness {summary['max_observed_fitness']:g} (any evaluation of any run), "
        f"good >= {summary['good_threshold']:g}; SRR@9: good >= "
        f"{summary.get('paper_good_threshold', 9):g} (the paper's)"
    )
    if summary.get("rank_scope"):
        lines.append(f"ranks {summary['rank_scope']}")
    corr = summary.get("lsi_correlation_2_vs_4") or {}

    def c(d):
        if not d or d.get("r") is None:
            return f"n/a ({(d or {}).get('reason')})"
        p = d.get("p_permutation") if d.get("p_value") is None else d.get("p_value")
        return f"r = {d['r']:.3f}, p = {p:.3g} (n = {d['n']})"

    lines.append(
        "LSI correlation 2 vs 4 robots: paper's (biased, shared baseline) "
        f"{c(corr.get('naive'))}; split baselines {c(corr.get('split_baseline'))}"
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
