"""
Seed 000's plug-in for :func:`~thymio_adapt.running.execute.execute_study`.

Its runs, its run function, and its summary built from the results table instead of the bags.

- :func:`study_runs` turns the runner's repetitions into
  :class:`~thymio_adapt.running.manifest.StudyRun` items (run id = bag path relative to the study
  directory, e.g. ``seed000_learning_il/rep03_seed3``);
- :func:`run_seed000` is the picklable unit of work: one ``run_swarm`` repetition writing its bag,
  then the analysis' own per-run measures (:func:`~thymio_adapt.analysis.metrics.run_metrics` of
  that very bag), returned as plain data;
- :func:`summary_from_table` rebuilds the per-run measures from the table and writes the same
  ``summary.json`` (and figures) as ``analyze`` does from the bags.

The package is being reorganised; :func:`_pkg` is the one place that knows where the runner,
the study expansion and the bag reader live (new path first, old path second).
"""

from __future__ import annotations

import dataclasses
import importlib
from pathlib import Path
from typing import Any

from thymio_adapt.running.manifest import StudyRun

FITNESS_TOPICS = "/*/fitness"
#: The measure holding a run's social-learning sources (what ``analysis.sources`` reads of its
#: records).
SOURCES = "social_sources"
#: The measure holding the provenance recorded in a run's bag.
PROVENANCE = "bag_provenance"


def _pkg(name: str):
    """
    Return the package module ``name`` wherever it lives now.

    ``name``: ``runner``, ``study`` or ``bagio``.
    """
    candidates = {
        "runner": ("thymio_adapt.running.runner", "thymio_adapt.runner"),
        "study": ("thymio_adapt.running.study", "thymio_adapt.study"),
        "bagio": ("thymio_adapt.bags.bagio", "thymio_adapt.bagio"),
    }[name]
    for i, mod in enumerate(candidates):
        try:
            return importlib.import_module(mod)
        except ModuleNotFoundError as exc:  # only "this module is not here": a broken one raises
            if not mod.startswith(exc.name or "\0") or i == len(candidates) - 1:
                raise
    raise ImportError(name)  # pragma: no cover


def study_runs(specs: list, study_dir: str | Path) -> list[StudyRun]:
    """
    Return the StudyRun items for the runner's :class:`RunSpec` list.

    Bags below ``study_dir``.
    """
    study_dir = Path(study_dir)
    out = []
    for spec in specs:
        cfg = spec.config
        bag = None if spec.bag is None else Path(spec.bag).relative_to(study_dir).as_posix()
        out.append(
            StudyRun(
                run_id=bag or f"{cfg.name}/seed{cfg.seed}",
                variant=cfg.name,
                seed=int(cfg.seed),
                config=cfg.to_dict(),
                bag=bag,
                expected_records={FITNESS_TOPICS: cfg.robots * cfg.evaluations},
            )
        )
    return out


def expand_study(
    names: list[str],
    overrides: list[str],
    study_dir: str | Path | None = None,
    reps: int | None = None,
) -> tuple[str, Path, list[StudyRun]]:
    """
    (study name, study directory, runs) of study/experiment files.

    As ``thymio-adapt run`` does.
    """
    study, configs = _pkg("study").expand_all(names, overrides)
    out = Path(study_dir) if study_dir is not None else Path("runs") / study
    repetitions = _pkg("runner").repetitions
    return study, out, study_runs([s for c in configs for s in repetitions(c, out, reps)], out)


def run_seed000(run: StudyRun, bag: Path | None) -> dict[str, Any]:
    """One repetition of seed 000 (in whatever process or node executes it)."""
    from thymio_adapt.analysis.load import lifetime
    from thymio_adapt.analysis.metrics import run_metrics
    from thymio_adapt.config import config_from_dict

    cfg = config_from_dict(run.config)
    res = _pkg("runner").run_swarm(cfg, bag)
    bagio = _pkg("bagio")
    if bag is not None:
        data = bagio.read_run(bag)  # the very measures `analyze` computes from this bag
    else:
        key = bagio.natural_key
        data = bagio.RunData(
            path=Path(run.run_id),
            config=cfg,
            config_yaml=cfg.to_yaml(),
            fitness=sorted(res.records, key=lambda r: (key(r.robot), r.evaluation, r.stamp)),
        )
    measures: dict[str, Any] = {"lifetime": lifetime(cfg)}
    try:
        measures.update(dataclasses.asdict(run_metrics(data)))
    except ValueError as exc:  # no usable records: the analysis skips such a run
        measures["metrics_error"] = str(exc)
    measures[SOURCES] = run_sources(data.fitness)
    if bag is not None:  # what analyze() lists per bag under summary.json's provenance
        measures[PROVENANCE] = bagio.bag_provenance(bag)
    return {
        "measures": measures,
        "sim_seconds": float(res.sim_seconds),
        "wall_seconds": float(res.wall_seconds),
    }


