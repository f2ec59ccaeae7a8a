"""
Run a whole study: :func:`execute_study` (resumable, fault-tolerant, one progress bar).

Generic over the seed: it takes plain :class:`~.manifest.StudyRun` items and a picklable
``run_fn(run, bag_path) -> {"measures": {...}, "sim_seconds": s}``; each study plugs in its own
(its ``plugin`` module). Finished runs (results row present and outputs complete) are skipped,
unfinished ones lose their partial outputs and run again, each finished run is committed to the
results table at once. The bar counts runs done/total (finished earlier included), runs per minute
and the ETA, wherever the runs execute.

Imports :mod:`.manifest`, :mod:`.results_table`, :mod:`.ray_pool` and tqdm.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from thymio_adapt.running.manifest import (
    DONE,
    PENDING,
    STAGING,
    Manifest,
    StudyDirError,
    StudyRun,
    clear_staging,
    remove_path,
    run_finished,
)
from thymio_adapt.running.ray_pool import (
    Executor,
    LocalPool,
    RunFn,
    Task,
    place,
    study_marker,
    unpack_bag,
)
from thymio_adapt.running.results_table import ResultsTable, RunRow


@dataclass
class StudyResults:
    """What :func:`execute_study` did: every run's row (in ``runs`` order) and what was skipped."""

    study_dir: Path
    rows: list[dict[str, Any]]
    ran: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    wall_seconds: float = 0.0
    nodes: dict[str, str] = field(
        default_factory=dict
    )  # run id -> Ray node id (or host) it ran on

    @property
    def table(self) -> Path:
        return ResultsTable(self.study_dir).path


def plan(
    study_dir: Path, study: str, runs: list[StudyRun]
) -> tuple[Manifest, ResultsTable, list[StudyRun], list[str]]:
    """
    Check/create the manifest, decide which runs are finished, clean up the unfinished ones.

    Returns (manifest, table, runs to do, ids of finished runs).
    """
    manifest = Manifest.prepare(study_dir, study, runs)
    table = ResultsTable(study_dir)
    in_table = table.run_ids()
    todo, finished, stale = [], [], []
    for run in runs:
        ok = run.run_id in in_table and run_finished(study_dir, run)[0]
        if ok:
            finished.append(run.run_id)
            manifest.set_status(run.run_id, DONE, save=False)
            continue
        if run.run_id in in_table:
            stale.append(run.run_id)
        if run.bag is not None:
            remove_path(study_dir / run.bag)
        manifest.set_status(run.run_id, PENDING, save=False)
        todo.append(run)
    table.delete(stale)
    clear_staging(study_dir)
    manifest.save()
    study_marker(study_dir, manifest.hash).touch()
    return manifest, table, todo, finished


def execute_study(
    runs: list[StudyRun],
    run_fn: RunFn,
    study_dir: str | Path,
    executor: Executor | None = None,
    progress: bool = True,
    *,
    study: str | None = None,
) -> StudyResults:
    """
    Run every unfinished run of ``runs`` and return the rows of all runs.

    Run every unfinished run of ``runs`` on ``executor`` (default: this process) into ``study_dir``
    and return the rows of all runs. ``study`` (default: the directory's name) is recorded in the
    manifest; another study's directory is refused (StudyDirError).
    """
    study_dir = Path(study_dir)
    study = study or study_dir.name
    executor = executor or LocalPool(1)
    start = time.perf_counter()
    study_dir.mkdir(parents=True, exist_ok=True)
    with _StudyLock(study_dir):
        return _execute(runs, run_fn, study_dir, executor, progress, study, start)


class _StudyLock:
    """One driver per study directory at a time (an advisory lock on ``<study>/.lock``)."""

    def __init__(self, study_dir: Path) -> None:
        self.path = study_dir / ".lock"

    def __enter__(self):
        import fcntl

        self.f = self.path.open("a")
        try:
            fcntl.flock(self.f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self.f.close()
            raise StudyDirError(
                f"{self.path.parent} is being run by another process right now"
            ) from None
        return self

    def __exit__(self, *exc):
        self.f.close()
        return False


def _execute(
    runs, run_fn, study_dir: Path, executor: Executor, progress: bool, study: str, start: float
):
    from tqdm import tqdm

    manifest, table, todo, finished = plan(study_dir, study, runs)
    by_id = {r.run_id: r for r in runs}
    bar = tqdm(
        total=len(runs),
        initial=len(finished),
        unit="run",
        disable=not progress,
        dynamic_ncols=True,
        desc=study,
        file=sys.stderr,
        bar_format="{desc}: {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} runs "
        "[{elapsed}<{remaining}{postfix}]",
    )
    ran: list[str] = []
    nodes: dict[str, str] = {}
    t0 = time.monotonic()
    try:
        if todo:
            tasks = [Task(r, str(study_dir), manifest.hash) for r in todo]
            with executor:
                bar.set_postfix_str(executor.describe())
                for task, result in executor.run_unordered(run_fn, tasks):
                    _record(study_dir, study, table, manifest, by_id[task.run.run_id], result)
                    ran.append(task.run.run_id)
                    nodes[task.run.run_id] = result.get("node", result["host"])
                    per_min = len(ran) / max(time.monotonic() - t0, 1e-9) * 60
                    bar.set_postfix_str(f"{per_min:.1f} runs/min, last on {result['host']}")
                    bar.update(1)
    finally:
        bar.close()
        clear_staging(study_dir)
    rows = {r["run_id"]: r for r in table.rows()}
    missing = [r.run_id for r in runs if r.run_id not in rows]
    if missing:  # cannot happen unless the table was tampered with meanwhile
        raise RuntimeError(f"{len(missing)} run(s) have no results row: {missing[:5]}")
    return StudyResults(
        study_dir,
        [rows[r.run_id] for r in runs],
        ran,
        finished,
        time.perf_counter() - start,
        nodes,
    )


def _record(
    study_dir: Path,
    study: str,
    table: ResultsTable,
    manifest: Manifest,
    run: StudyRun,
    result: dict[str, Any],
) -> None:
    """Put a finished run's bag (when shipped back) in place, then its row, then the manifest."""
    if result.get("bag_archive") is not None and run.bag is not None:
        stage = study_dir / STAGING / f"driver-{run.run_id.replace('/', '_')}"
        remove_path(stage)
        stage.mkdir(parents=True)
        try:
            unpack_bag(result["bag_archive"], stage)
            place(stage / Path(run.bag).name, study_dir / run.bag)
        finally:
            remove_path(stage)
    ok, why = run_finished(study_dir, run)
    if not ok:
        raise RuntimeError(f"run {run.run_id} returned but its outputs are incomplete: {why}")
    now = datetime.now(timezone.utc).isoformat(timespec="seconds")
    table.put(
        RunRow(
            run.run_id,
            study,
            run.variant,
            run.config_id,
            run.config_hash,
            run.seed,
            run.bag,
            result["wall_seconds"],
            result.get("sim_seconds"),
            result["host"],
            attempts=int(result.get("attempts", 1)),
            finished_at=now,
            config=run.config,
            measures=result["measures"],
        )
    )
    manifest.set_status(run.run_id, DONE, host=result["host"])


def sigterm_unwinds() -> None:
    """
    SIGTERM (``timeout``, a batch scheduler) unwinds like Ctrl-C.

    Workers and a private Ray instance are stopped, finished runs stay recorded, the same command
    resumes.
    """
    import signal
    import threading

    def stop(signum, frame):
        raise KeyboardInterrupt(f"signal {signum}")

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, stop)


__all__ = ["StudyResults", "execute_study", "plan", "sigterm_unwinds"]
