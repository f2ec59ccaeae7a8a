"""
Planar world vs pybullet world on seed 000.

Do they agree enough to swap one for the other?

Two checks:

* :func:`ir_agreement` -- the same poses give the same IR readings: robots placed at random poses
  in the seed-000 arena, both worlds measure without noise; the largest absolute difference is
  reported (the stated tolerance is :data:`IR_TOLERANCE` raw units);
* :func:`fitness_samples` -- the same random perceptron controllers (seed 000's controller, all
  sensors on, weights uniform in ±weight_range), started from the same poses, score
  obstacle-avoidance fitness distributions that a two-sample test cannot tell apart at 5 %
  (:func:`compare`: Kolmogorov-Smirnov and Mann-Whitney U, scipy).

:func:`crossval_figure` draws both (ECDFs of fitness, scatter of paired fitness, IR differences)
and returns every number. Run ``python -m thymio_adapt.running.planar_crossval out.png``.

May import numpy, scipy, matplotlib, pybullet (through the pybullet world) and thymio_adapt.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

#: same poses ⇒ IR readings equal within this many raw units (both worlds cast the same rays
#: through the same geometry; the only differences are floating-point rounding)
IR_TOLERANCE = 1.0


def ir_agreement(n_poses: int = 300, seed: int = 0, robots: int = 6) -> dict:
    """
    Return the max |planar − pybullet| IR difference over ``n_poses`` random poses, noise off.

    Poses in groups of ``robots`` at once, so robot-robot rays are covered.
    """
    from thymio_adapt.world.pybullet_world import PyBulletWorld
    from thymio_adapt.world.planar.world import PlanarWorld

    rng = np.random.default_rng(seed)
    pb = PyBulletWorld(robots, 0.05, np.random.default_rng(seed), ir_noise_sd=0.0)
    pl = PlanarWorld(robots, 0.05, np.random.default_rng(seed), ir_noise_sd=0.0)
    diffs = []
    seen = 0
    try:
        for _ in range(max(1, n_poses // robots)):
            poses = pb.arena.sample_start_poses(robots, rng, pb.body_radius, pb.body_offset, 0.0)
            for i, (x, y, th) in enumerate(poses):
                pb.set_pose(i, x, y, th)
                pl.set_pose(i, x, y, th)
            a = pb.refresh_sensors()
            b = pl.refresh_sensors()
            diffs.append(np.abs(a - b))
            seen += int(np.count_nonzero(a > 0))
    finally:
        pb.close()
    d = np.concatenate(diffs)
    return {
        "max_abs_diff": float(d.max()),
        "mean_abs_diff": float(d.mean()),
        "readings": int(d.size),
        "nonzero_readings": seen,
        "tolerance": IR_TOLERANCE,
    }


def _evaluate(world, weights: np.ndarray, recovery: int, steps: int, cfg) -> np.ndarray:
    """
    Seed 000's evaluation loop (EvaluationCycle semantics) on any world.

    One controller per robot.
    """
    from thymio_adapt.controllers.perceptron import Controllers
    from thymio_adapt.tasks.obstacle_avoidance import ObstacleAvoidance

    n = world.n_robots
    ctrl = Controllers(cfg.controller, n, 7)
    genome = np.ones(7, dtype=bool)
    for i in range(n):
        ctrl.load(i, weights[i], genome)
    task = ObstacleAvoidance(cfg, n)
    fit = np.zeros(n)
    for t in range(recovery + steps):
        raw = world.read_proximity()
        motors = ctrl(raw)
        if t >= recovery:
            fit += task.step_reward(motors, raw)
        world.set_wheel_speeds(motors)
        world.step()
    return fit


def fitness_samples(
    n_controllers: int = 48, seed: int = 1, recovery: int = 30, steps: int = 175, robots: int = 6
) -> tuple[np.ndarray, np.ndarray]:
    """
    Return (pybullet, planar) obstacle-avoidance fitness of the same random controllers.

    From the same start poses, ``robots`` controllers evaluated at once, seed 000's timing by
    default.
    """
    from thymio_adapt.config import ExperimentConfig
    from thymio_adapt.world.pybullet_world import PyBulletWorld
    from thymio_adapt.world.planar.world import PlanarWorld

    cfg = ExperimentConfig()
    rng = np.random.default_rng(seed)
    r = cfg.controller.weight_range
    out_pb, out_pl = [], []
    for b in range(math.ceil(n_controllers / robots)):
        weights = rng.uniform(-r, r, (robots, 16))
        wseed = int(rng.integers(2**31))
        pb = PyBulletWorld(
            robots,
            cfg.timing.control_period,
            np.random.default_rng(wseed),
            ir_noise_sd=cfg.world.ir_noise_sd,
        )
        try:
            start = pb.poses()
            out_pb.append(_evaluate(pb, weights, recovery, steps, cfg))
        finally:
            pb.close()
        pl = PlanarWorld(
            robots,
            cfg.timing.control_period,
            np.random.default_rng(wseed),
            ir_noise_sd=cfg.world.ir_noise_sd,
            start_poses=start,
        )
        out_pl.append(_evaluate(pl, weights, recovery, steps, cfg))
    return np.concatenate(out_pb)[:n_controllers], np.concatenate(out_pl)[:n_controllers]


def compare(a: np.ndarray, b: np.ndarray) -> dict:
    """Two-sample tests (scipy): KS and Mann-Whitney U p-values, paired Wilcoxon, medians."""
    from scipy import stats

    ks = stats.ks_2samp(a, b)
    mw = stats.mannwhitneyu(a, b, alternative="two-sided")
    diff = a - b
    wil = stats.wilcoxon(diff) if np.any(diff != 0) else None
    return {
        "n": int(len(a)),
        "median_pybullet": float(np.median(a)),
        "median_planar": float(np.median(b)),
        "ks_p": float(ks.pvalue),
        "mannwhitney_p": float(mw.pvalue),
        "wilcoxon_paired_p": float(wil.pvalue) if wil is not None else 1.0,
        "pearson_r_paired": (
            float(np.corrcoef(a, b)[0, 1]) if np.std(a) > 0 and np.std(b) > 0 else float("nan")
        ),
    }


def crossval_figure(path: str | Path, n_controllers: int = 60, seed: int = 1) -> dict:
    """Draw the cross-validation figure to ``path`` and return all its numbers."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ir = ir_agreement(seed=seed)
    a, b = fitness_samples(n_controllers, seed)
    res = {"ir": ir, "fitness": compare(a, b)}
    from matplotlib.ticker import FuncFormatter

    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    kilo = FuncFormatter(lambda v, _: f"{v / 1000:.0f}k")
    for data, label in ((a, "pybullet"), (b, "planar")):
        xs = np.sort(data)
        ax[0].step(xs, np.arange(1, len(xs) + 1) / len(xs), where="post", label=label)
    ax[0].set_xlabel("obstacle-avoidance fitness (205 steps)")
    ax[0].set_ylabel("ECDF")
    f = res["fitness"]
    ax[0].set_title(
        f"{f['n']} random controllers: KS p={f['ks_p']:.2f}, MW p={f['mannwhitney_p']:.2f}"
    )
    ax[0].legend()
    lim = [min(a.min(), b.min()), max(a.max(), b.max())]
    ax[1].plot(lim, lim, color="0.6", lw=1)
    ax[1].scatter(a, b, s=12)
    ax[1].set_xlabel("pybullet fitness")
    ax[1].set_ylabel("planar fitness (same controller, same start)")
    ax[1].set_title(
        f"paired r={f['pearson_r_paired']:.2f}; IR max |diff| {ir['max_abs_diff']:.2g} "
        f"(tol {IR_TOLERANCE:g})"
    )
    for a_ in ax:
        a_.xaxis.set_major_formatter(kilo)
    ax[1].yaxis.set_major_formatter(kilo)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return res


if __name__ == "__main__":  # pragma: no cover
    import json
    import sys

    print(
        json.dumps(
            crossval_figure(sys.argv[1] if len(sys.argv) > 1 else "planar_crossval.png"), indent=2
        )
    )
