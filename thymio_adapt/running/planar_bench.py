"""
Speed of the planar world: :func:`bench_planar` prints and returns its figures.

* seed 001 foraging, world alone (compiled closed loop with NEAT's starting network: 11 inputs
  fully connected to 2 sigmoid outputs), 1 robot and a batch of robots in arenas of their own:
  robot-steps per second (the study's goal is >= 3e6 per core end to end, NEAT included);
* seed 000's arena with 6 Thymios: real-time factor of the bare world stepped from Python
  (``step()`` per control period, as the batch runner drives it) and in compiled blocks;
* seed 000's full evolution run in world and controller time: 6 robots × 800 evaluations ×
  205 steps, perceptron controllers and obstacle-avoidance reward, (a) compiled closed loop,
  (b) Python loop (``read_proximity`` → ``Controllers`` → ``set_wheel_speeds`` → ``step``).
  The learner's own time is not included; the whole run through the batch runner (learning
  and records, the runner's compiled fast path, goal <= 3 s) is measured next to pybullet by
  :mod:`thymio_adapt.running.bench`.

A tool of the running room: it combines the planar world with the foraging and
obstacle-avoidance tasks and seed 000's controllers.
"""

from __future__ import annotations

import time

import numpy as np


def _foraging_world(n: int, seed: int = 0):
    from thymio_adapt.tasks.foraging import ForagingTaskConfig, make_foraging_world

    cfg = ForagingTaskConfig()
    return cfg, make_foraging_world(cfg, n, np.random.default_rng(seed))


def foraging_steps_per_second(n_robots: int, steps: int = 1000, reps: int = 3) -> float:
    """Robot-steps/s of seed-001 evaluations (random starting networks, one per robot)."""
    from thymio_adapt.world.planar import controllers as C
    from thymio_adapt.tasks.foraging import Foraging

    cfg, w = _foraging_world(n_robots)
    rng = np.random.default_rng(1)
    params = np.concatenate(
        [rng.normal(0, 2, (n_robots, 24)), np.full((n_robots, 1), 0.2)], axis=1
    )
    state = np.zeros((n_robots, 1))
    task = Foraging(cfg.model_copy(update={"steps": steps}), n_robots)
    task.evaluate(w, C.sigmoid_perceptron, params, state)  # compile / load
    best = 0.0
    for _ in range(reps):
        t = time.perf_counter()
        task.evaluate(w, C.sigmoid_perceptron, params, state)
        best = max(best, n_robots * steps / (time.perf_counter() - t))
    return best


def seed000_world_rtf(sim_seconds: float = 300.0, compiled: bool = False) -> float:
    """
    Real-time factor of the bare seed-000 world, 6 Thymios.

    Random wheel speeds changed every s.
    """
    from thymio_adapt.world.planar.world import PlanarWorld

    w = PlanarWorld(6, 0.05, np.random.default_rng(0))
    rng = np.random.default_rng(0)
    steps = int(sim_seconds / 0.05)
    w.step()
    t = time.perf_counter()
    for k in range(0, steps, 20):
        w.set_wheel_speeds(rng.uniform(-300, 300, (6, 2)))
        if compiled:
            w.step_many(20)
        else:
            for _ in range(20):
                w.read_proximity()
                w.step()
    return steps * 0.05 / (time.perf_counter() - t)


