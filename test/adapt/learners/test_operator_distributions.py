"""
The seed-000 operators as distributions, not means.

Each random operator is checked against the distribution the paper and the original code define:
the (1+1)-ES step N(0, σ) independently per used weight, clipped both ways; genome bits drawn and
flipped independently per bit; the initial genome's inactive share; and the boundary rule that
takes a broadcast exactly once. A mutant that shares one draw between weights or bits, ignores σ,
clips one way, or takes a same-instant broadcast twice fails here even where the mean agrees.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from thymio_adapt.adapt import genome as gen
from thymio_adapt.adapt.agent import RobotAgent
from thymio_adapt.adapt.engine import make_engine
from thymio_adapt.adapt.learners.es import ESLearnerConfig, OnePlusOneES
from thymio_adapt.adapt.memome import PerceptronMemomeSpace, used_weights
from thymio_adapt.config import config_from_dict
from thymio_adapt.records import MemomeBroadcast
from thymio_adapt.running.seeding import delivery_rng

#: a test here fails by chance with about this probability
P_FLOOR = 1e-4


def _steps(sigma: float, n: int = 3000, weight_range: float = 1000.0) -> np.ndarray:
    """``n`` ES steps of all 16 weights from 0 with ``sigma`` (a range that never clips)."""
    space = PerceptronMemomeSpace(7, weight_range)
    es = OnePlusOneES(ESLearnerConfig(sigma_initial=sigma, sigma_max=max(sigma, 4.0)), space)
    rng = np.random.default_rng(int(sigma * 1000))
    genome = np.ones(7, dtype=bool)
    return np.array([es.mutate(np.zeros(16), genome, rng) for _ in range(n)])


@pytest.mark.parametrize("sigma", [0.05, 1.0, 3.0])
def test_es_step_is_normal_with_mean_zero_and_sd_sigma_in_every_weight(sigma):
    steps = _steps(sigma)
    for k in range(16):
        assert stats.kstest(steps[:, k] / sigma, "norm").pvalue > P_FLOOR
    pooled = steps.ravel()
    assert stats.ttest_1samp(pooled, 0.0).pvalue > P_FLOOR
    # sd within its 99.99 % chi-square interval
    n = pooled.size
    lo, hi = stats.chi2.ppf([P_FLOOR / 2, 1 - P_FLOOR / 2], n - 1)
    var = pooled.var(ddof=1)
    assert (n - 1) * var / hi <= sigma**2 <= (n - 1) * var / lo


def test_es_steps_are_independent_between_weights():
    steps = _steps(1.0)
    corr = np.corrcoef(steps.T)
    off = corr[~np.eye(16, dtype=bool)]
    # |r| of independent normals over 3000 draws: sd about 0.018
    assert np.abs(off).max() < 0.09
    assert (np.abs(np.diff(steps, axis=1)) > 0).all()


def test_es_clips_at_both_ends_of_the_weight_range():
    space = PerceptronMemomeSpace(7, 4.0)
    es = OnePlusOneES(ESLearnerConfig(sigma_initial=4.0), space)
    rng = np.random.default_rng(3)
    genome = np.ones(7, dtype=bool)
    high, low = np.full(16, 3.9), np.full(16, -3.9)
    up = np.array([es.mutate(high, genome, rng) for _ in range(500)])
    down = np.array([es.mutate(low, genome, rng) for _ in range(500)])
    both = np.concatenate([up, down])
    assert both.max() == 4.0 and both.min() == -4.0
    # a step from 3.9 leaves the range upwards about half the time, downwards from -3.9 likewise
    assert 0.4 < (up == 4.0).mean() < 0.6 and 0.4 < (down == -4.0).mean() < 0.6
    # inside the range nothing is clipped
    assert ((up > -4.0) & (up < 4.0)).mean() > 0.4


def test_es_leaves_the_unused_weights_of_a_genome_as_they_are():
    space = PerceptronMemomeSpace(7, 4.0)
    es = OnePlusOneES(ESLearnerConfig(sigma_initial=1.0), space)
    rng = np.random.default_rng(4)
    genome = np.array([1, 0, 0, 1, 1, 0, 1], dtype=bool)
    used = used_weights(genome)
    w = np.linspace(-2, 2, 16)
    kids = np.array([es.mutate(w, genome, rng) for _ in range(200)])
    assert (kids[:, ~used] == w[~used]).all()
    assert (kids[:, used] != w[used]).mean() == 1.0


def _binomial_fit(counts: np.ndarray, n: int, p: float) -> float:
    """Chi-square goodness of fit of ``counts`` (per trial) to Binomial(n, p), tails pooled."""
    observed = np.bincount(counts, minlength=n + 1).astype(float)
    expected = stats.binom.pmf(np.arange(n + 1), n, p) * counts.size
    keep = expected >= 5
    obs = np.append(observed[keep], observed[~keep].sum())
    exp = np.append(expected[keep], expected[~keep].sum())
    if exp[-1] == 0:
        obs, exp = obs[:-1], exp[:-1]
    exp *= obs.sum() / exp.sum()
    return stats.chisquare(obs, exp).pvalue


def test_random_genome_draws_each_bit_on_its_own():
    rng = np.random.default_rng(7)
    gs = np.array([gen.random_genome(rng, 0.3) for _ in range(5000)])
    inactive = ~gs
    for k in range(7):
        assert stats.binomtest(int(inactive[:, k].sum()), 5000, 0.3).pvalue > P_FLOOR
    assert _binomial_fit(inactive.sum(axis=1), 7, 0.3) > P_FLOOR


def test_bit_flip_flips_each_bit_on_its_own():
    rng = np.random.default_rng(6)
    g = np.array([1, 0, 1, 1, 0, 0, 1], dtype=bool)
    flips = np.array([gen.bit_flip(g, 0.2, rng) ^ g for _ in range(5000)])
    for k in range(7):
        assert stats.binomtest(int(flips[:, k].sum()), 5000, 0.2).pvalue > P_FLOOR
    assert _binomial_fit(flips.sum(axis=1), 7, 0.2) > P_FLOOR


def test_uniform_crossover_takes_each_bit_on_its_own():
    rng = np.random.default_rng(8)
    a, b = np.ones(7, dtype=bool), np.zeros(7, dtype=bool)
    kids = np.array([gen.uniform_crossover(a, b, rng) for _ in range(5000)])
    assert _binomial_fit(kids.sum(axis=1), 7, 0.5) > P_FLOOR


@pytest.mark.parametrize("chance", [0.0, 0.3, 0.8])
def test_initial_genome_of_an_evolving_robot_has_the_inactive_share(chance):
    cfg = config_from_dict({"evolution": {"enabled": True, "inactive_chance": chance}})
    ops = gen.SensorMaskGenome(cfg.evolution, 7)
    rng = np.random.default_rng(11)
    firsts = np.array([ops.initial(rng) for _ in range(3000)])
    inactive = (~firsts).sum(axis=1)
    if chance == 0.0:
        assert (inactive == 0).all()
    else:
        assert _binomial_fit(inactive, 7, chance) > P_FLOOR
    off = gen.SensorMaskGenome(config_from_dict({}).evolution, 7)
    everything = off.initial(rng)
    assert everything.dtype == bool and everything.all()  # without evolution: all active


def _agent(**kw) -> RobotAgent:
    cfg = config_from_dict({"learning": {"reevaluation_rate": 0.0}, "social": {"rate": 0.0}, **kw})
    return RobotAgent(
        make_engine(cfg, "thymio_0", np.random.default_rng(0)),
        delivery_rng=delivery_rng(cfg.seed, 0),
    )


def test_a_same_instant_broadcast_is_taken_once_at_the_next_boundary():
    a = _agent()
    a.finish_evaluation(1.0, now=1.0)  # the initial evaluation: no read
    taken: list = []
    a.engine.receive_memome = taken.append
    msg = MemomeBroadcast("thymio_1", 0, 0, (True,) * 7, (0.5,) * 16, 10.0, 2.0)
    a.accept(msg)
    a.finish_evaluation(1.0, now=2.0)  # stamped now: waits
    assert taken == [] and a.inbox == [msg]
    a.finish_evaluation(1.0, now=3.0)
    assert taken == [msg] and a.inbox == []
    a.finish_evaluation(1.0, now=4.0)
    assert taken == [msg]  # never again
