"""
Seed 001's (robot-to-robot NEAT) ``thymio-adapt`` commands: ``run``, ``analyze``, ``config``.

The command line hands a command over here (through :mod:`thymio_adapt.studies`) when its configs
(a design study, or an experiment with ``learning.type: neat``) or bags (NeatFitnessRecord) are
seed-001 ones. Runs go through :func:`~thymio_adapt.running.execute.execute_study` with
:func:`~.plugin.run_seed001` (resumable: a rerun continues an interrupted study; ``--jobs`` local
processes, or ``--ray``), then :func:`~.analysis.analyze_r2r` over the study's bags (and, for a
study ranked by another, that study's bags: the 1-robot comparison). Bad input raises ConfigError
(exit 2, no traceback) before anything runs.
"""

from __future__ import annotations

import sys
from pathlib import Path

from thymio_adapt.config import ConfigError


def _overrides(args) -> list[str]:
    from thymio_adapt.running.study import cli_overrides

    return cli_overrides(args)


def _one_experiment(configs) -> None:
    """Refuse ``--name`` for a design study: it names its variants by configuration and robots."""
    from thymio_adapt.running.study import find_config, read_yaml
    from thymio_adapt.studies.seed001.plugin import is_r2r_study_data

    if len(configs) != 1 or is_r2r_study_data(read_yaml(find_config(configs[0]))):
        raise ConfigError(
            "--name names the variant of one seed-001 experiment; a design study names its "
            "variants by configuration and robots (cNN_kR)"
        )


def print_summary(summary: dict, out: Path, file=None) -> None:
    from thymio_adapt.studies.seed001.analysis import format_table

    file = file or sys.stdout
    if summary.get("comparisons"):
        print(format_table(summary), file=file)
    else:  # no robot-to-robot comparison: every experiment, the 1-robot ones in rank order
        ranks = summary.get("ranks", {})
        exps = summary["experiments"]
        order = sorted(exps, key=lambda n: (ranks.get(n.rsplit("_r", 1)[0], 10**9), n))
        width = max([len(n) for n in exps] + [10])
        print(
            f"{'experiment':<{width}} {'rank':>4} {'runs':>4} quality [q1, q3]    SR    PF",
            file=file,
        )
        for n in order:
            e, q = exps[n], exps[n]["quality"]
            rank = ranks.get(n.rsplit("_r", 1)[0]) if e["robots"] == 1 else None
            print(
                f"{n:<{width}} {rank if rank else '-':>4} {e['runs']:>4} {q['median']:.2f} "
                f"[{q['q1']:.2f}, "
                f"{q['q3']:.2f}]  {e['SR']:.2f}  {e['PF']:.2f}",
                file=file,
            )
    print(f"figures and summary.json in {out}", file=file)


def cmd_run(args) -> int:
    from thymio_adapt.studies.seed001.analysis import analyze_r2r
    from thymio_adapt.running.execute import execute_study
    from thymio_adapt.studies.seed001.plugin import expand_r2r, run_seed001, selection
    from thymio_adapt.running.manifest import check_study_dir
    from thymio_adapt.running.ray_pool import RunFailed, make_executor

    jobs = int(getattr(args, "jobs", 1) or 1)
    if jobs < 1:
        raise ConfigError(f"--jobs: must be at least 1, got {jobs}")
    if args.reps is not None and args.reps < 1:
        raise ConfigError("--reps: must be at least 1")
    baseline = getattr(args, "baseline", None)
    if getattr(args, "name", None):
        _one_experiment(args.configs)
    study, out, runs = expand_r2r(args.configs, _overrides(args), args.out, args.reps, baseline)
    check_study_dir(out, study, runs, force=getattr(args, "force", False))
    total = sum(r.expected_records["/*/fitness"] for r in runs)
    print(
        f"{study}: {len(runs)} run(s), {total} evaluations, {jobs} job(s) -> {out} "
        f"(a rerun continues an unfinished study)",
        file=sys.stderr,
    )
    try:
        res = execute_study(
            runs,
            run_seed001,
            out,
            make_executor(jobs, getattr(args, "ray", None)),
            progress=not args.quiet,
            study=study,
        )
    except RunFailed as exc:
        print(f"thymio-adapt: {exc}", file=sys.stderr)
        return 1
    wall = sum(r["wall_seconds"] or 0.0 for r in res.rows)
    steps = sum(r["measures"].get("robot_steps") or 0 for r in res.rows)
    print(
        f"{len(res.ran)} run(s) done, {len(res.skipped)} already finished; {steps:.3g} "
        "robot-steps in "
        f"{wall:.1f} s of run time ({steps / max(wall, 1e-9):.3g} robot-steps/s per job); "
        f"study wall {res.wall_seconds:.1f} s",
        file=sys.stderr,
    )
    inputs = [out]
    chosen = selection(args.configs, out, baseline)
    for info in chosen.values():
        if "ranking" in info and Path(info["ranking"]).resolve() != out.resolve():
            inputs.append(Path(info["ranking"]))
    summary = analyze_r2r(
        inputs, out, extra={"study": study, "selection": chosen}, prefer_tables=True
    )
    print_summary(summary, out)
    return 0


def cmd_analyze(args) -> int:
    from thymio_adapt.analysis.load import AnalysisError
    from thymio_adapt.studies.seed001.analysis import analyze_r2r

    out = args.out
    try:
        summary = analyze_r2r(args.dirs, out)
    except (AnalysisError, FileNotFoundError) as exc:
        raise ConfigError(str(exc)) from None
    print_summary(summary, out)
    return 0


def cmd_dump(args) -> int:
    """
    ``thymio-adapt config``.

    The resolved experiment of every variant (first repetition's seed).
    """
    import json

    import yaml

    from thymio_adapt.studies.seed001.plugin import expand_r2r

    _, _, runs = expand_r2r(
        args.configs, list(args.overrides), reps=1, baseline=getattr(args, "baseline", None)
    )
    docs = [
        f"# {r.variant}, seed001: {json.dumps(r.config['seed001'], sort_keys=True)}\n"
        + yaml.safe_dump(r.config["experiment"], sort_keys=False)
        for r in runs
    ]
    print("---\n".join(docs), end="")
    return 0


def cmd_rerun(args) -> int:
    """``thymio-adapt rerun BAG``: the run again from the bag, record by record."""
    from thymio_adapt.running.rerun import rerun_command
    from thymio_adapt.studies.seed001.rerun import rerun_seed001

    return rerun_command(args, rerun_seed001)


__all__ = ["cmd_analyze", "cmd_dump", "cmd_rerun", "cmd_run", "print_summary"]