def seed000_run_seconds(evaluations: int = 800, python_loop: bool = False) -> float:
    """
    Return the wall seconds of world + controller + reward for seed 000's run.

    6 robots × evaluations × (30 recovery + 175 measured) steps, new random perceptron weights
    every evaluation.
    """
    from thymio_adapt.tasks import obstacle_avoidance_loop as OAL
    from thymio_adapt.tasks.obstacle_avoidance import obstacle_avoidance_params
    from thymio_adapt.world.planar import controllers as C
    from thymio_adapt.world.planar.world import PlanarWorld

    n, rec, meas = 6, 30, 175
    w = PlanarWorld(n, 0.05, np.random.default_rng(0))
    rng = np.random.default_rng(0)
    genomes = np.ones((n, 7), dtype=bool)
    rp = obstacle_avoidance_params(300.0, 4500.0)  # seed 000's defaults
    state = np.zeros((n, 1))
    if python_loop:
        from thymio_adapt.config import ExperimentConfig
        from thymio_adapt.controllers.perceptron import Controllers
        from thymio_adapt.tasks.obstacle_avoidance import ObstacleAvoidance

        cfg = ExperimentConfig()
        ctrl = Controllers(cfg.controller, n, 7)
        task = ObstacleAvoidance(cfg, n)
    else:
        C.perceptron_params(rng.uniform(-4, 4, (n, 16)), genomes, 300.0, 2250.0, 2250.0)
        w.run_steps(
            C.perceptron,
            C.perceptron_params(np.zeros((n, 16)), genomes, 300.0, 2250.0, 2250.0),
            state,
            2,
            reward=OAL.obstacle_avoidance_reward,
            reward_params=rp,
        )
    t = time.perf_counter()
    for _ in range(evaluations):
        weights = rng.uniform(-4, 4, (n, 16))
        if python_loop:
            for i in range(n):
                ctrl.load(i, weights[i], genomes[i])
            fit = np.zeros(n)
            for s in range(rec + meas):
                raw = w.read_proximity()
                motors = ctrl(raw)
                if s >= rec:
                    fit += task.step_reward(motors, raw)
                w.set_wheel_speeds(motors)
                w.step()
        else:
            params = C.perceptron_params(weights, genomes, 300.0, 2250.0, 2250.0)
            w.run_steps(
                C.perceptron,
                params,
                state,
                rec + meas,
                reward=OAL.obstacle_avoidance_reward,
                reward_params=rp,
                measure_from=rec,
            )
    return time.perf_counter() - t


def bench_planar(quick: bool = False) -> dict:
    """Measure and print the planar world's figures; returns them as a dict."""
    t0 = time.perf_counter()
    _foraging_world(1)  # compile / load the kernels
    out = {"compile_or_load_s": time.perf_counter() - t0}
    out["foraging_1_robot_steps_per_s"] = foraging_steps_per_second(1, reps=2 if quick else 5)
    batch = 64 if quick else 512
    out["foraging_batch"] = batch
    out["foraging_batched_steps_per_s"] = foraging_steps_per_second(batch, reps=2 if quick else 3)
    out["seed000_world_rtf_python_steps"] = seed000_world_rtf(60.0 if quick else 300.0)
    out["seed000_world_rtf_compiled"] = seed000_world_rtf(60.0 if quick else 300.0, compiled=True)
    evals = 100 if quick else 800
    out["seed000_evaluations"] = evals
    out["seed000_run_compiled_s"] = seed000_run_seconds(evals)
    out["seed000_run_python_loop_s"] = seed000_run_seconds(evals, python_loop=True)
    study = 3.6e10
    out["seed001_study_world_hours_per_core"] = study / out["foraging_batched_steps_per_s"] / 3600
    print(f"planar kernels compiled/loaded in {out['compile_or_load_s']:.2f} s")
    print(
        "seed 001 foraging, world + starting network: 1 robot "
        f"{out['foraging_1_robot_steps_per_s']:.3g} robot-steps/s; {batch} robots in own arenas "
        f"{out['foraging_batched_steps_per_s']:.3g} robot-steps/s"
    )
    print(
        f"seed 000 arena, 6 Thymios: {out['seed000_world_rtf_python_steps']:.0f}x real time "
        f"stepped from Python, {out['seed000_world_rtf_compiled']:.0f}x in compiled blocks"
    )
    print(
        f"seed 000 run, 6 robots x {evals} evaluations x 205 steps, world + perceptron + reward: "
        f"{out['seed000_run_compiled_s']:.2f} s compiled loop, "
        f"{out['seed000_run_python_loop_s']:.2f} s Python loop (the whole run with learning "
        "through the runner: see its line, goal <= 3 s for 800)"
    )
    print(
        f"full seed-001 study (3.6e10 robot-steps), world alone: "
        f"{out['seed001_study_world_hours_per_core']:.2f} core-hours"
    )
    return out


if __name__ == "__main__":  # pragma: no cover
    import sys

    bench_planar(quick="--quick" in sys.argv)