def run_sources(records: list) -> dict[str, Any]:
    """
    Of one run's fitness records.

    What :func:`~thymio_adapt.analysis.sources.variant_sources` uses: the robots that recorded, and
    (receiver, source, social steps) triples.
    """
    from thymio_adapt.analysis.sources import social_sources

    pairs = social_sources(records)
    return {
        "robots": sorted({r.robot for r in records}),
        "pairs": [[rcv, src, int(k)] for (rcv, src), k in sorted(pairs.items())],
    }


def _records_of_sources(sources: dict[str, Any]) -> list:
    """
    Build stand-in fitness records for ``variant_sources``.

    Stand-in fitness records carrying exactly the fields ``variant_sources`` reads (robot, step
    kind, source robot), rebuilt from :func:`run_sources`' data, so the summary's source data come
    from the analysis' own aggregation, not a copy of it.
    """
    from types import SimpleNamespace

    from thymio_adapt.records import StepKind

    recs = [SimpleNamespace(robot=r, step_kind=None, source_robot="") for r in sources["robots"]]
    for rcv, src, k in sources["pairs"]:
        recs += [SimpleNamespace(robot=rcv, step_kind=StepKind.SOCIAL, source_robot=src)] * int(k)
    return recs


def metrics_from_table(
    study_dir: str | Path,
) -> tuple[dict[str, list], dict[str, int | None], list[dict[str, str]]]:
    """
    (RunMetrics per variant, lifetime per variant, skipped runs) from a study's results table.

    Runs of a variant in bag-path order, as :func:`thymio_adapt.analysis.load.load_runs` orders
    them.
    """
    from thymio_adapt.analysis.metrics import RunMetrics

    from thymio_adapt.running.results_table import iter_rows

    names = {f.name for f in dataclasses.fields(RunMetrics)}
    per_variant: dict[str, list] = {}
    lifetimes: dict[str, int | None] = {}
    skipped: list[dict[str, str]] = []
    rows = sorted(
        iter_rows(study_dir), key=lambda r: str(Path(study_dir) / (r["bag"] or r["run_id"]))
    )
    for row in rows:
        m = row["measures"]
        if "metrics_error" in m:
            skipped.append(
                {
                    "path": str(Path(study_dir) / (row["bag"] or row["run_id"])),
                    "error": m["metrics_error"],
                }
            )
            continue
        per_variant.setdefault(m["variant"], []).append(
            RunMetrics(**{k: v for k, v in m.items() if k in names})
        )
        lifetimes.setdefault(m["variant"], m.get("lifetime"))
    return per_variant, lifetimes, skipped


def configs_from_table(study_dir: str | Path) -> dict[str, dict]:
    """One run configuration per variant (for the readable labels), from the results table."""
    from thymio_adapt.running.results_table import iter_rows

    out: dict[str, dict] = {}
    for row in iter_rows(study_dir):
        if isinstance(row.get("config"), dict) and row.get("variant"):
            out.setdefault(row["variant"], row["config"])
    return out


def sources_from_table(study_dir: str | Path) -> dict[str, list[list]]:
    """
    Return per variant the stand-in fitness records of each usable run.

    Per variant, the stand-in fitness records of each usable run (in the order of
    :func:`metrics_from_table`), for ``variant_sources``.
    """
    from thymio_adapt.running.results_table import iter_rows

    out: dict[str, list[list]] = {}
    rows = sorted(
        iter_rows(study_dir), key=lambda r: str(Path(study_dir) / (r["bag"] or r["run_id"]))
    )
    for row in rows:
        m = row["measures"]
        if "metrics_error" in m:
            continue
        if SOURCES not in m:
            raise KeyError(
                f"{study_dir}: run {row['run_id']} has no {SOURCES!r} measure (made by an older "
                "version)"
            )
        out.setdefault(m["variant"], []).append(_records_of_sources(m[SOURCES]))
    return out


def provenance_from_table(study_dir: str | Path) -> dict[str, Any]:
    """
    summary.json's ``provenance`` as analyze() writes it.

    Per bag (every run in the table, usable or not, as analyze() lists every bag it read) the
    provenance its bag recorded, here taken from the table.
    """
    from thymio_adapt.running.results_table import iter_rows

    runs = {
        str(Path(study_dir) / row["bag"]): row["measures"].get(PROVENANCE, {})
        for row in iter_rows(study_dir)
        if row["bag"]
    }
    return {"runs": runs}


