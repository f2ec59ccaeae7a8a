"""
``thymio-adapt bench``: speed of the simulated world and of one full evolution run.

Prints its figures; the last line is a one-line summary. Targets: one seed-000 evolution run,
6 robots × 800 evaluations (2.3 simulated hours), in ≤ 30 s wall on one core with the pybullet
world and ≤ 3 s with ``world.backend: planar`` (the runner's compiled fast path), both measured
through :func:`.runner.run_swarm` in the same bench run, with the load average (the machine is
shared) and the process CPU seconds next to the wall.

May import the core but ``ros``: the ROS graph's part (:mod:`thymio_adapt.ros.graph_bench`) is
handed to :func:`main` by the command line.
"""

from __future__ import annotations

import os
import resource
import time

import numpy as np


def world_rtf(sim_seconds: float, sensing: str = "analytic", robots: int = 6) -> float:
    """Real-time factor of the bare world: random wheel speeds changed every second."""
    from thymio_adapt.config import ExperimentConfig
    from thymio_adapt.world import make_world
    from thymio_adapt.running.seeding import world_rng

    cfg = ExperimentConfig(robots=robots, world={"sensing": sensing})
    world = make_world(cfg.world, robots, cfg.timing.control_period, world_rng(0))
    rng = np.random.default_rng(0)
    steps = int(sim_seconds / cfg.timing.control_period)
    per_change = int(1.0 / cfg.timing.control_period)
    speeds = rng.uniform(-300, 300, (robots, 2))
    start = time.perf_counter()
    try:
        for k in range(steps):
            if k % per_change == 0:
                speeds = rng.uniform(-300, 300, (robots, 2))
            world.read_proximity()
            world.set_wheel_speeds(speeds)
            world.step()
        wall = time.perf_counter() - start
        return world.time / wall
    finally:
        world.close()


def evolution_run(evaluations: int, backend: str = "pybullet") -> tuple[float, float]:
    """(wall seconds, simulated seconds) of one seed-000 evolution run (social learning 30 %)."""
    figures = evolution_run_figures(evaluations, backend)
    return figures["wall_s"], figures["sim_s"]


def evolution_run_figures(
    evaluations: int, backend: str = "pybullet", experiment: str = "seed000_evolution_sl30"
) -> dict[str, float]:
    """
    One seed-000 evolution run through :func:`.runner.run_swarm` on ``backend``.

    Its wall seconds (the runner's clock: learning and records included, set-up excluded), the
    call's whole wall (plus building the world and loading the fast path's cached loop -- compiled
    once, when the cache is cold or a source it inlines changed), the process CPU seconds of the
    runner's span and of the whole call, and the simulated seconds.
    """
    from thymio_adapt.config import config_from_dict, read_yaml
    from thymio_adapt.running.runner import run_swarm
    from thymio_adapt.running.study import find_config

    overrides = [f"evaluations={evaluations}", f"world.backend={backend}"]
    cfg = config_from_dict(read_yaml(find_config(experiment)), overrides)
    cpu, start = time.process_time(), time.perf_counter()
    res = run_swarm(cfg)
    return {
        "wall_s": res.wall_seconds,
        "call_s": time.perf_counter() - start,
        "cpu_s": res.cpu_seconds,
        "call_cpu_s": time.process_time() - cpu,
        "sim_s": res.sim_seconds,
    }


def main(quick: bool = False, evaluations: int = 800, graph=None) -> int:
    """
    Run the bench and print its figures.

    ``graph``: the ROS graph's part, ``graph(quick=...) -> rows``
    (:func:`thymio_adapt.ros.graph_bench.graph_bench`); None measures no graph.
    """
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    sim = 120.0 if quick else 600.0
    world_rtf(5.0)  # warm up numba caches and pybullet
    rtf = world_rtf(sim)
    print(f"world, 6 robots, analytic IR sensing: {rtf:8.0f}x real time ({sim:.0f} simulated s)")
    rtf_ray = world_rtf(sim / 4, sensing="raytest")
    print(
        f"world, 6 robots, rayTestBatch sensing: {rtf_ray:7.0f}x real time ({sim / 4:.0f} "
        "simulated s)"
    )
    if quick:
        evaluations = min(evaluations, 100)
    load = os.getloadavg()[0]
    runs = {b: evolution_run_figures(evaluations, b) for b in ("pybullet", "planar")}
    wall, simulated = runs["pybullet"]["wall_s"], runs["pybullet"]["sim_s"]
    full = evaluations == 800
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    label = "full evolution run" if full else f"evolution run, {evaluations} evaluations/robot"
    print(
        f"{label}: 6 robots x {evaluations} evaluations = {simulated / 3600:.2f} simulated h "
        f"in {wall:.1f} s wall ({simulated / wall:.0f}x real time; target <= 30 s for 800), "
        f"peak RSS {rss:.0f} MiB"
    )
    pl = runs["planar"]
    pb = runs["pybullet"]
    print(
        f"{label}, world.backend planar (compiled fast path): {pl['wall_s']:.2f} s wall, "
        f"{pl['cpu_s']:.2f} CPU s (target <= 3 s for 800; + {pl['call_s'] - pl['wall_s']:.1f} s "
        f"wall, {pl['call_cpu_s'] - pl['cpu_s']:.1f} CPU s to build the world and load the "
        f"cached loop, compiled only when its cache is cold or stale); "
        f"pybullet {wall:.2f} s wall, {pb['cpu_s']:.2f} CPU s: planar "
        f"{wall / pl['wall_s']:.1f}x faster in wall, {pb['cpu_s'] / pl['cpu_s']:.1f}x in CPU; "
        f"load average {load:.1f} -> {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores"
    )
    graph_text = ""
    if graph:
        rows = graph(quick=quick)
        graph_text = "; ROS graph " + ", ".join(
            f"{st['rtf']:.1f}x ({n} robots, {st['lockstep']})" for n, st in rows
        )
    print(
        f"bench: world {rtf:.0f}x real time; {label} {wall:.1f} s wall "
        f"({simulated / wall:.0f}x), planar {pl['wall_s']:.2f} s{graph_text}"
    )
    return 0
