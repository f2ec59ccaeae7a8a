"""
Seed 002's (DLES) ``thymio-adapt`` commands: ``run``, ``analyze``, ``config``, ``show``, ``bench``.

The command line hands a command over here (through :mod:`thymio_adapt.studies`) when its configs
or bags are seed-002 ones; the functions take the parsed arguments and return the exit code. Bad
input raises :class:`~thymio_adapt.config.ConfigError` (exit 2, no traceback) before anything runs.
"""

from __future__ import annotations

import sys
from pathlib import Path

from thymio_adapt.config import ConfigError


def _overrides(args) -> list[str]:
    if getattr(args, "evaluations", None) is not None:
        raise ConfigError(
            "--evaluations does not apply to seed-002 (DLES) configs; shorten a run with e.g. "
            "--set dles.budget.outer_generations=2 (or dles.budget=setup1..setup5), which "
            "names the variant after the change unless --name names it"
        )
    from thymio_adapt.running.study import cli_overrides

    return cli_overrides(args)


def print_summary(summary: dict, out: Path, file=None) -> None:
    """Print the final best fitness per variant and the Welch tests per arena."""
    file = file or sys.stdout
    variants = summary.get("variants", {})
    width = max([len(v) for v in variants] + [7])
    print(f"{'variant':<{width}}  {'n':>3}  final best fitness (mean [90% CI])", file=file)
    for name, v in variants.items():
        ci = v.get("final_best_fitness_ci90")
        ci_text = f"[{ci[0]:.3f}, {ci[1]:.3f}]" if ci else "(n < 2)"
        print(
            f"{name:<{width}}  {v['n']:>3}  {v['final_best_fitness_mean']:.3f} {ci_text}",
            file=file,
        )
    for arena, info in summary.get("arenas", {}).items():
        for r in info.get("comparisons", []):
            p, padj, ci = r.get("p_value"), r.get("p_adjusted"), r.get("difference_ci90")
            if r.get("difference") is None:
                continue
            ptxt = "n/a" if p is None else f"{p:.3g} (Holm {padj:.3g})"
            citxt = f" [{ci[0]:+.3f}, {ci[1]:+.3f}]" if ci else ""
            print(
                f"{arena}: {r['a']} - {r['b']} = {r['difference']:+.3f}{citxt}, Welch p = {ptxt}",
                file=file,
            )
    print(f"figures and summary.json in {out}", file=file)


#: ``thymio-adapt run SEED002_STUDY --ray [ADDRESS]`` is allowed (cli.py reads this).
def cmd_run(args) -> int:
    """
    Run a seed-002 study, then analyse its bags.

    Run a seed-002 study through :func:`~thymio_adapt.running.execute.execute_study` (one task per
    repetition; resumable per run and, inside a run, per outer generation), then analyse its bags.

    Without ``--ray`` the repetitions run one after the other in this process, each spreading a
    generation's evaluations over ``--jobs`` worker processes; with ``--ray`` each repetition is
    a Ray task (one CPU, evaluations in that task), ``--jobs`` CPUs for a private instance.
    """
    import functools

    from thymio_adapt.studies.seed002 import cost
    from thymio_adapt.studies.seed002.analysis import analyze_dles
    from thymio_adapt.studies.seed002.runner import dles_repetitions, expand_dles
    from thymio_adapt.studies.seed002.plugin import prepare_study_dir, run_seed002, study_runs
    from thymio_adapt.running.execute import execute_study
    from thymio_adapt.running.ray_pool import LocalPool, RunFailed, make_executor

    study, exps = expand_dles(args.configs, _overrides(args))
    workers = int(getattr(args, "jobs", 1) or 1)
    if workers < 1:
        raise ConfigError(f"--jobs: must be at least 1, got {workers}")
    ray = getattr(args, "ray", None)
    out = args.out or Path("runs") / study
    specs = [s for e in exps for s in dles_repetitions(e, out, args.reps)]
    runs = study_runs(specs, out)
    total = sum(s.evaluations for s in specs)
    if len(exps) > 1 and getattr(args, "name", None):
        raise ConfigError(f"--name: {study} holds {len(exps)} variants; --name names one")
    if getattr(args, "force", False):
        from thymio_adapt.running.manifest import check_study_dir

        check_study_dir(out, study, runs, force=True)  # deletes it first
    adopted = prepare_study_dir(out, study, runs, fresh=bool(getattr(args, "fresh", False)))
    where = (
        f"{workers} evaluation worker process(es)"
        if ray is None
        else "on Ray, one CPU per run" + (f" ({workers} CPUs)" if ray in ("", "local") else "")
    )
    print(
        f"{study}: {len(exps)} variant(s), {len(specs)} run(s), {total} evaluations, {where} -> "
        f"{out} "
        f"(a rerun continues unfinished runs)"
        + (f"; {adopted} finished bag(s) adopted" if adopted else ""),
        file=sys.stderr,
    )
    if total >= cost.PROJECT_ABOVE:
        print(cost.projection_text(cost.projection(specs)), file=sys.stderr)
    if ray is None:
        executor = LocalPool(1)
        run_fn = functools.partial(run_seed002, workers=workers, progress=not args.quiet)
    else:
        executor = make_executor(workers, ray)
        run_fn = functools.partial(run_seed002, workers=1)
    try:  # the study directory made absolute: Ray workers have a working directory of their own
        res = execute_study(
            runs, run_fn, out.resolve(), executor, progress=not args.quiet, study=study
        )
    except RunFailed as exc:
        print(f"thymio-adapt: {exc}", file=sys.stderr)
        return 1
    ran = [r for r in res.rows if r["run_id"] in set(res.ran)]
    if ran:
        wall = sum(r["wall_seconds"] or 0.0 for r in ran)
        resumed = [r for r in ran if r["measures"].get("resumed_evaluations")]
        done = sum(
            r["measures"]["evaluations"] - (r["measures"].get("resumed_evaluations") or 0)
            for r in ran
        )
        print(
            f"{done} evaluations in {wall:.1f} s of run time ({done / max(wall, 1e-9):.2f} "
            "evaluations/s); "
            f"{len(resumed)} run(s) resumed, {len(res.skipped)} already finished; study wall "
            f"{res.wall_seconds:.1f} s",
            file=sys.stderr,
        )
    else:
        print(f"0 run(s) done: all {len(res.skipped)} already finished", file=sys.stderr)
    summary = analyze_dles([out], out)
    print_summary(summary, out)
    return 0


