"""
Robots that differ and a channel that loses messages: world and social options of seed 000.

``world.wheel_gain_sd`` and ``world.ir_gain_sd`` give each simulated robot its own wheel and sensor
gains (real Thymios differ in both); ``social.message_loss`` drops broadcasts per receiver. Both
default to identical robots and a lossless channel, and leave every other draw of a run as it
was. The loss draws are tested as a distribution: rate, independence between receivers and
messages, and independence of the arrival order. Without ROS.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from thymio_adapt.adapt.channel import MessageLoss
from thymio_adapt.adapt.social import Verdict
from thymio_adapt.config import ConfigError, config_from_dict
from thymio_adapt.records import GenomeBroadcast, MemomeBroadcast
from thymio_adapt.running.agents import make_agent
from thymio_adapt.world import PyBulletWorld, open_arena
from thymio_adapt.world.pybullet_world import GAIN_RANGE, robot_gains

DT = 0.05
P_FLOOR = 1e-3


def _memomes(n_senders: int = 5, evaluations: int = 400) -> list[MemomeBroadcast]:
    return [
        MemomeBroadcast(f"thymio_{s}", 0, e, (True,) * 7, (0.1,) * 16, 10.0, stamp=float(e))
        for s in range(1, n_senders + 1)
        for e in range(evaluations)
    ]


# -- the channel ---------------------------------------------------------------------------------
@pytest.mark.parametrize("p", [0.1, 0.3, 0.6])
def test_each_receiver_loses_a_binomial_share_of_the_broadcasts(p):
    msgs = _memomes()
    for receiver in range(3):
        lost = sum(MessageLoss(7, receiver, p).lost(m) for m in msgs)
        assert stats.binomtest(lost, len(msgs), p).pvalue > P_FLOOR


def test_losses_are_independent_between_receivers_senders_and_kinds():
    msgs = _memomes()
    a = np.array([MessageLoss(7, 0, 0.5).lost(m) for m in msgs])
    b = np.array([MessageLoss(7, 1, 0.5).lost(m) for m in msgs])
    table = [[np.sum(a & b), np.sum(a & ~b)], [np.sum(~a & b), np.sum(~a & ~b)]]
    assert stats.chi2_contingency(table).pvalue > P_FLOOR
    # consecutive evaluations of one sender: no runs longer than chance
    runs = stats.chisquare(np.bincount(a.reshape(5, 400)[:, 1:].ravel() * 2
                                       + a.reshape(5, 400)[:, :-1].ravel(), minlength=4))
    assert runs.pvalue > P_FLOOR
    genomes = [GenomeBroadcast(m.sender, 0, m.evaluation, m.active_sensors, 1.0) for m in msgs]
    g = np.array([MessageLoss(7, 0, 0.5).lost(m) for m in genomes])
    assert 0.4 < np.mean(g == a) < 0.6  # a genome and a memome of one evaluation: independent


def test_a_receiver_loses_the_same_messages_in_any_arrival_order_and_seed_changes_them():
    msgs = _memomes(3, 100)
    ordered = {m for m in msgs if MessageLoss(11, 2, 0.4).lost(m)}
    shuffled = [msgs[i] for i in np.random.default_rng(0).permutation(len(msgs))]
    loss = MessageLoss(11, 2, 0.4)
    assert {m for m in shuffled if loss.lost(m)} == ordered and loss.lost_count == len(ordered)
    other_seed = {m for m in msgs if MessageLoss(12, 2, 0.4).lost(m)}
    assert other_seed != ordered


def test_a_loss_is_the_draw_keyed_by_receiver_sender_kind_and_evaluation():
    """The key that makes losses independent of arrival order, recomputed by hand."""
    import zlib

    from thymio_adapt.adapt.channel import LOSS_KEY

    def by_hand(seed, receiver, p, msg):
        kind = 0 if isinstance(msg, GenomeBroadcast) else 1
        sender = zlib.crc32(str(msg.sender).encode("utf-8", "replace"))
        key = (LOSS_KEY, receiver, sender, kind, int(msg.evaluation) & 0xFFFFFFFF)
        return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=key)).random() < p

    memomes = _memomes(3, 60)
    memomes += [MemomeBroadcast("thymio_\udcff", 0, 2**40 + e, (True,) * 7, (0.1,) * 16, 1.0,
                                stamp=1.0) for e in range(60)]  # fmt: skip
    genomes = [GenomeBroadcast(m.sender, 0, m.evaluation, m.active_sensors, 1.0) for m in memomes]
    loss = MessageLoss(7, 2, 0.4)
    got = [loss.lost(m) for m in memomes + genomes]
    assert got == [by_hand(7, 2, 0.4, m) for m in memomes + genomes]
    assert loss.lost_count == sum(got) and 0 < sum(got) < len(got)


def test_a_lossless_channel_loses_nothing_and_a_certain_loss_is_refused():
    assert not any(MessageLoss(7, 0, 0.0).lost(m) for m in _memomes(2, 50))
    with pytest.raises(ValueError, match=r"message loss must be in \[0, 1\), got 1.0"):
        MessageLoss(7, 0, 1.0)
    with pytest.raises(ConfigError, match="message_loss"):
        config_from_dict({"social": {"message_loss": 1.0}})


def test_a_lost_broadcast_never_reaches_the_agent_and_is_not_a_reject():
    cfg = config_from_dict({"robots": 6, "social": {"message_loss": 0.5}})
    agent = make_agent(cfg, 0)
    assert agent.loss.p == 0.5 and agent.loss.receiver == 0 and agent.loss.seed == cfg.seed
    verdicts = [agent.receive(m) for m in _memomes(5, 40)]
    lost = verdicts.count(Verdict.LOST)
    assert lost == agent.loss.lost_count and 0 < lost < 200
    assert verdicts.count(Verdict.ACCEPTED) == len(agent.inbox) == 200 - lost
    assert agent.rejected_total == 0
    node_side = make_agent(cfg, 0, with_filter=False)  # the ROS engine node: accept()
    for m in _memomes(5, 40):
        node_side.accept(m)
    assert node_side.inbox == agent.inbox
    assert make_agent(config_from_dict({}), 0).loss is None


# -- robots that differ ---------------------------------------------------------------------
def test_gains_are_one_plus_normal_noise_clipped_and_wheels_do_not_depend_on_sensors():
    rng = np.random.default_rng(np.random.SeedSequence(4))
    wheel, ir = robot_gains(rng, 400, 7, 0.1, 0.2)
    assert wheel.shape == (400, 2) and ir.shape == (400, 7)
    assert stats.kstest((wheel.ravel() - 1.0) / 0.1, "norm").pvalue > P_FLOOR
    inside = ir[(ir > GAIN_RANGE[0]) & (ir < GAIN_RANGE[1])]
    assert stats.kstest((inside - 1.0) / 0.2, stats.truncnorm(-2.5, 2.5).cdf).pvalue > P_FLOOR
    assert ir.min() >= GAIN_RANGE[0] and ir.max() <= GAIN_RANGE[1]
    same_wheels, ones = robot_gains(np.random.default_rng(np.random.SeedSequence(4)), 400, 7,
                                    0.1, 0.0)
    np.testing.assert_array_equal(same_wheels, wheel)
    assert np.all(ones == 1.0)
    plain = robot_gains(np.random.default_rng(0), 3, 7, 0.0, 0.0)
    assert all(np.all(g == 1.0) for g in plain)


def test_differing_robots_start_where_identical_ones_do_and_draw_the_same_noise():
    kw = {"ir_noise_sd": 10.0}
    same = PyBulletWorld(6, DT, np.random.default_rng(np.random.SeedSequence(9)), **kw)
    other = PyBulletWorld(6, DT, np.random.default_rng(np.random.SeedSequence(9)),
                          wheel_gain_sd=0.1, ir_gain_sd=0.2, **kw)
    try:
        np.testing.assert_array_equal(same.poses(), other.poses())
        assert not np.all(other.wheel_gains == 1.0) and not np.all(other.ir_gains == 1.0)
        np.testing.assert_array_equal(same._noise, other._noise)
    finally:
        same.close()
        other.close()


def test_a_robot_with_unequal_wheels_turns_on_a_straight_command():
    poses = [[0.0, 0.0, 0.0]]
    w = PyBulletWorld(1, DT, np.random.default_rng(np.random.SeedSequence(1)),
                      arena=open_arena(), start_poses=np.array(poses), ir_noise_sd=0.0,
                      wheel_gain_sd=0.1)
    try:
        w.wheel_gains[:] = [[0.9, 1.1]]
        w._same_wheels = False
        w.set_wheel_speeds(np.array([[200.0, 200.0]]))
        np.testing.assert_array_equal(w.wheel_speeds, [[200.0, 200.0]])  # the command is kept
        for _ in range(40):
            w.step()
        heading = w.poses()[0, 2]
        expected = (220.0 - 180.0) / 2930.0 / w._axis * 40 * DT  # right faster: turns left
        assert heading == pytest.approx(expected, rel=0.05)
    finally:
        w.close()


def test_a_sensor_with_a_gain_reads_the_rounded_scaled_value():
    def near_wall(**kw):
        w = PyBulletWorld(1, DT, np.random.default_rng(np.random.SeedSequence(2)),
                          arena=open_arena(), start_poses=np.zeros((1, 3)), ir_noise_sd=0.0, **kw)
        w.set_pose(0, 1.0 - 0.08 - 0.04, 0.02, 0.3)  # 4 cm from the east wall, at an angle
        return w

    plain, gained = near_wall(), near_wall(ir_gain_sd=0.3)
    try:
        raw, got = plain.refresh_sensors(), gained.refresh_sensors()
        assert (raw > 0).sum() >= 3, "several sensors must see the wall"
        np.testing.assert_array_equal(got, np.rint(raw * gained.ir_gains))
        assert not np.array_equal(got, raw)
    finally:
        plain.close()
        gained.close()


def test_world_gains_are_validated_by_name():
    with pytest.raises(ConfigError, match="wheel_gain_sd"):
        config_from_dict({"world": {"wheel_gain_sd": 0.4}})
    with pytest.raises(ConfigError, match="ir_gain_sd"):
        config_from_dict({"world": {"ir_gain_sd": -0.1}})
