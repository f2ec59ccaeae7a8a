"""
Physics convergence on evolved robots: whether a best's fitness survives a finer solver.

Random generation-0 bodies barely move, so a setting that agrees with a finer one on them says
little (``bench.py`` measures speed on those). Here the robots are the ones a run selected: each
bag's best (:func:`~.show.best_of_run`: its body and the controller that earned its fitness) is
evaluated at a ladder of physics settings, the finest first as the reference, for each backend.
Some robots are chaotic (a start moved by 1 mm changes where they end), and no solver setting
can be blamed for that, so each robot is also evaluated from start poses moved by
:data:`NUDGE_M` and turned by :data:`NUDGE_RAD` at the reference and at the run's setting: a
setting is converged for a robot when its fitness lies within the range the reference spans
over those nudged starts (widened by :data:`TOLERANCE`).

``python -m thymio_adapt.studies.seed002.convergence BAG... [--backend pybullet mujoco]
[--json OUT]`` prints one table per backend and optionally writes every number as JSON.
May import the project's modules (a tool, not a library part).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from dataclasses import dataclass
from pathlib import Path

#: (physics substeps per 50 ms control period, solver iterations), the finest first
LADDER = ((48, 200), (24, 100), (12, 50), (8, 20), (4, 10), (2, 10))
NUDGE_M = 0.001
NUDGE_RAD = 0.002
#: fitness slack around the reference's nudged range (fitness is in [0, 1])
TOLERANCE = 0.02
#: start poses (yaw, (x, y)) of the nudge check: the nominal one first
STARTS = (
    (0.0, (0.0, 0.0)),
    (0.0, (NUDGE_M, 0.0)),
    (0.0, (0.0, NUDGE_M)),
    (NUDGE_RAD, (0.0, 0.0)),
    (-NUDGE_RAD, (0.0, 0.0)),
)


@dataclass(frozen=True)
class Robot:
    """One evolved robot: where it comes from, the run's config, its body and controller."""

    label: str
    cfg: object  # the run's DlesConfig
    body_cppn: dict
    brain_cppn: dict
    recorded: float


def robots_from_bags(bags, every_best: bool = False, min_fitness: float = 0.0) -> list[Robot]:
    """
    Each bag's best robot (:func:`~.show.best_of_run`) with the controller it earned with.

    ``every_best``: every generation's best instead, those of recorded fitness >= ``min_fitness``
    (the sample whose ranking the paper's figures rest on).
    """
    from thymio_adapt.studies.seed002.show import _load, best_controller, best_of_run

    out = []
    for bag in bags:
        run = _load(Path(bag))
        bests = run.bests if every_best else [best_of_run(run)]
        for best in bests:
            if every_best and best.fitness < min_fitness:
                continue
            label = f"{run.name}/{Path(bag).name}" + (
                f"/g{best.outer_generation}" if every_best else "")
            out.append(Robot(label, run.config.dles, best.genome["body"],
                             best_controller(best), float(best.fitness)))
    return out


def rank_agreement(values, reference) -> float | None:
    """Spearman's rho of ``values`` against ``reference`` (None below 3 robots or all tied)."""
    from scipy.stats import spearmanr

    if len(values) < 3 or len(set(values)) < 2 or len(set(reference)) < 2:
        return None
    return float(spearmanr(values, reference).statistic)


def with_physics(cfg, backend: str, substeps: int, iterations: int):
    """``cfg`` with another backend, substeps and solver iterations (everything else kept)."""
    physics = cfg.physics.model_copy(
        update={"backend": backend, "substeps": substeps, "solver_iterations": iterations}
    )
    return cfg.model_copy(update={"physics": physics})


def evaluate(cfg, robot: Robot, start=STARTS[0]) -> tuple[float, float]:
    """Fitness and wall seconds of one evaluation of ``robot`` under ``cfg`` from ``start``."""
    from thymio_adapt.world.modular.evaluator import decode_genome_body, timed_evaluation

    body = decode_genome_body(cfg, robot.body_cppn)
    if not body.actuators:
        return 0.0, 0.0
    yaw, xy = start
    result, wall = timed_evaluation(cfg, body, robot.brain_cppn, start_yaw=yaw, start_xy=xy)
    return float(result.fitness), wall


def converged(value: float, reference_range: tuple[float, float]) -> bool:
    """Whether ``value`` lies within the reference's nudged range, widened by TOLERANCE."""
    low, high = reference_range
    return low - TOLERANCE <= value <= high + TOLERANCE


