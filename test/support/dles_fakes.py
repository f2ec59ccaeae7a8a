"""Cheap stand-in for the pybullet evaluator (tests of the DLES loop's bookkeeping)."""

import math


class FakeEvaluator:
    """Fitness = a smooth function of the controller CPPN's weights; bodies never fail."""

    def __init__(self, cfg, body_cppn):
        n = len(body_cppn["connections"])
        self.descriptor = (n % 3, n % 5, n % 2, 1)
        self.reason = "ok"

    def evaluate(self, brain):
        w = sum(c[2] for c in brain["connections"] if c[3])
        return 1.0 / (1.0 + math.exp(-w))

    def close(self):
        pass


class NoActuatorEvaluator(FakeEvaluator):

    def __init__(self, cfg, body_cppn):
        super().__init__(cfg, body_cppn)
        self.descriptor = (0, 2, 0, 1)
        self.reason = "no_actuators"

    def evaluate(self, brain):
        return 0.0


class CountingEvaluator(FakeEvaluator):
    """FakeEvaluator that counts the evaluations it really runs (class-wide, one process)."""

    calls = 0

    def evaluate(self, brain):
        CountingEvaluator.calls += 1
        return super().evaluate(brain)
