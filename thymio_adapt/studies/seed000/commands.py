"""
Seed 000's ``thymio-adapt`` commands: ``run``, ``analyze``, ``config``, ``rerun``.

The functions take the parsed arguments and return the exit code; bad input raises
:class:`~thymio_adapt.config.ConfigError` (exit 2, no traceback) before anything runs.
"""

from __future__ import annotations

import sys
from pathlib import Path

from thymio_adapt.config import ConfigError


def cmd_run(args) -> int:
    from thymio_adapt.running.execute import execute_study, sigterm_unwinds
    from thymio_adapt.running.manifest import check_study_dir
    from thymio_adapt.running.ray_pool import make_executor
    from thymio_adapt.running.runner import repetitions
    from thymio_adapt.running.study import cli_overrides, expand_all
    from thymio_adapt.studies.seed000.plugin import run_seed000, study_runs, summary_from_table

    study, configs = expand_all(args.configs, cli_overrides(args))
    if args.reps is not None and args.reps < 1:
        raise ConfigError("--reps: must be at least 1")
    out = args.out or Path("runs") / study
    specs = [s for c in configs for s in repetitions(c, out, args.reps)]
    runs = study_runs(specs, out)
    check_study_dir(out, study, runs, force=getattr(args, "force", False))
    print(
        f"{study}: {len(configs)} variant(s) × {len(specs) // len(configs)} repetition(s) -> "
        f"{out} "
        "(the same command again resumes it)",
        file=sys.stderr,
    )
    sigterm_unwinds()
    res = execute_study(
        runs,
        run_seed000,
        out,
        make_executor(args.jobs, args.ray),
        progress=not args.quiet,
        study=study,
    )
    ran = set(res.ran)
    wall = sum(r["wall_seconds"] or 0.0 for r in res.rows if r["run_id"] in ran)
    sim = sum(r["sim_seconds"] or 0.0 for r in res.rows if r["run_id"] in ran)
    if ran:
        print(
            f"{len(ran)} run(s) done on {len(set(res.nodes.values()))} node(s), "
            f"{len(res.skipped)} already "
            f"finished; simulated {sim / 3600:.2f} h in {wall:.1f} s of run time "
            f"({sim / max(wall, 1e-9):.0f}x real time)",
            file=sys.stderr,
        )
    else:
        print(f"0 run(s) done: all {len(res.skipped)} already finished", file=sys.stderr)
    # the same summary.json as `analyze` of the bags, without reading them
    summary = summary_from_table(out)
    print_summary(summary, out)
    return 0


def cmd_analyze(args) -> int:
    from thymio_adapt.analysis import analyze

    out = args.out
    summary = None
    if len(args.dirs) == 1 and (args.dirs[0] / "results.sqlite").is_file():
        from thymio_adapt.analysis.load import AnalysisError
        from thymio_adapt.studies.seed000.plugin import summary_from_table

        try:  # a study's results table: no bag reopened
            summary = summary_from_table(args.dirs[0], out)
        except AnalysisError:  # a table without every measure (an older version): read the bags
            summary = None
    if summary is None:
        summary = analyze(args.dirs, out)
    print_summary(summary, out)
    return 0


def print_summary(summary: dict, out: Path) -> None:
    """Print the final normalised fitness per variant."""
    variants = summary.get("variants", {})
    width = max([len(v) for v in variants] + [7])
    print(f"{'variant':<{width}}  {'n':>3}  final normalised fitness (mean [90% CI])")
    for name, v in variants.items():
        ci = v.get("final_fitness_ci90")
        ci_text = f"[{ci[0]:.3f}, {ci[1]:.3f}]" if ci else "(n < 2)"
        print(f"{name:<{width}}  {v['n']:>3}  {v['final_fitness_mean']:.3f} {ci_text}")
    print(f"figures and summary.json in {out}")


def cmd_dump(args) -> int:
    """``thymio-adapt config``: every resolved experiment (or its ROS parameters)."""
    from thymio_adapt.running.study import expand_all

    _, configs = expand_all(args.configs, args.overrides)
    for c in configs:
        if args.ros_params:
            from thymio_adapt.ros.params import params_yaml

            text = (
                f"# ROS 2 parameters of every thymio_adapt node for experiment {c.name}\n"
                + params_yaml(c)
            )
        else:
            text = c.to_yaml()
        print(text, end="---\n" if len(configs) > 1 else "")
    return 0


def cmd_rerun(args) -> int:
    from thymio_adapt.running.rerun import rerun, rerun_command

    def rerun_bag(bag, graph: bool = False):
        run_graph = None
        if graph:
            from thymio_adapt.ros.launcher import run_graph
        return rerun(bag, graph=graph, run_graph=run_graph)

    return rerun_command(args, rerun_bag, graph=True)