def study(robots, backend: str, ladder=LADDER, print_fn=print) -> dict:
    """
    Every robot at every setting of ``ladder`` under ``backend``, and nudged at the reference.

    Returns per robot the fitness and wall time at each setting, the reference's nudged range,
    the run's own setting's nudged range, and per setting how many robots it keeps converged.
    """
    rows = []
    for robot in robots:
        own = (robot.cfg.physics.substeps, robot.cfg.physics.solver_iterations)
        fits, walls = {}, {}
        for setting in ladder:
            fits[setting], walls[setting] = evaluate(with_physics(robot.cfg, backend, *setting),
                                                     robot)
        nudged = {}
        for setting in dict.fromkeys((ladder[0], own)):
            cfg = with_physics(robot.cfg, backend, *setting)
            nudged[setting] = [fits[setting] if setting in fits else evaluate(cfg, robot)[0]] + [
                evaluate(cfg, robot, start)[0] for start in STARTS[1:]
            ]
        ref_range = (min(nudged[ladder[0]]), max(nudged[ladder[0]]))
        rows.append({
            "robot": robot.label, "recorded": robot.recorded,
            "fitness": {_key(s): fits[s] for s in ladder},
            "wall_s": {_key(s): walls[s] for s in ladder},
            "reference_nudged": nudged[ladder[0]],
            "own_setting": _key(own), "own_nudged": nudged[own],
            "converged": {_key(s): converged(fits[s], ref_range) for s in ladder},
        })
        print_fn(_row_text(rows[-1], ladder))
    summary = {}
    for s in ladder:
        key = _key(s)
        diffs = [abs(r["fitness"][key] - r["fitness"][_key(ladder[0])]) for r in rows]
        summary[key] = {
            "time_step_ms": 50.0 / s[0],
            "rank_rho": rank_agreement([r["fitness"][key] for r in rows],
                                       [r["fitness"][_key(ladder[0])] for r in rows]),
            "converged_robots": sum(r["converged"][key] for r in rows),
            "robots": len(rows),
            "median_abs_diff": statistics.median(diffs) if diffs else 0.0,
            "max_abs_diff": max(diffs, default=0.0),
            "wall_s_per_eval": statistics.mean(r["wall_s"][key] for r in rows) if rows else 0.0,
        }
    return {"backend": backend, "robots": rows, "settings": summary,
            "nudge": {"metres": NUDGE_M, "radians": NUDGE_RAD, "tolerance": TOLERANCE}}


def _key(setting) -> str:
    return f"{setting[0]}x{setting[1]}"


def _row_text(row: dict, ladder) -> str:
    cells = " ".join(f"{row['fitness'][_key(s)]:.3f}{'' if row['converged'][_key(s)] else '*'}"
                     for s in ladder)
    low, high = min(row["reference_nudged"]), max(row["reference_nudged"])
    return f"{row['robot']:<48} recorded {row['recorded']:.3f} | {cells} | nudged ref " \
           f"{low:.3f}..{high:.3f}"


def summary_text(result: dict) -> str:
    lines = [f"{result['backend']}: setting (substeps x iterations, step) converged robots, "
             "rank rho to the reference, median / max |fitness - reference|, "
             "wall s per evaluation"]
    for key, s in result["settings"].items():
        rho = "n/a" if s["rank_rho"] is None else f"{s['rank_rho']:+.2f}"
        lines.append(f"  {key:>7} {s['time_step_ms']:5.2f} ms  "
                     f"{s['converged_robots']}/{s['robots']}  rho {rho}"
                     f"  {s['median_abs_diff']:.3f} / {s['max_abs_diff']:.3f}"
                     f"  {s['wall_s_per_eval']:.2f} s")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m thymio_adapt.studies.seed002.convergence",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("bags", nargs="+", type=Path, help="seed-002 bags (one best each)")
    parser.add_argument("--backend", nargs="+", default=["pybullet", "mujoco"],
                        choices=["pybullet", "mujoco"])
    parser.add_argument("--json", type=Path, help="write every number here")
    parser.add_argument("--every-best", action="store_true",
                        help="every generation's best, not only each bag's best")
    parser.add_argument("--min-fitness", type=float, default=0.0,
                        help="with --every-best: only bests of at least this recorded fitness")
    args = parser.parse_args(argv)
    from thymio_adapt.config import ConfigError

    try:
        robots = robots_from_bags(args.bags, args.every_best, args.min_fitness)
    except ConfigError as exc:
        print(f"convergence: {exc}", file=sys.stderr)
        return 2
    print("fitness per setting " + " ".join(_key(s) for s in LADDER)
          + " (* outside the reference's nudged range + tolerance)")
    results = []
    for backend in args.backend:
        results.append(study(robots, backend))
        print(summary_text(results[-1]))
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
