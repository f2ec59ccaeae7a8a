"""
``thymio-adapt show BAG --best``: the best robot of a seed-002 run, replayed.

The best of the run (highest assigned fitness over the generations' ``DlesGenerationBest``
records; the later generation on ties) is decoded into its body, with the controller CPPN its
record stores (the one whose evaluation gave the assigned fitness: the genome's own for evolution
only, the best learned one for Lamarckian and Baldwinian, :mod:`.learner`), and evaluated once
more in the run's arena by the run's evaluator, which says whether the replay gives the recorded
fitness. With a display (``DISPLAY`` set, or ``--gui``) it plays in real time in the viewer of
the run's engine (MuJoCo's passive viewer, or pybullet's GUI), again and again until Ctrl-C or
the window is closed; without one, the replay's top-view trajectory over the arena is written as
a PNG. A bag whose records store no controller replays
the genome's own (for a Baldwinian run that is the inherited controller, not the learned one).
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


#: how far a replay in a fresh world may fall from the recorded fitness: the world's evaluation
#: is not a pure function of the controller (the first evaluation after a body is loaded differs
#: from later ones of the same controller, and those by ~1e-7 depending on what ran before;
#: measured up to 1.2e-4 over 70 inner-loop evaluations of 5 s, 0 at 15 s), so a fresh replay of a
#: controller the inner loop scored later in its job can differ by that much
REPLAY_TOLERANCE = 1e-3


def replays(recorded: float, replayed: float) -> bool:
    """Whether a replay reproduces a recorded fitness (within :data:`REPLAY_TOLERANCE`)."""
    return abs(replayed - recorded) <= REPLAY_TOLERANCE


def best_controller(best) -> dict:
    """Return the controller CPPN that earned ``best`` its fitness (the genome's if unrecorded)."""
    return best.controller if best.controller is not None else best.genome["brain"]


def replay_fitness(cfg, best, evaluator: str | None = None) -> float:
    """
    Evaluate ``best``'s body with its recorded controller once more, as the run evaluated it.

    ``cfg``: the run's DlesConfig; ``evaluator``: the run's evaluator (``module:Class``, default
    the one :func:`~.learner.run_job` uses), built afresh for this one evaluation.
    """
    from thymio_adapt.studies.seed002.learner import DEFAULT_EVALUATOR, resolve

    ev = resolve(evaluator or DEFAULT_EVALUATOR)(cfg, best.genome["body"])
    try:
        return float(ev.evaluate(best_controller(best)))
    finally:
        ev.close()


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


class _WindowClosed(Exception):
    """The viewer's window was closed during a replay."""


def _print_replay(res) -> None:
    print(
        f"replay: fitness {res.fitness:.3f}, final position ({res.final_xy[0]:.2f}, "
        f"{res.final_xy[1]:.2f}) after {res.sim_time:.1f} s, target reached: {res.reached}"
    )


def _play_pybullet(cfg, body, controller) -> None:
    """Replay in pybullet's GUI until its window is closed (``controller()`` makes a fresh one)."""
    import pybullet as pb

    from thymio_adapt.world.modular.sim import DlesWorld

    world = DlesWorld(cfg.arena, cfg, gui=True)
    try:
        world.load_body(body)
        pb.resetDebugVisualizerCamera(1.8, 45, -50, (0.3, 0.3, 0), physicsClientId=world.client)
        print("replaying in the pybullet window (Ctrl-C or close the window to stop)")
        while True:
            _print_replay(world.evaluate(controller()))
            time.sleep(1.0)
    except pb.error:  # the window was closed
        pass
    finally:
        world.close()


def _play_mujoco(cfg, body, controller) -> None:
    """
    Replay in MuJoCo's passive viewer until its window is closed.

    The viewer shows the evaluating ``MjData`` itself, synced after every control step, so what
    is watched is the run's own physics.
    """
    import mujoco.viewer

    from thymio_adapt.world.modular.mujoco_sim import MujocoWorld

    world = MujocoWorld(cfg.arena, cfg)
    world.load_body(body)
    viewer = mujoco.viewer.launch_passive(world.model, world.data)

    def sync(_world, _data):
        if not viewer.is_running():
            raise _WindowClosed
        viewer.sync()

    try:
        print("replaying in the MuJoCo viewer (Ctrl-C or close the window to stop)")
        while viewer.is_running():
            _print_replay(world.evaluate(controller(), monitor=sync))
            time.sleep(1.0)
    except _WindowClosed:
        pass
    finally:
        viewer.close()
        world.close()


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
    from thymio_adapt.world.modular.mujoco_sim import make_sim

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
    brain = best_controller(best)
    if best.controller is None:
        print("the bag stores no evaluated controller: replaying the genome's own")
    if not body.actuators:
        print("this body has no actuator: it cannot move (nothing to replay)")
    if gui is None:
        gui = bool(os.environ.get("DISPLAY"))
    if gui:
        play = _play_mujoco if cfg.physics.backend == "mujoco" else _play_pybullet
        try:
            play(cfg, body, lambda: _RealTime(make_controller(cfg, body, brain),
                                              cfg.physics.control_period))
        except KeyboardInterrupt:
            pass
        return 0
    traj: list = []
    world = make_sim(cfg)  # the run's own backend, as replay_fitness
    try:
        res = None
        if body.actuators:
            world.load_body(body)
            res = world.evaluate(make_controller(cfg, body, brain), trajectory=traj)
        layout = world.layout
    finally:
        world.close()
    path = Path(out) if out is not None else bag.parent / f"{bag.name}_best.png"
    replay = replay_fitness(cfg, best)
    diff = replay - best.fitness
    verdict = (
        "matches" if diff == 0 else f"{'within' if replays(best.fitness, replay) else 'beyond'} "
        f"the replay tolerance {REPLAY_TOLERANCE:g}: {diff:+.2g}"
    )
    if res is not None:
        text = (
            f"replay fitness {replay:.3f} (assigned {best.fitness:.3f}: {verdict}), "
            f"{res.sim_time:.1f} s{', target reached' if res.reached else ''}"
        )
        if res.fitness != replay:
            text += f"\npath drawn by {cfg.physics.backend} (fitness {res.fitness:.3f} there)"
    else:
        text = (
            f"no actuator: the body stays at the start (fitness {replay:.3f}, assigned "
            f"{best.fitness:.3f}: {verdict})"
        )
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


__all__ = [
    "REPLAY_TOLERANCE",
    "best_controller",
    "best_of_run",
    "plot_trajectory",
    "replay_fitness",
    "replays",
    "show_best",
]
