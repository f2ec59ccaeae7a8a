"""
Seed 002's (DLES) plug-in for :func:`~thymio_adapt.running.execute.execute_study`.

- :func:`study_runs` turns :class:`~.runner.DlesRunSpec` repetitions into
  :class:`~thymio_adapt.running.manifest.StudyRun` items (run id = bag path relative to the study
  directory, e.g. ``seed002_quick_lamarckian/rep01_seed2``; a bag is finished when it holds every
  evaluation and every generation's best);
- :func:`run_seed002` is the picklable unit of work (one repetition of one variant): it runs
  :func:`~.runner.run_dles_experiment` with ``workers`` local evaluation processes (1 on
  Ray; the records do not depend on it) and keeps the run's work folder (checkpoint, journal)
  next to the bag's final place, so an interrupted attempt continues from its last finished
  generation; it returns the analysis' own per-run measures
  (:func:`~thymio_adapt.studies.seed002.analysis.run_measures` of the bag just written);
- :func:`prepare_study_dir` checks a study directory before anything runs: another
  configuration (manifest, finished bag or work folder) is refused unless ``fresh``, and the
  finished bags of a folder made before studies had a results table are adopted (not rerun).

The summary is :func:`~thymio_adapt.studies.seed002.analysis.analyze_dles` of the study's bags,
exactly what ``thymio-adapt analyze`` of the same bags writes.

May import the seed-002 config, runner, bags and analysis, :mod:`thymio_adapt.running.manifest` and
:mod:`thymio_adapt.running.results_table`.
"""

from __future__ import annotations

import socket
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from thymio_adapt.studies.seed002.bag import BEST_TOPIC, EVALUATION_TOPIC, WORK_SUFFIX
from thymio_adapt.config import ConfigError
from thymio_adapt.running.manifest import STAGING, Manifest, StudyRun, remove_path, study_hash

FRESH_HINT = "rerun with --fresh to start it anew, or use another --out"


def study_runs(specs: list, study_dir: str | Path) -> list[StudyRun]:
    """Return the StudyRun items of the repetitions ``specs`` (bags below ``study_dir``)."""
    study_dir = Path(study_dir)
    out = []
    for spec in specs:
        exp = spec.experiment
        bag = Path(spec.bag).relative_to(study_dir).as_posix()
        expected = {EVALUATION_TOPIC: spec.evaluations,
                    BEST_TOPIC: exp.dles.budget.outer_generations}
        out.append(StudyRun(run_id=bag, variant=exp.name, seed=int(exp.seed),
                            config={"experiment": exp.to_dict()}, bag=bag,
                            expected_records=expected))
    return out


def experiment_of(run: StudyRun):
    """Return the DlesExperiment a run holds."""
    from thymio_adapt.studies.seed002.experiment import DlesExperiment

    return DlesExperiment.model_validate(run.config["experiment"])


def work_dir_of(run: StudyRun, bag: Path) -> Path:
    """
    Return where the run keeps its checkpoint and journal.

    Next to the bag's final place when ``bag`` is in the study's staging folder (a worker that
    sees the study directory: the next attempt finds it there), else next to ``bag``.
    """
    bag = Path(bag)
    if bag.parent.parent.name == STAGING and run.bag is not None:
        final = bag.parent.parent.parent / run.bag
        return final.with_name(final.name + WORK_SUFFIX)
    return bag.with_name(bag.name + WORK_SUFFIX)


def measures_of_bag(bag: Path) -> dict[str, Any]:
    """Return the per-run measures the analysis computes of one bag, as plain data."""
    from thymio_adapt.studies.seed002.analysis import run_measures
    from thymio_adapt.studies.seed002.load import read_dles_run

    run = read_dles_run(bag)
    m = run_measures(run)
    return {
        "variant": run.name, "arena": run.dles.get("arena"),
        "dles_variant": run.dles.get("variant"), "seed": m.seed,
        "final_best_fitness": m.best[-1], "best_overall_fitness": max(m.best),
        "best_fitness": m.best, "mean_fitness": m.mean, "diversity": m.diversity,
        "overwritten": m.overwritten, "inner_best": m.inner_best,
        "inner_best_max": m.inner_best_max, "reasons": dict(sorted(m.reasons.items())),
        "evaluations": m.evaluations, "target_reached": m.reached,
    }