def cmd_analyze(args) -> int:
    from thymio_adapt.studies.seed002.analysis import analyze_dles
    from thymio_adapt.analysis.load import AnalysisError

    out = args.out
    try:
        summary = analyze_dles(args.dirs, out)
    except AnalysisError as exc:
        raise ConfigError(str(exc)) from None
    print_summary(summary, out)
    return 0


def cmd_dump(args) -> int:
    """``thymio-adapt config``: every resolved experiment."""
    from thymio_adapt.studies.seed002.runner import expand_dles

    _, exps = expand_dles(args.configs, args.overrides)
    print("---\n".join(e.to_yaml() for e in exps), end="")
    return 0


def cmd_show(args) -> int:
    from thymio_adapt.studies.seed002.show import show_best

    return show_best(args.bag, out=args.out, gui=args.gui)


def cmd_bench(args) -> int:
    """
    Measure evaluations per second and real-time factor per physics setting.

    Projected study cost.
    """
    from thymio_adapt.studies.seed002.bench import bench_dles
    from thymio_adapt.studies.seed002.convergence import LADDER
    from thymio_adapt.studies.seed002.runner import expand_dles

    _, exps = expand_dles([args.config], list(getattr(args, "overrides", []) or []))
    arena = exps[0].dles.arena
    physics = exps[0].dles.physics
    own = (physics.substeps, physics.solver_iterations)
    ladder = (LADDER[0],) if args.quick else LADDER
    res = bench_dles(
        n_bodies=4 if args.quick else 12,
        arena=arena,
        backend=physics.backend,
        settings=ladder + ((own,) if own not in ladder else ()),
    )
    chosen = res["settings"].get(own)
    if chosen:
        print(
            f"bench (seed 002, {arena}): {chosen['evaluations_per_second']:.2f} evaluations/s per "
            "core, "
            f"median body {chosen['median_realtime_factor']:.0f}x real time; full study "
            "(3 arenas x 3 variants x 20 repetitions, Table I) "
            f"~{chosen['projected_core_hours']:.0f} core-hours"
        )
    return 0


def cmd_rerun(args) -> int:
    """``thymio-adapt rerun BAG``: the run again from the bag, record by record."""
    from thymio_adapt.running.rerun import rerun_command
    from thymio_adapt.studies.seed002.rerun import rerun_seed002

    return rerun_command(args, rerun_seed002)


__all__ = [
    "cmd_analyze",
    "cmd_bench",
    "cmd_dump",
    "cmd_rerun",
    "cmd_run",
    "cmd_show",
    "print_summary",
]
