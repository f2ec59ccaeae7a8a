"""
Seed 001's section of ``thymio-adapt bench``.

The planar world alone, whole runs with NEAT, the projected full study, and seed 000's evolution
run on the planar backend.

Figures (all printed, returned as a dict):

- world alone: robot-steps/s of foraging evaluations with NEAT's starting network, 1 robot and 4
  robots in arenas of their own
  (:func:`thymio_adapt.running.planar_bench.foraging_steps_per_second`);
- whole runs, NEAT included (:func:`~.runner.run_r2r`, no bag): 1 and 4 robots, one
  configuration of the paper's design (``seed001_baseline``'s ``design_paper.csv``) for each
  one-robot population size (20, 60, 100); wall and process-CPU seconds and robot-steps/s end to
  end, extrapolated to the 20 000-evaluation budget when ``quick`` (NEAT's share grows over a
  run as genomes grow, so the extrapolation is optimistic); the load average is printed first
  (the machine is shared);
- the projected wall time of the full study (50 × 20 one-robot runs + 20 × 2 × 20
  robot-to-robot runs) on this machine with one job per core, the sizes weighted as the design
  mixes them (the paper's: 23 × 20, 4 × 60, 23 × 100);
- seed 000's full evolution run (6 robots × 800 evaluations) with ``world.backend: planar``
  through the batch runner (its compiled fast path, the cached seed-000 loop of
  :mod:`thymio_adapt.world.planar.controllers`), against the pybullet backend; the runner's
  own clock, so building the world is not in it (:mod:`.bench` prints that and the CPU).

May import everything but ``ros``.
"""

from __future__ import annotations

import os
import time

#: one-robot population size -> a configuration of that size in the paper's design
#: (config/seed001/design_paper.csv: Parameter_setting 3, 1, 2)
SIZE_EXAMPLES = {20: 3, 60: 1, 100: 2}
FULL_BUDGET = 20_000
STUDY = "seed001_baseline"


def _design_cfg(config_id: int, robots: int, evaluations: int, study: str = STUDY):
    from thymio_adapt.config import config_from_dict
    from thymio_adapt.studies.seed001.plugin import expand_r2r

    _, _, runs = expand_r2r([study], [f"evaluations={evaluations}", f"robots={robots}"], reps=1)

    run = next(r for r in runs if r.config["seed001"]["config_id"] == config_id)
    return config_from_dict(run.config["experiment"])


def _size_mix(study: str = STUDY) -> dict[int, int]:
    """One-robot population size -> how many configurations of ``study``'s design have it."""
    from thymio_adapt.config import read_yaml
    from thymio_adapt.running.study import find_config
    from thymio_adapt.studies.seed001.plugin import load_design

    path = find_config(study)
    design = load_design((path.parent / str(read_yaml(path)["design"])).resolve())
    mix = dict.fromkeys(SIZE_EXAMPLES, 0)
    for params in design.values():
        mix[int(params["population_size"])] += 1
    return mix


def whole_run(config_id: int, robots: int, evaluations: int) -> dict:
    from thymio_adapt.studies.seed001.runner import run_r2r

    cfg = _design_cfg(config_id, robots, evaluations)
    cpu = time.process_time()
    res = run_r2r(cfg, keep_records=False)
    cpu = time.process_time() - cpu
    return {
        "config_id": config_id,
        "robots": robots,
        "evaluations": evaluations,
        "wall_s": res.wall_seconds,
        "cpu_s": cpu,
        "neat_s": res.neat_seconds,
        "robot_steps": res.robot_steps,
        "robot_steps_per_s": res.robot_steps_per_second,
        "wall_s_per_20000": res.wall_seconds * FULL_BUDGET / evaluations,
    }


def seed000_planar_run(evaluations: int = 800) -> dict:
    from thymio_adapt.running.runner import run_swarm
    from thymio_adapt.running.study import expand

    out = {}
    for backend in ("planar", "pybullet"):
        _, (cfg,) = expand(
            "seed000_evolution_sl30",
            [
                f"evaluations={evaluations}",
                f"world.backend={backend}",
                f"name=seed000_evolution_sl30_{backend}",
            ],
        )
        res = run_swarm(cfg)
        out[backend] = {"wall_s": res.wall_seconds, "sim_s": res.sim_seconds}
    return out