def summary_results(path: str | Path) -> bytes:
    """
    Return a summary.json without its provenance, as canonical JSON.

    A summary.json (or the directory holding it) without its ``provenance`` entry (which process,
    host, command and date made the runs and the summary), as canonical JSON: the part that is
    byte-identical whatever executed the runs (process pool, local Ray, a cluster).
    """
    import json

    path = Path(path)
    data = json.loads((path / "summary.json" if path.is_dir() else path).read_text())
    data.pop("provenance", None)
    return json.dumps(data, sort_keys=True, indent=1, allow_nan=True).encode()


def summary_from_table(
    study_dir: str | Path, out_dir: str | Path | None = None, figures: bool = True
) -> dict:
    """
    ``summary.json`` (and the figures) of a study from its results table.

    Exactly as :func:`thymio_adapt.analysis.analyze` writes them from its bags; returns the
    summary.
    """
    from thymio_adapt.analysis.load import AnalysisError
    from thymio_adapt.analysis.sources import attach_sources
    from thymio_adapt.analysis import write_analysis_provenance
    from thymio_adapt.analysis.summary import build_summary, write_summary

    per_variant, lifetimes, skipped = metrics_from_table(study_dir)
    if not per_variant:
        raise AnalysisError(f"{study_dir}: the results table holds no usable run")
    try:
        records = sources_from_table(study_dir)
    except KeyError as exc:
        raise AnalysisError(f"{exc.args[0]}; analyse its bags instead") from None
    summary = build_summary(
        {k: per_variant[k] for k in sorted(per_variant)},
        lifetimes,
        skipped,
        configs=configs_from_table(study_dir),
    )
    attach_sources(summary, records)  # who learned from whom
    out = Path(out_dir) if out_dir is not None else Path(study_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary["provenance"] = provenance_from_table(study_dir)
    if figures:
        from thymio_adapt.analysis.figures import draw_all
        from thymio_adapt.analysis.sources import plot_sources

        summary["figures"] = draw_all(summary["variants"], out)
        sources_figure = plot_sources(summary["variants"], out / "sources")
        if sources_figure is not None:
            summary["figures"] += [p.name for p in sources_figure]
    write_summary(summary, out)
    write_analysis_provenance(out)
    return summary


def main(argv: list[str] | None = None) -> int:
    """
    ``python -m thymio_adapt.studies.seed000.plugin STUDY... [--jobs J] [--ray [ADDRESS]]``.

    The wiring ``thymio-adapt run`` needs, runnable on its own (used by the tests).
    """
    import argparse
    import sys

    from thymio_adapt.config import ConfigError

    from thymio_adapt.running.execute import execute_study, sigterm_unwinds
    from thymio_adapt.running.ray_pool import RunFailed, make_executor

    p = argparse.ArgumentParser(prog="seed000.plugin")
    p.add_argument("configs", nargs="*")
    p.add_argument("--out", type=Path)
    p.add_argument("--reps", type=int)
    p.add_argument("--jobs", type=int, default=1)
    p.add_argument("--ray", nargs="?", const="local", default=None, metavar="ADDRESS")
    p.add_argument("--evaluations", type=int)
    p.add_argument("--seed", type=int)
    p.add_argument("--set", dest="overrides", action="append", default=[])
    p.add_argument("--quiet", action="store_true")
    args = p.parse_args(argv)
    sigterm_unwinds()
    overrides = list(args.overrides)
    if args.seed is not None:
        overrides.append(f"seed={args.seed}")
    if args.evaluations is not None:
        overrides.append(f"evaluations={args.evaluations}")
    try:
        if args.jobs < 1:
            raise ConfigError("--jobs: must be at least 1")
        study, out, runs = expand_study(args.configs, overrides, args.out, args.reps)
        res = execute_study(
            runs,
            run_seed000,
            out,
            make_executor(args.jobs, args.ray),
            progress=not args.quiet,
            study=study,
        )
        summary_from_table(out, figures=False)
    except ConfigError as exc:
        print(f"thymio-adapt: {exc}", file=sys.stderr)
        return 2
    except RunFailed as exc:
        print(f"thymio-adapt: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("thymio-adapt: interrupted; run the same command again to resume", file=sys.stderr)
        return 130
    print(
        f"{study}: {len(res.ran)} run(s) done on {len(set(res.nodes.values()))} node(s), "
        f"{len(res.skipped)} already finished -> {out}",
        file=sys.stderr,
    )
    return 0


__all__ = [
    "FITNESS_TOPICS",
    "PROVENANCE",
    "SOURCES",
    "expand_study",
    "main",
    "metrics_from_table",
    "provenance_from_table",
    "run_seed000",
    "run_sources",
    "sources_from_table",
    "study_runs",
    "summary_from_table",
    "summary_results",
]


if __name__ == "__main__":
    raise SystemExit(main())
