"""
Benchmark of the executors.

Seed 000's study (2 setups x 4 variants x 10 repetitions = 80 runs) with the local process pool and
with a private local Ray instance, same jobs, same seeds.

Prints the wall time of each, Ray's start-up/tear-down, and the overhead per run
((Ray - pool) / runs), and checks that both give the same summary.json (but for its provenance).
``python -m thymio_adapt.studies.seed000.ray_bench [--jobs 2] [--evaluations N] [--reps 10]``.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path
from typing import Any

STUDIES = ["studies/seed000_learning", "studies/seed000_evolution"]


def _one_study(
    name: str, overrides: list[str], reps: int | None, out: Path, executor
) -> tuple[list, float]:
    from thymio_adapt.running.execute import execute_study
    from thymio_adapt.studies.seed000.plugin import expand_study, run_seed000

    study, study_dir, runs = expand_study([name], overrides, out, reps)
    t = time.perf_counter()
    execute_study(runs, run_seed000, study_dir, executor, progress=False, study=study)
    return runs, time.perf_counter() - t


def bench_executors(
    jobs: int = 2, evaluations: int | None = None, reps: int = 10, root: str | Path | None = None
) -> dict[str, Any]:
    """Run both setups with each executor; returns (and prints) the figures."""
    from thymio_adapt.running.ray_pool import LocalPool, RayExecutor
    from thymio_adapt.studies.seed000.plugin import summary_from_table, summary_results

    overrides = [] if evaluations is None else [f"evaluations={evaluations}"]
    tmp = tempfile.TemporaryDirectory(prefix="ray-bench-", dir=root)
    base = Path(tmp.name)
    figures: dict[str, Any] = {
        "jobs": jobs,
        "evaluations": evaluations or "config default",
        "reps": reps,
    }
    summaries: dict[str, list[bytes]] = {}
    try:
        for label in ("pool", "ray"):
            total, n_runs, start_stop = 0.0, 0, 0.0
            summaries[label] = []
            for name in STUDIES:
                out = base / label / Path(name).name
                if label == "pool":
                    runs, wall = _one_study(name, overrides, reps, out, LocalPool(jobs))
                else:
                    # the study's wall includes Ray's start and stop; measure those alone too
                    runs, wall = _one_study(
                        name, overrides, reps, out, RayExecutor(None, num_cpus=jobs)
                    )
                    t1 = time.perf_counter()
                    with RayExecutor(None, num_cpus=jobs):
                        pass
                    start_stop += time.perf_counter() - t1
                total += wall
                n_runs += len(runs)
                summary_from_table(out, figures=False)
                summaries[label].append(summary_results(out))
            figures[label] = {
                "wall_seconds": round(total, 2),
                "runs": n_runs,
                "runs_per_minute": round(n_runs / total * 60, 1),
            }
            if label == "ray":
                figures[label]["start_stop_seconds_per_study"] = round(
                    start_stop / len(STUDIES), 2
                )
        runs = figures["pool"]["runs"]
        figures["overhead_per_run_seconds"] = round(
            (figures["ray"]["wall_seconds"] - figures["pool"]["wall_seconds"]) / runs, 3
        )
        figures["ratio_ray_to_pool"] = round(
            figures["ray"]["wall_seconds"] / figures["pool"]["wall_seconds"], 3
        )
        figures["same_summaries"] = summaries["pool"] == summaries["ray"]
    finally:
        tmp.cleanup()
    print(
        f"seed 000 study: {figures['pool']['runs']} runs ({len(STUDIES)} setups x 4 variants x "
        f"{reps} reps, "
        f"evaluations {figures['evaluations']}), {jobs} jobs"
    )
    print(
        f"  process pool : {figures['pool']['wall_seconds']:8.1f} s  "
        f"({figures['pool']['runs_per_minute']} runs/min)"
    )
    print(
        f"  local Ray    : {figures['ray']['wall_seconds']:8.1f} s  "
        f"({figures['ray']['runs_per_minute']} runs/min; "
        f"start+stop {figures['ray']['start_stop_seconds_per_study']} s per study)"
    )
    print(
        f"  Ray / pool   : {figures['ratio_ray_to_pool']:.3f}; overhead "
        f"{figures['overhead_per_run_seconds']:+.3f} s per run; "
        f"same summary.json: {figures['same_summaries']}"
    )
    return figures


def executors(jobs: int = 2, evaluations: int | None = None, reps: int = 10) -> int:
    """
    ``thymio-adapt bench --executors``.

    Seed 000's study (2 setups x 4 variants x ``reps``) on the local process pool and on a private
    local Ray instance: wall time of each, overhead per run, and whether both gave the same
    summary.json (exit 1 if not).
    """
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    figures = bench_executors(jobs, evaluations, reps)
    return 0 if figures["same_summaries"] else 1


def main(argv: list[str] | None = None) -> int:
    import argparse

    from thymio_adapt.running.execute import sigterm_unwinds

    p = argparse.ArgumentParser(prog="ray_bench", description=__doc__)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--evaluations", type=int, help="evaluations per robot (default: the configs')")
    p.add_argument("--reps", type=int, default=10)
    a = p.parse_args(argv)
    sigterm_unwinds()
    figures = bench_executors(a.jobs, a.evaluations, a.reps)
    return 0 if figures["same_summaries"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
