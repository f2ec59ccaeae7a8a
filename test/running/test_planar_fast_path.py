"""
The batch runner's compiled fast path: same bits as stepping, hooks kept, fallbacks taken.

``EvaluationCycle.run`` runs a whole evaluation in the planar world's compiled loop when the
controller and the task supply compiled equivalents; these tests pin that it gives the step
loop's records bit for bit, that it really runs (the world is never stepped from Python), that
task hooks still run, and that every other combination steps.
"""

import dataclasses

import numpy as np
import pytest

from thymio_adapt.config import config_from_dict, read_yaml
from thymio_adapt.running.evaluation import EvaluationCycle
from thymio_adapt.running.runner import run_swarm
from thymio_adapt.running.study import find_config
from thymio_adapt.tasks.obstacle_avoidance import ObstacleAvoidance
from thymio_adapt.world.planar.world import PlanarWorld


def small(backend: str, evaluations: int = 24, robots: int = 3):
    """Seed 000's evolution with social learning, short enough for a test."""
    data = read_yaml(find_config("seed000_evolution_sl30"))
    return config_from_dict(data, [f"evaluations={evaluations}", f"robots={robots}",
                                   "evolution.lifetime=4", f"world.backend={backend}"])


def fields(records):
    return [dataclasses.asdict(r) for r in records]


class CountSteps:
    """Count the Python ``step()`` calls of every world built while active."""

    def __init__(self, monkeypatch, cls):
        self.calls = 0
        step = cls.step

        def counted(world):
            self.calls += 1
            step(world)

        monkeypatch.setattr(cls, "step", counted)


def test_planar_fast_path_gives_the_step_loops_records_bit_for_bit(monkeypatch):
    cfg = small("planar")
    steps = CountSteps(monkeypatch, PlanarWorld)
    fast = run_swarm(cfg)
    assert steps.calls == 0, "the fast path stepped the world from Python"
    slow = run_swarm(cfg, fast_path=False)
    assert steps.calls == slow.sim_seconds / cfg.timing.control_period > 0
    assert len(fast.records) == cfg.robots * cfg.evaluations
    assert fields(fast.records) == fields(slow.records)   # every field, exact floats
    assert fast.sim_seconds == slow.sim_seconds
    assert len({r.fitness for r in fast.records}) > 1


def test_pybullet_backend_has_no_fast_path_and_is_unchanged_by_the_flag():
    from thymio_adapt.world.pybullet_world import PyBulletWorld

    cfg = small("pybullet", evaluations=3, robots=2)
    assert not hasattr(PyBulletWorld, "compiled_loop")
    a, b = run_swarm(cfg), run_swarm(cfg, fast_path=False)
    assert fields(a.records) == fields(b.records) and len(a.records) == 6


class HookedTask(ObstacleAvoidance):
    """Obstacle avoidance plus hooks that read the world: begin notes the time, end adds it."""

    def begin(self, world):
        self.began_at = world.time

    def end(self, world):
        return np.full(self.n_robots, world.time - self.began_at)


class ScaledReward(ObstacleAvoidance):
    """A changed step reward: its inherited compiled equivalent no longer holds."""

    def step_reward(self, motors, raw, world=None):
        return 2.0 * super().step_reward(motors, raw, world)


@dataclasses.dataclass
class Candidate:
    weights: np.ndarray
    genome: np.ndarray


def evaluate(cfg, task_cls, fast: bool, evaluations: int = 3):
    """Fitness of a few evaluations with fixed random weights on a planar world; Python steps."""
    cycle = EvaluationCycle(cfg, cfg.robots, fast_path=fast)
    cycle.task = task_cls(cfg, cfg.robots)
    world = PlanarWorld(cfg.robots, cfg.timing.control_period, np.random.default_rng(5))
    rng = np.random.default_rng(3)
    python_steps = 0
    step = world.step

    def counted():
        nonlocal python_steps
        python_steps += 1
        step()

    world.step = counted
    out = []
    for _ in range(evaluations):
        cands = [Candidate(rng.uniform(-4, 4, 16), rng.random(7) < 0.8) for _ in range(cfg.robots)]
        cycle.begin(cands)
        out.append(cycle.run(world).copy())
        assert cycle.finished
    return np.array(out), python_steps, world.poses()


def test_task_hooks_run_on_the_fast_path_and_match_the_step_loop():
    cfg = small("planar")
    fit, py_steps, poses = evaluate(cfg, HookedTask, fast=True)
    assert py_steps == 0
    ref, ref_steps, ref_poses = evaluate(cfg, HookedTask, fast=False)
    assert ref_steps == 3 * (cfg.timing.recovery_steps + cfg.timing.evaluation_steps)
    assert np.array_equal(fit, ref) and np.array_equal(poses, ref_poses)
    # end's bonus is the measured span: begin ran after the recovery steps
    plain, _, _ = evaluate(cfg, ObstacleAvoidance, fast=True)
    span = cfg.timing.evaluation_steps * cfg.timing.control_period
    np.testing.assert_allclose(fit - plain, span, rtol=1e-12)


def test_a_task_without_a_valid_compiled_equivalent_falls_back_to_stepping():
    cfg = small("planar")
    fit, py_steps, _ = evaluate(cfg, ScaledReward, fast=True)
    assert py_steps == 3 * (cfg.timing.recovery_steps + cfg.timing.evaluation_steps)
    plain, _, _ = evaluate(cfg, ObstacleAvoidance, fast=True)
    assert np.array_equal(fit, 2.0 * plain)


def test_the_planar_world_refuses_commands_it_would_clip_and_foreign_arrays():
    from thymio_adapt.controllers.perceptron import CompiledController, perceptron_kernel

    cfg = small("planar")
    world = PlanarWorld(cfg.robots, 0.05, np.random.default_rng(0))
    task = ObstacleAvoidance(cfg, cfg.robots).compiled()
    params = np.zeros((cfg.robots, 19))
    state = np.zeros((cfg.robots, 1))
    ok = CompiledController(perceptron_kernel(), params, state, 300.0, 7)
    assert world.compiled_loop(ok, task) is not None
    assert world.compiled_loop(ok._replace(max_output=501.0), task) is None   # Thymio max 500
    assert world.compiled_loop(ok._replace(params=params[:2]), task) is None
    assert world.compiled_loop(ok._replace(n_sensors=8), task) is None
    single = np.zeros((cfg.robots, 1), np.float32)
    assert world.compiled_loop(ok._replace(state=single), task) is None


@pytest.mark.parametrize("n_sensors", [7, 3])
def test_perceptron_kernel_is_the_seed_formula(n_sensors):
    from thymio_adapt.config import ExperimentConfig
    from thymio_adapt.controllers.perceptron import Controllers

    cfg = ExperimentConfig()
    rng = np.random.default_rng(1)
    ctrl = Controllers(cfg.controller, 4, n_sensors)
    w = rng.uniform(-4, 4, (4, 2 * (n_sensors + 1)))
    g = rng.random((4, n_sensors)) < 0.6
    for i in range(4):
        ctrl.load(i, w[i], g[i])
    raw = rng.uniform(0, 4500, (4, n_sensors))
    s = np.clip((raw - 2250.0) / 2250.0, -1, 1)
    for i in range(4):
        wl, wr = w[i, :n_sensors] * g[i], w[i, n_sensors + 1:-1] * g[i]
        want = 300 * np.tanh([s[i] @ wl + w[i, n_sensors], s[i] @ wr + w[i, -1]])
        np.testing.assert_allclose(ctrl(raw)[i], want, rtol=1e-13)
    with pytest.raises(ValueError, match="shape"):
        ctrl(raw[:, :-1])
