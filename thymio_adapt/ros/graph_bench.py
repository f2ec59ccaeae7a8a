"""
The ROS 2 graph's part of ``thymio-adapt bench``: the graph's real-time factor and tick stats.

``python -c "from thymio_adapt.ros.graph_bench import graph_bench; graph_bench()"`` runs only this
part; :func:`thymio_adapt.running.bench.main` runs it after the batch figures when the command line
hands it over.
"""

from __future__ import annotations

import os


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


def graph_bench(robots=None, quick: bool = False) -> list[tuple[int, dict[str, float]]]:
    """
    Run the graph part of the bench alone: one line per swarm size, with the load average.

    ``robots``: the swarm sizes (default :data:`GRAPH_ROBOTS`, 6 alone when ``quick``). Larger
    swarms run fewer evaluations (about the same robot-ticks; at least 4).
    """
    if robots is None:
        robots = (6,) if quick else GRAPH_ROBOTS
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
