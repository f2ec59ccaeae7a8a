"""
The fast in-process batch runner: all robots in one arena, in one process.

Every robot is a :class:`~thymio_adapt.adapt.agent.RobotAgent` (the swarm protocol: inbox,
delivery order, evaluation boundary); evaluations run in lock-step (they all last the same number
of control steps) in one vectorised :class:`~.evaluation.EvaluationCycle`, and every broadcast
reaches every other robot's agent at the instant it was sent (taken in at the next boundary, by
the agent's rule). An evaluation runs compiled in one call when the world offers a compiled loop
(the planar world does) and the controller and task have compiled equivalents, else step by step
(:meth:`~.evaluation.EvaluationCycle.run`); both give the same bits. Each repetition writes a
rosbag2 (MCAP) with the same topics and types the ROS graph publishes, plus the configuration it
ran with.

May import everything but ``ros``.
"""

from __future__ import annotations

import multiprocessing as mp
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from thymio_adapt.adapt.clocks import RobotClocks
from thymio_adapt.adapt.live import LiveSchedule
from thymio_adapt.config import ExperimentConfig, config_from_dict
from thymio_adapt.records import FitnessRecord, GenomeBroadcast
from thymio_adapt.running.agents import make_agent
from thymio_adapt.running.evaluation import EvaluationCycle
from thymio_adapt.running.seeding import clock_rng, world_rng


@dataclass
class RunResult:
    config: ExperimentConfig
    records: list[FitnessRecord]
    bag: Path | None
    wall_seconds: float
    sim_seconds: float
    cpu_seconds: float = 0.0  # this process's CPU time over the same span (shared machines)

    @property
    def real_time_factor(self) -> float:
        return self.sim_seconds / self.wall_seconds if self.wall_seconds > 0 else float("inf")


def run_swarm(
    cfg: ExperimentConfig,
    bag_path: Path | None = None,
    progress: Callable[[int], None] | None = None,
    fast_path: bool = True,
    live_changes=(),
) -> RunResult:
    """
    One repetition of ``cfg`` (its ``seed`` fixes everything). Optionally records a bag.

    ``live_changes``: parameter changes to make during the run, each before the end of robot
    ``robot``'s evaluation ``evaluation`` (:class:`~thymio_adapt.adapt.live.ParamChange`, as
    ``ros2 param set`` made them in a recorded graph run; ``thymio-adapt rerun`` replays them);
    they are recorded in the bag too.

    Each evaluation runs compiled in one go when the world, the controller and the task allow it
    (:meth:`~.evaluation.EvaluationCycle.run`; the same bits as stepping); ``fast_path=False``
    steps every world in Python (for tests and comparisons). A compiled loop is compiled before
    the clock starts, like the world is built before it.
    """
    from thymio_adapt.world import make_world

    n = cfg.robots
    agents = [make_agent(cfg, i) for i in range(n)]
    schedule = LiveSchedule(live_changes)
    robot_cfgs = [cfg] * n  # each robot's configuration, as live changes leave it
    clocks = make_clocks(cfg)
    cycle = EvaluationCycle(cfg, n, fast_path=fast_path)
    world = make_world(
        cfg.world, n, cfg.timing.control_period, world_rng(cfg.seed), cfg.robot_model()
    )
    recorder = None
    if bag_path is not None:
        from thymio_adapt.bags.bagio import BagRecorder

        recorder = BagRecorder(bag_path, cfg.to_yaml())
    records: list[FitnessRecord] = []
    try:
        loop = cycle.compiled_loop(world)
        if loop is not None:
            loop(0, False)  # compile (numba) now: zero steps change nothing
        start, cpu = time.perf_counter(), time.process_time()
        while not agents[0].done:
            cycle.begin([a.next_candidate() for a in agents])
            fitness = cycle.run(world)
            now = world.time
            if schedule:
                for i, a in enumerate(agents):
                    robot_cfgs[i], done = schedule.apply(a.name, a.engine, robot_cfgs[i])
                    if recorder:
                        for change in done:
                            recorder.write_param_change(change)
            if clocks is None:
                # each agent takes in what it heard before now, scores, picks its next candidate
                outcomes = [a.finish_evaluation(float(f), now) for a, f in zip(agents, fitness)]
                for sender, out in enumerate(outcomes):
                    for a in _others(agents, sender):
                        for msg in out.broadcasts:
                            a.receive(msg)
            else:
                outcomes = _offset_boundaries(agents, fitness, now, clocks.offsets())
            for out in outcomes:
                if out.record is None:  # an individual's first evaluation outside its lifetime
                    continue
                records.append(out.record)
                if recorder:
                    recorder.write_fitness(out.record)
                    for msg in out.broadcasts:
                        (
                            recorder.write_genome
                            if isinstance(msg, GenomeBroadcast)
                            else recorder.write_memome
                        )(msg)
            if progress:
                progress(sum(out.record is not None for out in outcomes))
        sim_seconds = world.time
    finally:
        world.close()
        if recorder:
            recorder.close()
    return RunResult(
        cfg, records, bag_path, time.perf_counter() - start, sim_seconds, time.process_time() - cpu
    )


