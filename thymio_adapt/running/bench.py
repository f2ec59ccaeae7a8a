"""
``thymio-adapt bench``: speed of the simulated world and of one full evolution run.

Prints its figures; the last line is a one-line summary. Targets: one seed-000 evolution run,
6 robots × 800 evaluations (2.3 simulated hours), in ≤ 30 s wall on one core with the pybullet
world and ≤ 3 s with ``world.backend: planar`` (the runner's compiled fast path), both measured
through :func:`.runner.run_swarm` in the same bench run, with the load average (the machine is
shared) and the process CPU seconds next to the wall.

May import everything (the graph measurement imports ``ros`` lazily).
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


def graph_tick_stats(evaluations: int, robots: int = 6, lockstep: str = "shm") -> dict[str, float]:
    """
    Run the ROS 2 graph and read the arena's tick stats.

    Separate processes, DDS on loopback; the lock-step through shared memory (``shm``, the
    launcher's default) or over DDS (``dds``).
    """
    import tempfile
    from pathlib import Path

    from thymio_adapt.ros.launcher import run_graph
    from thymio_adapt.running.study import expand

    _, (cfg,) = expand("seed000_learning_sl0", [f"evaluations={evaluations}", f"robots={robots}"])
    with tempfile.TemporaryDirectory(prefix="thymio-bench-") as tmp:
        code, graph = run_graph(
            cfg, Path(tmp), show_progress=False, timeout=600, lockstep=lockstep
        )
        log = (graph.out / "logs" / "arena.log").read_text()
    line = [ln for ln in log.splitlines() if ln.startswith("TICKSTATS")]
    if code != 0 or not line:
        raise RuntimeError(f"graph run failed (exit {code})")
    return {k: float(v) for k, v in (kv.split("=") for kv in line[-1].split()[1:])}


#: swarm sizes of the graph measurement: 6 robots (the goal's), and how it scales
GRAPH_ROBOTS = (6, 12, 24)


def graph_bench(robots=GRAPH_ROBOTS, quick: bool = False) -> list[tuple[int, dict[str, float]]]:
    """
    Run the graph part of the bench alone: one line per swarm size, with the load average.

    ``python -c "from thymio_adapt.running.bench import graph_bench; graph_bench()"`` runs only
    this part. Larger swarms run fewer evaluations (about the same robot-ticks; at least 4).
    """
    rows = []
    # every size with the launcher's shared-memory lock-step; 6 robots also over DDS (the
    # lock-step of ros2 launch), measured in the same run for the ratio
    plan = [(n, "shm") for n in robots] + ([(6, "dds")] if 6 in robots else [])
    for n, lockstep in plan:
        load = os.getloadavg()[0]
        st = graph_tick_stats(4 if quick else max(4, 72 // n), n, lockstep)
        rest = st["ms_per_tick"] - st["physics_ms"]
        how = "shared-memory lock-step" if lockstep == "shm" else "lock-step over DDS"
        print(
            f"ROS 2 graph, {n} robots (arena + {n} robot processes + supervisor, {how}, DDS on "
            f"loopback): {st['rtf']:.1f}x real time; a {st['ms_per_tick']:.2f} ms tick = "
            f"physics+sensing {st['physics_ms']:.2f} ms ({100 * st['physics_share']:.0f} %) + "
            f"lock-step and nodes {rest:.2f} ms ({100 * (1 - st['physics_share']):.0f} %) over "
            f"{st['ticks']:.0f} ticks; load average {load:.1f} -> {os.getloadavg()[0]:.1f} on "
            f"{os.cpu_count()} cores",
            flush=True,
        )
        st["lockstep"] = lockstep
        rows.append((n, st))
    shm6 = [st for n, st in rows if n == 6 and st["lockstep"] == "shm"]
    dds6 = [st for n, st in rows if n == 6 and st["lockstep"] == "dds"]
    if shm6 and dds6:
        print(
            f"6 robots, shared memory / DDS lock-step: x{shm6[0]['rtf'] / dds6[0]['rtf']:.2f} "
            "(goal: >= 50x real time)",
            flush=True,
        )
    return rows


def main(quick: bool = False, evaluations: int = 800, graph: bool = True) -> int:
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
        rows = graph_bench((6,) if quick else GRAPH_ROBOTS, quick=quick)
        graph_text = "; ROS graph " + ", ".join(
            f"{st['rtf']:.1f}x ({n} robots, {st['lockstep']})" for n, st in rows
        )
    print(
        f"bench: world {rtf:.0f}x real time; {label} {wall:.1f} s wall "
        f"({simulated / wall:.0f}x), planar {pl['wall_s']:.2f} s{graph_text}"
    )
    return 0
