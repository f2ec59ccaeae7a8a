"""
Speed of seed 002's evaluations, and the physics settings checked against a finer one.

``bench_dles()`` decodes bodies from random genomes of the outer loop's initial population (the
bodies a run starts with), evaluates each with its own controller for the full 30 s (or until the
target) at every physics setting, and prints and returns: evaluations per second, the real-time
factor of the median body (simulated / wall seconds per core), the fitness and final-position
differences to the finest setting, and the projected core-hours of the Table I study
(:data:`STUDY_EVALUATIONS` at the median body's speed).
May import numpy, neat-python, pybullet, mujoco and the project's modules (a tool, not a library
part).
"""

from __future__ import annotations

import random
import statistics

import numpy as np

from thymio_adapt.studies.seed002.config import DlesBudget

#: P Table I: 3 arenas x 20 repetitions of each variant; the two learning variants evaluate
#: 125 500 times a run, evolution only 500 times (15 090 000 in all)
STUDY_EVALUATIONS = 3 * 20 * (2 * DlesBudget().evaluations(True) + DlesBudget().evaluations(False))


def _bodies(cfg, n: int, seed: int):
    import neat

    from thymio_adapt.studies.seed002.genome import dual_to_dict, outer_config
    from thymio_adapt.world.modular.evaluator import decode_genome_body

    random.seed(seed)
    conf = outer_config(cfg.neat, max(2, 4 * n))
    pop = neat.Population(conf)
    out = []
    for g in pop.population.values():
        d = dual_to_dict(g)
        body = decode_genome_body(cfg, d["body"])
        if body.actuators:
            out.append((d, body))
        if len(out) == n:
            break
    return out


def bench_dles(
    n_bodies: int = 12,
    seed: int = 0,
    arena: str = "escape_amphitheatre",
    settings: tuple[tuple[int, int], ...] = ((48, 200), (24, 100), (12, 50), (4, 10)),
    evaluation_time: float = 30.0,
    print_fn=print,
    backend: str = "mujoco",
) -> dict:
    """
    Measure DLES evaluation speed and fidelity per physics setting.

    ``settings``: (physics substeps per 50 ms control period, solver iterations); the first is
    the reference (48 x 1.04 ms and 200 iterations, the convergence tool's). ``backend``: the
    physics engine ("mujoco" | "pybullet", see ``world.modular.mujoco_sim.make_sim``).
    """
    from thymio_adapt.studies.seed002.config import dles_config
    from thymio_adapt.world.modular.evaluator import timed_evaluation

    base = dles_config(arena=arena)
    samples = _bodies(base, n_bodies, seed)
    results = {}
    ref = None
    for substeps, iters in settings:
        cfg = dles_config(
            arena=arena,
            physics={
                "substeps": substeps,
                "solver_iterations": iters,
                "evaluation_time": evaluation_time,
                "backend": backend,
            },
        )
        walls, sims, fits, pos = [], [], [], []
        for d, body in samples:
            r, wall = timed_evaluation(cfg, body, d["brain"])
            walls.append(wall)
            sims.append(r.sim_time)
            fits.append(r.fitness)
            pos.append(r.final_xy)
        med = int(np.argsort(walls)[len(walls) // 2])
        row = {
            "backend": backend,
            "substeps": substeps,
            "solver_iterations": iters,
            "time_step": cfg.physics.control_period / substeps,
            "evaluations_per_second": len(walls) / sum(walls),
            "median_wall_s": walls[med],
            "median_realtime_factor": sims[med] / walls[med],
            "projected_core_hours": STUDY_EVALUATIONS * statistics.median(walls) / 3600.0,
            "fitness": fits,
            "final_xy": pos,
        }
        if ref is None:
            ref = row
        else:
            row["mean_abs_fitness_diff"] = float(
                np.mean(np.abs(np.array(fits) - np.array(ref["fitness"])))
            )
            row["max_position_diff_m"] = float(
                np.max(np.linalg.norm(np.array(pos) - np.array(ref["final_xy"]), axis=1))
            )
        results[(substeps, iters)] = row
        print_fn(
            f"dt={row['time_step'] * 1000:.2f} ms iters={iters:3d}: "
            f"{row['evaluations_per_second']:.2f} eval/s, "
            f"median body {row['median_realtime_factor']:.0f}x real time, study "
            f"{row['projected_core_hours']:.0f} core-h"
            + (
                f", |dfit| {row['mean_abs_fitness_diff']:.3f}, max |dpos| "
                f"{row['max_position_diff_m']:.3f} m"
                if "mean_abs_fitness_diff" in row
                else " (reference)"
            )
        )
    return {
        "arena": arena,
        "n_bodies": len(samples),
        "descriptors": [b.descriptor() for _, b in samples],
        "settings": results,
        "study_evaluations": STUDY_EVALUATIONS,
    }


if __name__ == "__main__":
    bench_dles()
