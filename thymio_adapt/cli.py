"""``thymio-adapt``: run experiments in simulation, analyse bags, benchmark, launch the ROS swarm."""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

from .config import ConfigError


def _common_run_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--seed", type=int, help="base seed (repetition r runs with seed + r)")
    p.add_argument("--evaluations", type=int, help="evaluations per robot (shortens a run for a quick look)")
    p.add_argument("--out", type=Path, help="output directory (default: runs/<study>)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config field, e.g. --set social.threshold=0.75 (repeatable)")


def _overrides(args) -> list[str]:
    out = list(args.overrides)
    if args.seed is not None:
        out.append(f"seed={args.seed}")
    if args.evaluations is not None:
        out.append(f"evaluations={args.evaluations}")
    if getattr(args, "robots", None) is not None:
        out.append(f"robots={args.robots}")
    return out


def cmd_run(args) -> int:
    from .analysis import analyze
    from .runner import repetitions, run_many
    from .study import expand_all

    study, configs = expand_all(args.configs, _overrides(args))
    if args.reps is not None and args.reps < 1:
        raise ConfigError("--reps: must be at least 1")
    out = args.out or Path("runs") / study
    specs = [s for c in configs for s in repetitions(c, out, args.reps)]
    for s in specs:
        if s.bag.exists():
            shutil.rmtree(s.bag)
    print(f"{study}: {len(configs)} variant(s) × {len(specs) // len(configs)} repetition(s) -> {out}",
          file=sys.stderr)
    times = run_many(specs, jobs=args.jobs, show_progress=not args.quiet)
    wall = sum(t[0] for t in times)
    sim = sum(t[1] for t in times)
    print(f"simulated {sim / 3600:.2f} h in {wall:.1f} s of run time ({sim / max(wall, 1e-9):.0f}x real time)",
          file=sys.stderr)
    summary = analyze([out], out)
    _print_summary(summary, out)
    return 0


def cmd_analyze(args) -> int:
    from .analysis import analyze

    out = args.out or (args.dirs[0] if len(args.dirs) == 1 and args.dirs[0].is_dir() else Path("analysis"))
    summary = analyze(args.dirs, out)
    _print_summary(summary, out)
    return 0


def _print_summary(summary: dict, out: Path) -> None:
    variants = summary.get("variants", {})
    width = max([len(v) for v in variants] + [7])
    print(f"{'variant':<{width}}  {'n':>3}  final normalised fitness (mean [90% CI])")
    for name, v in variants.items():
        ci = v.get("final_fitness_ci90")
        ci_text = f"[{ci[0]:.3f}, {ci[1]:.3f}]" if ci else "(n < 2)"
        print(f"{name:<{width}}  {v['n']:>3}  {v['final_fitness_mean']:.3f} {ci_text}")
    print(f"figures and summary.json in {out}")


def cmd_bench(args) -> int:
    from .bench import main as bench_main

    return bench_main(quick=args.quick, evaluations=args.evaluations, graph=not args.no_graph)


def cmd_swarm(args) -> int:
    from .ros.launcher import swarm
    from .study import expand_all

    _, configs = expand_all([args.config], _overrides(args))
    if len(configs) != 1:
        raise ConfigError(f"swarm runs one experiment; {args.config} holds {len(configs)}")
    return swarm(configs[0], args.out, quiet=args.quiet, process_per_node=args.process_per_node,
                 domain_id=args.domain_id)


def cmd_dump(args) -> int:
    from .study import expand_all

    _, configs = expand_all(args.configs, args.overrides)
    for c in configs:
        if args.ros_params:
            from .ros.params import params_yaml

            text = f"# ROS 2 parameters of every thymio_adapt node for experiment {c.name}\n" + params_yaml(c)
        else:
            text = c.to_yaml()
        print(text, end="---\n" if len(configs) > 1 else "")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="thymio-adapt", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("run", help="run experiments in the in-process simulator, write bags, analyse")
    r.add_argument("configs", nargs="*", help="experiment or study YAML files, or shipped config names "
                   "(default: the seed 000 learning study)")
    r.add_argument("--reps", type=int, help="repetitions per experiment (default: from the config)")
    r.add_argument("--jobs", type=int, default=1, help="runs in parallel processes (default 1)")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    _common_run_args(r)
    r.set_defaults(func=cmd_run)

    a = sub.add_parser("analyze", help="figures and summary.json from bags")
    a.add_argument("dirs", nargs="+", type=Path, help="bags or directories holding bags")
    a.add_argument("--out", type=Path, help="output directory (default: the single input directory)")
    a.set_defaults(func=cmd_analyze)

    b = sub.add_parser("bench", help="real-time factor of the 6-robot world and one full evolution run")
    b.add_argument("--quick", action="store_true", help="shorter measurement")
    b.add_argument("--evaluations", type=int, default=800, help="evaluations per robot of the timed run")
    b.add_argument("--no-graph", action="store_true", help="skip the ROS 2 graph measurement")
    b.set_defaults(func=cmd_bench)

    w = sub.add_parser("swarm", help="run the ROS 2 graph of a simulated swarm (separate processes, DDS)")
    w.add_argument("config", help="experiment YAML file or shipped config name")
    w.add_argument("--robots", type=int, help="number of robots")
    w.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID or a random one)")
    w.add_argument("--process-per-node", action="store_true",
                   help="every node in a process of its own (default: one process per robot holding its "
                   "hal, engine and social nodes, as on a robot's own computer)")
    w.add_argument("--quiet", action="store_true", help="no progress bar")
    _common_run_args(w)
    w.set_defaults(func=cmd_swarm)

    d = sub.add_parser("config", help="print the fully resolved configuration(s)")
    d.add_argument("configs", nargs="*")
    d.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    d.add_argument("--ros-params", action="store_true", help="as a ros__parameters file for the nodes")
    d.set_defaults(func=cmd_dump)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ConfigError as exc:
        print(f"thymio-adapt: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("thymio-adapt: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