def bench_seed001(quick: bool = False, seed000: bool = True) -> dict:
    from thymio_adapt.running.planar_bench import foraging_steps_per_second
    from thymio_adapt.studies.seed001.runner import run_r2r

    os.environ.setdefault("OMP_NUM_THREADS", "1")
    out: dict = {"load_average": os.getloadavg()[0]}  # the machine is shared: read figures with it
    t0 = time.perf_counter()
    run_r2r(
        _design_cfg(SIZE_EXAMPLES[20], 1, 20), keep_records=False
    )  # compile / load the kernels and the controller
    out["compile_s"] = time.perf_counter() - t0
    # best of several sub-millisecond evaluations: a single one is easily preempted on a shared
    # machine (2 of them once gave half the figure)
    out["world_1_robot_steps_per_s"] = foraging_steps_per_second(1, reps=10 if quick else 20)
    out["world_4_robots_steps_per_s"] = foraging_steps_per_second(4, reps=10 if quick else 20)
    print(
        f"load average at the start: {out['load_average']:.2f} on {os.cpu_count()} cores "
        f"(wall times stretch with it; CPU times much less)"
    )
    print(
        f"seed 001 planar world alone (foraging, NEAT's starting network): 1 robot "
        f"{out['world_1_robot_steps_per_s']:.3g} robot-steps/s, 4 robots in own arenas "
        f"{out['world_4_robots_steps_per_s']:.3g} robot-steps/s"
    )
    budget = 2000 if quick else FULL_BUDGET
    runs = []
    for robots in (1, 4):
        for size, cid in SIZE_EXAMPLES.items():
            r = whole_run(cid, robots, budget)
            r["population_size"] = size
            runs.append(r)
            print(
                f"seed 001 whole run, config {cid} (size {size}), {robots} robot(s), {budget} "
                f"evaluations: {r['wall_s']:.1f} s wall, {r['cpu_s']:.1f} s CPU (NEAT "
                f"{r['neat_s']:.1f} s), {r['robot_steps_per_s']:.3g} robot-steps/s end to end"
                + (f" -> {r['wall_s_per_20000']:.1f} s per 20 000-evaluation run" if quick else "")
            )
    out["runs"] = runs

    mix = _size_mix()

    def per_run(robots):
        weighted = [r["wall_s_per_20000"] * mix[r["population_size"]] for r in runs
                    if r["robots"] == robots]
        return sum(weighted) / sum(mix.values())

    t1, t4 = per_run(1), per_run(4)
    t2 = (t1 + t4) / 2  # not measured: between the 1- and 4-robot cost
    cores = os.cpu_count() or 1
    core_s = 50 * 20 * t1 + 20 * 20 * (t2 + t4)
    out.update(
        seconds_per_run_1=t1,
        seconds_per_run_4=t4,
        seconds_per_run_2_estimate=t2,
        study_core_hours=core_s / 3600,
        study_hours=core_s / 3600 / cores,
        cores=cores,
    )
    steps = (50 * 20 + 20 * 2 * 20) * FULL_BUDGET * 1000
    print(
        f"seed 001 full study ({steps:.2g} robot-steps: 50 x 20 one-robot runs + 20 x 2 x 20 "
        f"robot-to-robot runs): ~{core_s / 3600:.1f} core-hours, ~{out['study_hours']:.1f} h on "
        f"this machine with {cores} jobs (per 20 000-evaluation run: 1 robot {t1:.1f} s, 4 robots "
        f"{t4:.1f} s; goal: whole study <= 3 h, one run <= 10 s); from three design "
        "configurations, one per population size, weighted as the design mixes the sizes "
        f"({mix}): other configurations run slower (large genomes), so measure a slice with "
        "`thymio-adapt run seed001_baseline --reps 1 --jobs 2`"
    )
    if seed000:
        evals = 200 if quick else 800
        s0 = seed000_planar_run(evals)
        out["seed000"] = {"evaluations": evals, **s0}
        print(
            f"seed 000 evolution run, 6 robots x {evals} evaluations through the batch runner: "
            f"planar {s0['planar']['wall_s']:.1f} s, pybullet {s0['pybullet']['wall_s']:.1f} s "
            "wall (goal <= 3 s for 800 with the planar world; the runner's compiled fast path, "
            "set-up excluded: see the bench's planar line for the whole call)"
        )
    return out


__all__ = ["bench_seed001", "seed000_planar_run", "whole_run"]