def run_seed002(run: StudyRun, bag: Path | None, workers: int = 1, evaluator: str | None = None,
                progress: bool = False) -> dict[str, Any]:
    """
    Run one seed-002 repetition (in whatever process or Ray node executes it).

    Bind ``workers`` (evaluation processes of a generation) with functools.partial;
    ``progress`` shows a bar over the run's evaluations (when it runs in the driver).
    """
    from thymio_adapt.studies.seed002.runner import DlesRunSpec, run_dles_experiment

    if bag is None:
        raise ValueError(f"run {run.run_id}: a seed-002 run needs a bag path")
    spec = DlesRunSpec(experiment_of(run), Path(bag), work_dir=work_dir_of(run, Path(bag)))
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=spec.evaluations, unit="eval", position=1, leave=False,
                   dynamic_ncols=True, desc=run.run_id)
    try:
        res = run_dles_experiment(spec, workers, bar.update if bar is not None else None,
                                  evaluator=evaluator)
    finally:
        if bar is not None:
            bar.close()
    measures = measures_of_bag(spec.bag)
    measures["resumed_evaluations"] = res.resumed_evaluations
    return {"measures": measures, "sim_seconds": None, "wall_seconds": float(res.wall_seconds)}


# ------------------------------------------------------------------ the study directory


def _adopt(study_dir: Path, study: str, run: StudyRun) -> None:
    """Put the results row of a finished bag made before the study had a table."""
    from thymio_adapt.running.results_table import ResultsTable, RunRow

    now = datetime.now(timezone.utc).isoformat(timespec="seconds")
    row = RunRow(run.run_id, study, run.variant, run.config_id, run.config_hash, run.seed,
                 run.bag, 0.0, None, socket.gethostname(), finished_at=now, config=run.config,
                 measures=measures_of_bag(study_dir / run.bag))
    ResultsTable(study_dir).put(row)


def prepare_study_dir(study_dir: str | Path, study: str, runs: list[StudyRun],
                      fresh: bool = False) -> int:
    """
    Check a study directory before anything runs; return the number of bags adopted.

    Another configuration's manifest, finished bag or unfinished work is refused (ConfigError
    naming ``--fresh``); with ``fresh`` they, and every finished bag of ``runs``, are removed
    instead. Without a manifest, finished bags of this configuration get their results row.
    """
    from thymio_adapt.studies.seed002.bag import bag_config_yaml
    from thymio_adapt.studies.seed002.runner import CONFIG_FILE
    from thymio_adapt.running.manifest import bag_finished
    from thymio_adapt.running.results_table import ResultsTable, table_path

    study_dir = Path(study_dir)
    if not study_dir.exists():
        return 0
    manifest = Manifest.read(study_dir)
    if manifest is not None and (manifest.study != study or manifest.hash != study_hash(runs)):
        if not fresh:
            try:
                Manifest.prepare(study_dir, study, runs)   # raises, naming what differs
            except ConfigError as exc:
                raise ConfigError(f"{exc}; or rerun with --fresh to start it anew") from None
        for info in manifest.runs.values():  # the replaced configuration's runs go too
            if info.get("bag"):
                remove_path(study_dir / info["bag"])
                remove_path(study_dir / (info["bag"] + WORK_SUFFIX))
        remove_path(manifest.path)
        remove_path(table_path(study_dir))
        manifest = None
    adopt = []
    for run in runs:
        final = study_dir / run.bag
        work = final.with_name(final.name + WORK_SUFFIX)
        yaml_text = experiment_of(run).to_yaml()
        if fresh:
            remove_path(final)
            remove_path(work)
            continue
        if work.exists():
            old = (work / CONFIG_FILE).read_text() if (work / CONFIG_FILE).exists() else None
            if old != yaml_text:
                raise ConfigError(f"{work}: an unfinished run of another configuration is "
                                  f"there; {FRESH_HINT}")
        if final.exists():
            if bag_config_yaml(final) != yaml_text:
                raise ConfigError(f"{final}: a finished run of another configuration is there; "
                                  f"{FRESH_HINT}")
            if manifest is None and bag_finished(final, run.expected_records)[0]:
                adopt.append(run)
    if adopt:
        have = ResultsTable(study_dir).run_ids()
        for run in adopt:
            if run.run_id not in have:
                _adopt(study_dir, study, run)
    return len(adopt)


__all__ = ["experiment_of", "measures_of_bag", "prepare_study_dir", "run_seed002", "study_runs",
           "work_dir_of"]
