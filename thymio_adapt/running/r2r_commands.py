"""
The ``thymio-adapt`` subcommands for seed 001 (robot-to-robot NEAT): ``run`` and ``analyze``.

``cli.py`` hands a command over here when its configs or bags are seed-001 ones
(:func:`is_r2r_run`: a design study or an experiment with ``learning.type: neat``;
:func:`is_r2r_analysis`: a NeatFitnessRecord bag) -- the same dispatch as seed 002's
:mod:`.dles_commands`. Runs go through :func:`~.execute.execute_study` with
:func:`~.r2r_study.run_seed001` (resumable: a rerun continues an interrupted study; ``--jobs``
local processes, or ``--ray``), then :func:`~thymio_adapt.analysis.r2r_analysis.analyze_r2r` over
the study's bags (and, for a study ranked by another, that study's bags: the 1-robot
comparison). Bad input raises ConfigError (exit 2, no traceback) before anything runs.

May import everything but ``ros``.
"""

from __future__ import annotations

import sys
from pathlib import Path

from ..config import ConfigError


def is_r2r_run(configs) -> bool:
    from .r2r_study import claims

    return bool(configs) and all(claims(c) for c in configs)


def is_r2r_analysis(dirs) -> bool:
    from ..analysis.r2r_analysis import contains_r2r_bags

    return contains_r2r_bags(dirs)


def _overrides(args) -> list[str]:
    out = list(getattr(args, "overrides", []) or [])
    if getattr(args, "seed", None) is not None:
        out.append(f"seed={args.seed}")
    if getattr(args, "evaluations", None) is not None:
        out.append(f"evaluations={args.evaluations}")
    return out


def print_summary(summary: dict, out: Path, file=None) -> None:
    from ..analysis.r2r_analysis import format_table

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
    from ..analysis.r2r_analysis import analyze_r2r
    from .execute import execute_study
    from .r2r_study import expand_r2r, run_seed001, selection
    from .ray_pool import RunFailed, make_executor

    jobs = int(getattr(args, "jobs", 1) or 1)
    if jobs < 1:
        raise ConfigError(f"--jobs: must be at least 1, got {jobs}")
    if args.reps is not None and args.reps < 1:
        raise ConfigError("--reps: must be at least 1")
    baseline = getattr(args, "baseline", None)
    study, out, runs = expand_r2r(args.configs, _overrides(args), args.out, args.reps, baseline)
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
    from ..analysis.load import AnalysisError
    from ..analysis.r2r_analysis import analyze_r2r

    out = args.out or (
        args.dirs[0] if len(args.dirs) == 1 and args.dirs[0].is_dir() else Path("analysis")
    )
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

    from .r2r_study import expand_r2r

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


__all__ = ["cmd_analyze", "cmd_dump", "cmd_run", "is_r2r_analysis", "is_r2r_run", "print_summary"]
