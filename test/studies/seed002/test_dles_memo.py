"""
A job simulates each distinct controller once (``learner.SameControllerMemo``).

The key is what the CPPN computes (innovation numbers left out, everything else in); a repeated
network is answered from memory with the same float; a job still records every evaluation of
its budget, with the same fitness values as without the memo, and simulates fewer of them.
"""

from __future__ import annotations

import copy

import pytest

from support import dles_fakes
from thymio_adapt.studies.seed002 import learner
from thymio_adapt.studies.seed002.config import dles_config
from thymio_adapt.studies.seed002.evolution import _Outer
from thymio_adapt.studies.seed002.genome import dual_to_dict

BRAIN = {
    "nodes": [[0, 0.5, 1.0, "sigmoid", "sum"], [7, -0.2, 1.0, "gauss", "sum"]],
    "connections": [[-1, 0, 0.8, True, 11], [-2, 7, -1.5, True, 12], [7, 0, 0.3, False, 13]],
}


def _changed(path, value):
    b = copy.deepcopy(BRAIN)
    section, i, j = path
    b[section][i][j] = value
    return b


def test_the_key_leaves_out_innovation_numbers_only():
    key = learner.network_key(BRAIN)
    assert learner.network_key(_changed(("connections", 0, 4), 99)) == key
    for path, value in [(("connections", 0, 2), 0.81), (("connections", 2, 3), True),
                        (("connections", 1, 1), 0), (("connections", 0, 0), -3),
                        (("nodes", 1, 1), -0.3), (("nodes", 1, 3), "sin"),
                        (("nodes", 0, 2), 2.0), (("nodes", 1, 0), 8)]:
        assert learner.network_key(_changed(path, value)) != key, path


def test_a_repeated_network_is_simulated_once_and_gets_the_same_value():
    dles_fakes.CountingEvaluator.calls = 0
    memo = learner.SameControllerMemo(dles_fakes.CountingEvaluator(None, {"connections": []}))
    other = _changed(("connections", 0, 2), -0.8)
    values = [memo.evaluate(b) for b in (BRAIN, other, _changed(("connections", 1, 4), 5), BRAIN)]
    assert dles_fakes.CountingEvaluator.calls == memo.simulated == 2
    assert values[0] == values[2] == values[3] != values[1]


def _job(variant: str):
    c = dles_config(variant=variant, budget={"outer_population": 4, "outer_generations": 2,
                                             "inner_population": 6, "inner_generations": 5})
    outer = _Outer(c, 1)
    outer.start()
    genome = dual_to_dict(next(iter(outer.population.values())))
    return c, {"cfg": c.model_dump(mode="json"), "seed": 1, "generation": 0, "individual": 0,
               "genome": genome, "evaluator": "support.dles_fakes:CountingEvaluator"}


class _PassThrough(learner.SameControllerMemo):
    """The memo switched off: every evaluation simulated."""

    def evaluate(self, brain):
        self.simulated += 1
        return float(self.evaluator.evaluate(brain))


@pytest.mark.parametrize("variant", ["baldwinian", "lamarckian"])
def test_a_job_records_its_whole_budget_unchanged_and_simulates_fewer(variant, monkeypatch):
    c, job = _job(variant)
    dles_fakes.CountingEvaluator.calls = 0
    out = learner.run_job(job)
    calls = dles_fakes.CountingEvaluator.calls
    budget = c.budget.inner_population * c.budget.inner_generations + 1
    assert len(out["records"]) == budget
    assert out["simulated"] == calls
    assert calls < budget  # at least Alg. 1 line 20: a controller the inner loop scored
    monkeypatch.setattr(learner, "SameControllerMemo", _PassThrough)
    dles_fakes.CountingEvaluator.calls = 0
    plain = learner.run_job(job)
    assert dles_fakes.CountingEvaluator.calls == budget == plain["simulated"]
    assert {k: v for k, v in plain.items() if k != "simulated"} == {
        k: v for k, v in out.items() if k != "simulated"}
