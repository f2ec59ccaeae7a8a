"""
``thymio-adapt``.

Run experiments in simulation, analyse bags, benchmark, launch the ROS swarm. This module imports
the standard library and the argument checks only: everything heavier (the configuration with its
plug-ins, numba, the studies) is imported inside :func:`main`'s guard, so a Ctrl-C that comes while
the tool is still starting ends it with "interrupted" (exit 130), not a traceback.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from thymio_adapt.cli_checks import (
    debug,
    describe_error,
    domain_int,
    existing_path,
    jobs_int,
    out_dir,
    positive_int,
    positive_seconds,
    seed_int,
)


def _common_run_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--seed", type=seed_int, help="base seed (repetition r runs with seed + r)")
    p.add_argument(
        "--evaluations",
        type=positive_int,
        help="evaluations per robot (shortens a run for a quick look)",
    )
    p.add_argument("--out", type=out_dir, help="output directory (default: runs/<study>)")
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a config field, e.g. --set social.threshold=0.75 (repeatable); a variant "
        "changed so gets a new name (<name>__<field>-<value>...) unless --name gives one",
    )
    p.add_argument(
        "--name",
        help="name of the variant made by --set (the default is derived from the changes)",
    )


def _overrides(args) -> list[str]:
    from thymio_adapt.running.study import cli_overrides

    return cli_overrides(args)


def cmd_list(args) -> int:
    """Every shipped experiment and study, with where it lives (source tree or installed share)."""
    from thymio_adapt.config import ConfigError

    from thymio_adapt.running.study import config_dirs, read_yaml

    dirs = config_dirs()
    if not dirs:
        raise ConfigError(
            "no shipped configs found (neither a source tree nor an installed share directory)"
        )
    base = dirs[0]
    print(f"shipped configs in {base}")
    for kind in ("studies", "experiments"):
        files = sorted((base / kind).glob("*.yaml"))
        print(f"{kind} ({len(files)}):")
        for f in files:
            try:
                data = read_yaml(f)
            except ConfigError:
                data = {}
            detail = ""
            if kind == "studies" and isinstance(data, dict) and data.get("experiments"):
                detail = f"  {len(data.get('experiments') or [])} experiments"
            print(f"  {f.stem}{detail}")
    print("run one with: thymio-adapt run NAME  (thymio-adapt config NAME shows it resolved)")
    return 0


def cmd_rerun(args) -> int:
    from thymio_adapt import studies

    return _of_bag(studies, args.bag).rerun(args)


def cmd_run(args) -> int:
    from thymio_adapt import studies

    return studies.for_configs(args.configs).run(args)


def cmd_analyze(args) -> int:
    from thymio_adapt import studies

    if args.out is None:  # the single input directory, else ./analysis (every study)
        one = len(args.dirs) == 1 and args.dirs[0].is_dir()
        args.out = args.dirs[0] if one else Path("analysis")
    return studies.for_results(args.dirs).analyze(args)


def cmd_bench(args) -> int:
    from thymio_adapt import studies

    if args.config is not None:  # a study's own bench (seed 002: physics settings, core-hours)
        return studies.for_configs([args.config]).bench(args)
    if args.executors:  # process pool vs local Ray on seed 000's study
        from thymio_adapt.studies.seed000.ray_bench import executors

        return executors(jobs=args.jobs, evaluations=args.evaluations, reps=args.reps)
    from thymio_adapt.running.bench import main as bench_main

    evaluations = 800 if args.evaluations is None else args.evaluations
    graph = None
    if not args.no_graph:
        from thymio_adapt.ros.graph_bench import graph_bench as graph
    code = bench_main(quick=args.quick, evaluations=evaluations, graph=graph)
    for study in studies.all_studies():
        study.bench_section(args.quick)
    return code


def _of_bag(studies, bag: Path):
    from thymio_adapt.config import ConfigError
    if not bag.exists():
        raise ConfigError(f"{bag}: no such file or directory")
    if not ((bag / "metadata.yaml").is_file() or bag.suffix == ".mcap"):
        raise ConfigError(f"{bag}: not a bag (a rosbag2 directory with metadata.yaml, or .mcap)")
    return studies.for_bag(bag)


def cmd_show(args) -> int:
    from thymio_adapt import studies

    return _of_bag(studies, args.bag).show(args)


def cmd_swarm(args) -> int:
    from thymio_adapt.config import ConfigError
    from thymio_adapt import studies
    from thymio_adapt.adapt.clocks import require_lockstep
    from thymio_adapt.ros.launcher import swarm
    from thymio_adapt.running.study import expand_all

    plan = studies.for_configs([args.config]).graph_plan()
    _, configs = expand_all([args.config], _overrides(args))
    if len(configs) != 1:
        raise ConfigError(f"swarm runs one experiment; {args.config} holds {len(configs)}")
    require_lockstep(configs[0])
    return swarm(
        configs[0],
        args.out,
        quiet=args.quiet,
        process_per_node=args.process_per_node,
        domain_id=args.domain_id,
        deadline=args.deadline,
        record_all=args.record_all,
        lockstep=args.lockstep,
        plan=plan,
    )


def cmd_dump(args) -> int:
    from thymio_adapt import studies

    return studies.for_configs(args.configs).config(args)


def build_parser() -> argparse.ArgumentParser:
    from thymio_adapt import __version__

    p = argparse.ArgumentParser(
        prog="thymio-adapt", description=__doc__.replace("``", "").replace("\n", " ").strip()
    )
    p.add_argument(
        "--version", action="version", version=f"thymio-adapt {__version__} (ROS 2 jazzy)"
    )
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser(
        "run", help="run experiments in the in-process simulator, write bags, analyse"
    )
    r.add_argument(
        "configs",
        nargs="*",
        help="experiment or study YAML files, or shipped config names "
        "(default: the seed 000 learning study)",
    )
    r.add_argument(
        "--reps", type=positive_int, help="repetitions per experiment (default: from the config)"
    )
    r.add_argument(
        "--jobs",
        type=jobs_int,
        default=1,
        help="runs in parallel processes (default 1); "
        "with --ray alone, the CPUs of the private Ray instance",
    )
    r.add_argument(
        "--ray",
        nargs="?",
        const="local",
        default=None,
        metavar="ADDRESS",
        help="run on Ray: alone, a private local instance (127.0.0.1 only, nothing left behind); "
        "ADDRESS (host:port of `ray start --head`, or auto): join that cluster",
    )
    r.add_argument(
        "--force",
        action="store_true",
        help="delete an existing output folder first (default: "
        "resume the study that made it; refuse anything else)",
    )
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.add_argument(
        "--fresh",
        action="store_true",
        help="seed 002: start unfinished or finished runs anew "
        "(default: continue them; --jobs is then the number of evaluation worker processes)",
    )
    r.add_argument(
        "--baseline",
        type=Path,
        help="seed 001: the baseline study directory whose ranking "
        "seed001_robot_to_robot uses (default: runs/seed001_baseline next to --out)",
    )
    _common_run_args(r)
    r.set_defaults(func=cmd_run)

    a = sub.add_parser("analyze", help="figures and summary.json from bags")
    a.add_argument("dirs", nargs="+", type=existing_path, help="bags or directories holding bags")
    a.add_argument(
        "--out", type=out_dir, help="output directory (default: the single input directory)"
    )
    a.set_defaults(func=cmd_analyze)

    b = sub.add_parser(
        "bench", help="real-time factor of the 6-robot world and one full evolution run"
    )
    b.add_argument("--quick", action="store_true", help="shorter measurement")
    b.add_argument(
        "--evaluations",
        type=positive_int,
        help="evaluations per robot of the timed run (default 800); "
        "with --executors, of every study run (default: the configs')",
    )
    b.add_argument(
        "--executors",
        action="store_true",
        help="seed 000's study (2 setups x 4 variants x --reps) "
        "on the local process pool and on local Ray: wall time of each and the overhead per run",
    )
    b.add_argument(
        "--jobs",
        type=jobs_int,
        default=2,
        help="with --executors: processes / Ray CPUs (default 2)",
    )
    b.add_argument(
        "--reps",
        type=positive_int,
        default=10,
        help="with --executors: repetitions per variant " "(default 10)",
    )
    b.add_argument("--no-graph", action="store_true", help="skip the ROS 2 graph measurement")
    b.add_argument(
        "config",
        nargs="?",
        help="seed 002: a DLES config (e.g. seed002_escape_amphitheatre_lamarckian): "
        "evaluations/s per physics setting and the projected core-hours of the full study",
    )
    b.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    b.set_defaults(func=cmd_bench)

    s = sub.add_parser(
        "show",
        help="seed 002: replay the best robot of a run (pybullet GUI, or a trajectory "
        "PNG without a display)",
    )
    s.add_argument("bag", type=Path, help="a seed-002 bag")
    s.add_argument("--best", action="store_true", required=True, help="the best robot of the run")
    s.add_argument("--out", type=Path, help="PNG path without a display (default: <bag>_best.png)")
    s.add_argument(
        "--gui",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="force (or, with --no-gui, forbid) the GUI (default: GUI when DISPLAY is set)",
    )
    s.set_defaults(func=cmd_show)

    w = sub.add_parser(
        "swarm", help="run the ROS 2 graph of a simulated swarm (separate processes, DDS)"
    )
    w.add_argument("config", help="experiment YAML file or shipped config name")
    w.add_argument("--robots", type=positive_int, help="number of robots")
    w.add_argument(
        "--domain-id",
        type=domain_int,
        help="ROS_DOMAIN_ID, which must hold no nodes (default: "
        "$ROS_DOMAIN_ID, else a free one)",
    )
    w.add_argument(
        "--deadline",
        type=positive_seconds,
        help="wall seconds after which the run is stopped " "cleanly (exit code 124)",
    )
    w.add_argument(
        "--process-per-node",
        action="store_true",
        help="every node in a process of its own (default: one process per robot holding its "
        "hal, engine and social nodes, as on a robot's own computer)",
    )
    w.add_argument(
        "--lockstep",
        choices=("shm", "dds"),
        default="shm",
        help="how the arena's ticks and the robots' answers travel: shm (shared memory and "
        "pipes, robot processes on this host; the default) or dds (/arena/tick and sim/wheels "
        "topics, as ros2 launch does); with --process-per-node always dds",
    )
    w.add_argument("--quiet", action="store_true", help="no progress bar")
    w.add_argument(
        "--record-all",
        action="store_true",
        help="also record /tf, /tf_static, /clock and the "
        "robots' proximity topics in the bag (for replay in RViz/Foxglove; slower)",
    )
    _common_run_args(w)
    w.set_defaults(func=cmd_swarm)

    d = sub.add_parser("config", help="print the fully resolved configuration(s)")
    d.add_argument("configs", nargs="*")
    d.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    d.add_argument(
        "--ros-params", action="store_true", help="as a ros__parameters file for the nodes"
    )
    d.set_defaults(func=cmd_dump)

    li = sub.add_parser("list", help="every shipped experiment and study config")
    li.set_defaults(func=cmd_list)

    rr = sub.add_parser(
        "rerun",
        help="re-run a recorded run from its bag (config, seed) and report, record by "
        "record, whether it matches; names a software version mismatch",
    )
    rr.add_argument("bag", type=Path, help="a run's bag (rosbag2 directory or .mcap)")
    rr.add_argument(
        "--graph",
        action="store_true",
        help="re-run through the ROS 2 graph instead of the batch "
        "runner (the two give the same records)",
    )
    rr.set_defaults(func=cmd_rerun)
    return p


def _plain_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """Show a Python warning as one line of the tool's own (no file, line or class name)."""
    print(f"thymio-adapt: warning: {message}", file=file or sys.stderr)


def main(argv: list[str] | None = None) -> int:
    import warnings

    args = build_parser().parse_args(argv)
    if not debug():
        warnings.showwarning = _plain_warning
    again = "; run the same command again to resume" if args.command == "run" else ""
    try:
        from thymio_adapt.config import ConfigError  # the plug-ins load here
    except KeyboardInterrupt:
        print("thymio-adapt: interrupted", file=sys.stderr)
        return 130
    try:
        return args.func(args)
    except ConfigError as exc:
        print(f"thymio-adapt: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"thymio-adapt: interrupted{again}", file=sys.stderr)
        return 130
    except Exception as exc:  # never a traceback for the user (THYMIO_ADAPT_DEBUG=1 shows it)
        if debug():
            raise
        print(f"thymio-adapt: {describe_error(exc)}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
