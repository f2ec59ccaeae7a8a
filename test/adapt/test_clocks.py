"""
Robot clocks out of lock-step and the original inbox's half drain (seed 000, issue 18).

The half drain is checked against a replay of the original ``Inbox.popAll``
(original_code_ICES.py:116-124), the clocks as distributions and in whole runs: a broadcast is
taken in at the first boundary after it was sent, never before.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from thymio_adapt.adapt.agent import RobotAgent
from thymio_adapt.adapt.clocks import RobotClocks
from thymio_adapt.adapt.engine import make_engine
from thymio_adapt.config import ConfigError, config_from_dict
from thymio_adapt.records import MemomeBroadcast
from thymio_adapt.running import runner
from thymio_adapt.running.seeding import clock_rng, delivery_rng

from support.batch_runs import six_robots, tap_agents


def original_pop_all(inbox: list) -> list:
    """Pop as the original code's ``Inbox.popAll`` does (from the list it iterates over)."""
    items = []
    for _ in inbox:
        items.append(inbox.pop(0))
    return items


def _agent(**social) -> RobotAgent:
    cfg = config_from_dict(
        {"learning": {"reevaluation_rate": 0.0}, "social": {"rate": 0.0, **social}}
    )
    return RobotAgent(
        make_engine(cfg, "thymio_0", np.random.default_rng(0)),
        delivery_rng=delivery_rng(cfg.seed, 0),
    )


def _memome(k: int, stamp: float) -> MemomeBroadcast:
    return MemomeBroadcast(f"thymio_{1 + k % 5}", 0, k, (True,) * 7, (0.1,) * 16, 1.0, stamp)


def test_half_drain_reads_what_the_original_inbox_read():
    rng = np.random.default_rng(5)
    agent = _agent(inbox_read="half_drain", delivery_order="sender")
    taken: list = []
    agent.engine.receive_memome = taken.append
    agent.finish_evaluation(1.0, now=0.5)  # the initial evaluation: no read
    original: list = []
    sent = 0
    for boundary in range(1, 60):
        now = float(boundary)
        # each arrival stamped after the one before: stamp order is arrival order
        arrivals = [
            _memome(sent + j, now - 0.9 + 0.01 * j) for j in range(int(rng.integers(0, 9)))
        ]
        sent += len(arrivals)
        for m in arrivals:
            agent.accept(m)
        original.extend(arrivals)
        before = len(taken)
        agent.finish_evaluation(1.0, now=now)
        expected = original_pop_all(original)
        assert taken[before:] == expected, boundary  # the same messages, oldest first
    assert len(original) > 0  # a backlog builds up, as on the robots


def test_reading_all_takes_every_due_broadcast():
    agent = _agent(inbox_read="all", delivery_order="sender")
    taken: list = []
    agent.engine.receive_memome = taken.append
    agent.finish_evaluation(1.0, now=0.5)
    for k in range(5):
        agent.accept(_memome(k, 0.7))
    agent.finish_evaluation(1.0, now=1.0)
    assert len(taken) == 5 and agent.inbox == []


def test_clock_phases_are_uniform_and_offsets_stay_in_the_period():
    phases = [RobotClocks([clock_rng(seed, 0)], 10.0, 0.05).phases[0] for seed in range(3000)]
    assert stats.kstest(phases, "uniform").pvalue > 1e-4
    clocks = RobotClocks([clock_rng(7, i) for i in range(6)], 10.0, 0.05)
    offsets = np.array([clocks.offsets() for _ in range(3000)])
    assert (offsets >= 0).all() and (offsets < 10.0).all()
    inside = (clocks.phases > 0.2) & (clocks.phases < 0.8)  # away from the clipped edges
    jitter = offsets[:, inside] / 10.0 - clocks.phases[inside]
    assert np.allclose(jitter.mean(axis=0), 0.0, atol=0.005)
    assert np.allclose(jitter.std(axis=0), 0.05, rtol=0.08)
    # each robot's own stream: robot 3 draws the same whatever the swarm's size
    assert RobotClocks([clock_rng(7, 3)], 10.0, 0.05).phases[0] == clocks.phases[3]


def _cfg(clocks: str, **social):
    return six_robots(
        "clocks",
        30,
        4,
        {"recovery_steps": 3, "evaluation_steps": 16, "clocks": clocks},
        social={"inbox_read": "all", **social},
    )


def _taken_memomes(monkeypatch, cfg):
    """
    Run ``cfg``; return every memome take-in as (previous read, this read, memome).

    The reads are the receiver's boundary times at which it read its inbox.
    """
    seen = []

    def tap(agent):
        take = agent.engine.receive_memome
        finish = agent.finish_evaluation
        state = {"read": -1.0}

        def finish_evaluation(fitness, now):
            reads = not agent.engine.evaluating_uncounted
            state["now"] = now
            out = finish(fitness, now)
            if reads:
                state["read"] = now
            return out

        def receive_memome(msg):
            seen.append((state["read"], state["now"], msg))
            take(msg)

        agent.finish_evaluation = finish_evaluation
        agent.engine.receive_memome = receive_memome

    tap_agents(monkeypatch, tap)
    return runner.run_swarm(cfg), seen


@pytest.mark.slow
@pytest.mark.whole_run
def test_offset_clocks_take_each_broadcast_at_the_first_boundary_after_its_send(monkeypatch):
    period = (3 + 16) * 0.05
    result, seen = _taken_memomes(monkeypatch, _cfg("phase_offsets"))
    assert len(seen) > 100
    sent_after_read = np.array([msg.stamp - prev for prev, _, msg in seen])
    lags = np.array([now - msg.stamp for _, now, msg in seen])
    # sent after the receiver's previous read and before this one: read at the first boundary
    # after its send, never before it was sent
    assert (sent_after_read > 0).all() and (lags > 0).all()
    # spread over the period: the senders' clocks run ahead of or behind the receiver's
    assert np.quantile(sent_after_read / period, [0.1, 0.9]).tolist() == pytest.approx(
        [0.1, 0.9], abs=0.12
    )
    lockstep_result, lockstep_seen = _taken_memomes(monkeypatch, _cfg("lockstep"))
    # lock-step: sent at the instant of the previous read (after it), read at the next
    assert all(msg.stamp == prev for prev, _, msg in lockstep_seen)
    assert np.allclose([now - msg.stamp for _, now, msg in lockstep_seen], period)
    assert result.records != lockstep_result.records


@pytest.mark.whole_run
def test_offset_clocks_give_the_same_run_for_the_same_seed():
    a = runner.run_swarm(_cfg("phase_offsets", inbox_read="half_drain")).records
    b = runner.run_swarm(_cfg("phase_offsets", inbox_read="half_drain")).records
    assert a == b
    c = runner.run_swarm(_cfg("phase_offsets")).records
    assert a != c  # the half drain changes what is learned


def test_the_ros_graph_refuses_offset_clocks():
    from thymio_adapt.adapt.clocks import require_lockstep

    require_lockstep(_cfg("lockstep"))
    with pytest.raises(ConfigError, match="batch runner only"):
        require_lockstep(_cfg("phase_offsets"))
