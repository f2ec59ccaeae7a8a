"""
``thymio-adapt show BAG --best``: the best robot of a seed-002 run, replayed.

The best genome of the run (highest assigned fitness over the generations' ``DlesGenerationBest``
records; the later generation on ties) is decoded into its body and HyperNEAT controller with the
run's own configuration and evaluated once more in the run's arena. With a display (``DISPLAY``
set, or ``--gui``) it plays in pybullet's GUI in real time, again and again until Ctrl-C or the
window is closed; without one, the replay's top-view trajectory over the arena is written as a PNG.

Note: a Baldwinian genome keeps its inherited controller (the learned one is not inherited), so its
replay shows that controller and may score below the learned fitness that was assigned.
May import everything but ``ros``.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

from thymio_adapt.config import ConfigError


def best_of_run(run):
    """Return the ``DlesGenerationBest`` with the highest fitness (later generation on ties)."""
    if not run.bests:
        raise ConfigError(f"{run.path}: no finished generation in this bag")
    return max(run.bests, key=lambda b: (b.fitness, b.outer_generation))


class _RealTime:
    """Wraps a controller so that each control step takes ``period`` of wall time (GUI replay)."""

    def __init__(self, controller, period: float):
        self.controller, self.period = controller, period
        self._next = None

    def step(self, sensors):
        now = time.perf_counter()
        if self._next is not None and self._next > now:
            time.sleep(self._next - now)
        self._next = max(now, self._next or now) + self.period
        return self.controller.step(sensors)


def _load(bag: Path):
    from thymio_adapt.bags.bagio import BagReadError
    from thymio_adapt.studies.seed002.load import read_dles_run

    try:
        run = read_dles_run(bag)
    except BagReadError as exc:
        raise ConfigError(str(exc)) from None
    if run.config_error or not hasattr(run.config, "dles"):
        raise ConfigError(
            f"{bag}: its configuration does not validate any more: {run.config_error}"
        )
    return run


def plot_trajectory(layout, trajectory, path: Path, title: str, target_radius: float) -> Path:
    """Top view: walls, steps (shaded by height), start, target and the robot's path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Rectangle

    from thymio_adapt.analysis.figures import save_figure

    fig, ax = plt.subplots(figsize=(5.0, 5.0))
    top = max([b.centre[2] + b.half[2] for b in layout.boxes if b.kind == "step"] + [1e-9])
    for b in sorted(layout.boxes, key=lambda b: (b.kind != "step", b.centre[2])):
        (x, y, z), (hx, hy, hz) = b.centre, b.half
        if b.kind == "step":
            ax.add_patch(
                Rectangle(
                    (x - hx, y - hy),
                    2 * hx,
                    2 * hy,
                    color="tab:brown",
                    alpha=0.12 + 0.25 * (z + hz) / top,
                    lw=0,
                )
            )
        else:
            ax.add_patch(Rectangle((x - hx, y - hy), 2 * hx, 2 * hy, color="0.25", lw=0))
    tx, ty = layout.target
    ax.add_patch(Circle((tx, ty), target_radius, fill=False, color="tab:red", lw=1.2))
    ax.plot([tx], [ty], "*", color="tab:red", ms=10, label="target / beacon")
    ax.plot([0], [0], "o", color="tab:blue", ms=6, label="start")
    if trajectory:
        xs = [p[1] for p in trajectory]
        ys = [p[2] for p in trajectory]
        ax.plot(xs, ys, "-", color="tab:green", lw=1.5, label="path")
        ax.plot(xs[-1:], ys[-1:], "s", color="tab:green", ms=5, label="final position")
    ax.set_aspect("equal")
    ax.set_xlim(-1.05, 1.05)
    ax.set_ylim(-1.05, 1.05)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title, fontsize=8)
    ax.legend(loc="lower right", fontsize=7)
    written = save_figure(fig, path, formats=("png",))
    return written[0]


def show_best(bag: str | Path, out: str | Path | None = None, gui: bool | None = None) -> int:
    """
    Replay the best robot of ``bag``.

    GUI with a display, else a trajectory PNG at ``out``, default ``<bag>_best.png`` next to the
    bag.
    """
    from thymio_adapt.robots.modular.body import descriptor_code
    from thymio_adapt.world.modular.evaluator import decode_genome_body, make_controller
    from thymio_adapt.world.modular.sim import DlesWorld

    bag = Path(bag)
    if gui and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise ConfigError(
            "--gui: no display (DISPLAY is not set); without --gui a trajectory PNG is written"
        )
    run = _load(bag)
    cfg = run.config.dles
    best = best_of_run(run)
    body = decode_genome_body(cfg, best.genome["body"])
    code = descriptor_code(body.descriptor())
    head = (
        f"{run.name} seed {run.config.seed}: best of generation {best.outer_generation + 1}, "
        "individual "
        f"{best.individual}, assigned fitness {best.fitness:.3f}, body {code} ({body.summary()})"
    )
    print(head)
    if not body.actuators:
        print("this body has no actuator: it cannot move (nothing to replay)")
    if gui is None:
        gui = bool(os.environ.get("DISPLAY"))
    if gui:
        import pybullet as pb

        world = DlesWorld(cfg.arena, cfg, gui=True)
        try:
            world.load_body(body)
            pb.resetDebugVisualizerCamera(
                1.8, 45, -50, (0.3, 0.3, 0), physicsClientId=world.client
            )
            print("replaying in the pybullet window (Ctrl-C or close the window to stop)")
            while True:
                res = world.evaluate(
                    _RealTime(
                        make_controller(cfg, body, best.genome["brain"]),
                        cfg.physics.control_period,
                    )
                )
                print(
                    f"replay: fitness {res.fitness:.3f}, final position ({res.final_xy[0]:.2f}, "
                    f"{res.final_xy[1]:.2f}) after {res.sim_time:.1f} s, target reached: "
                    f"{res.reached}"
                )
                time.sleep(1.0)
        except KeyboardInterrupt:
            pass
        except pb.error:  # the window was closed
            pass
        finally:
            world.close()
        return 0
    traj: list = []
    world = DlesWorld(cfg.arena, cfg)
    try:
        res = None
        if body.actuators:
            world.load_body(body)
            res = world.evaluate(make_controller(cfg, body, best.genome["brain"]), trajectory=traj)
        layout = world.layout
    finally:
        world.close()
    path = Path(out) if out is not None else bag.parent / f"{bag.name}_best.png"
    if res is not None:
        text = (
            f"replay fitness {res.fitness:.3f} (assigned {best.fitness:.3f}), {res.sim_time:.1f} s"
            f"{', target reached' if res.reached else ''}"
        )
    else:
        text = "no actuator: the body stays at the start"
    plot_trajectory(
        layout,
        traj,
        path,
        f"{run.name} seed {run.config.seed}, generation {best.outer_generation + 1}, "
        f"body {code}\n{text}",
        cfg.physics.target_radius,
    )
    print(f"{text}\nno display: trajectory written to {path}", file=sys.stdout)
    return 0


__all__ = ["best_of_run", "plot_trajectory", "show_best"]