def make_clocks(cfg: ExperimentConfig) -> RobotClocks | None:
    """Return the robots' clocks under ``timing.clocks: phase_offsets``; None in lock-step."""
    t = cfg.timing
    if t.clocks == "lockstep":
        return None
    period = (t.recovery_steps + t.evaluation_steps) * t.control_period
    return RobotClocks([clock_rng(cfg.seed, i) for i in range(cfg.robots)], period, t.clock_jitter)


def _others(agents, sender: int):
    return (a for i, a in enumerate(agents) if i != sender)


def _offset_boundaries(agents, fitness, now: float, offsets) -> list:
    """
    Run one shared instant's boundaries in the order of the robots' clock offsets.

    Each robot's boundary is at ``now`` plus its offset; its broadcasts, stamped so, reach the
    others at once, so a robot whose boundary comes later takes them in now.
    """
    outcomes: list = [None] * len(agents)
    for i in sorted(range(len(agents)), key=lambda k: (offsets[k], k)):
        out = agents[i].finish_evaluation(float(fitness[i]), now + float(offsets[i]))
        outcomes[i] = out
        for a in _others(agents, i):
            for msg in out.broadcasts:
                a.receive(msg)
    return outcomes


# -- many runs ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class RunSpec:
    """One repetition: its configuration (seed already set) and where its bag goes."""

    config: ExperimentConfig
    bag: Path | None


def repetitions(
    cfg: ExperimentConfig, out_dir: Path | None, reps: int | None = None
) -> list[RunSpec]:
    """
    Repetition r of seed s runs with seed s + r and ``repetitions: 1``.

    Its bag then re-runs alone.
    """
    count = reps if reps is not None else cfg.repetitions
    specs = []
    for r in range(count):
        rep_cfg = cfg.model_copy(update={"seed": cfg.seed + r, "repetitions": 1})
        bag = (
            out_dir / cfg.name / f"rep{r:02d}_seed{cfg.seed + r}" if out_dir is not None else None
        )
        specs.append(RunSpec(rep_cfg, bag))
    return specs


def _run_in_worker(cfg_dict: dict, bag: str | None, queue) -> tuple[float, float]:
    cfg = config_from_dict(cfg_dict)
    res = run_swarm(cfg, Path(bag) if bag else None, progress=queue.put)
    return res.wall_seconds, res.sim_seconds


def run_many(
    specs: list[RunSpec], jobs: int = 1, show_progress: bool = True
) -> list[tuple[float, float]]:
    """
    Run the repetitions (in ``jobs`` processes) with one progress bar over all evaluations.

    Returns (wall, simulated) seconds per run, in the order of ``specs``.
    """
    from tqdm import tqdm

    total = sum(s.config.robots * s.config.evaluations for s in specs)
    bar = tqdm(
        total=total,
        unit="eval",
        disable=not show_progress,
        dynamic_ncols=True,
        desc=f"{len(specs)} run(s)",
    )
    for s in specs:
        if s.bag is not None:
            s.bag.parent.mkdir(parents=True, exist_ok=True)
    try:
        if jobs <= 1 or len(specs) == 1:
            out = []
            for s in specs:
                bar.set_postfix_str(f"{s.config.name} seed {s.config.seed}")
                res = run_swarm(s.config, s.bag, progress=bar.update)
                out.append((res.wall_seconds, res.sim_seconds))
            return out
        ctx = mp.get_context("spawn")
        with (
            ctx.Manager() as manager,
            ProcessPoolExecutor(min(jobs, len(specs)), mp_context=ctx) as pool,
        ):
            queue = manager.Queue()
            futures = [
                pool.submit(
                    _run_in_worker, s.config.to_dict(), str(s.bag) if s.bag else None, queue
                )
                for s in specs
            ]
            while not all(f.done() for f in futures):
                try:
                    bar.update(queue.get(timeout=0.2))
                except Exception:  # queue.Empty
                    pass
            while not queue.empty():
                bar.update(queue.get())
            return [f.result() for f in futures]
    finally:
        bar.close()
