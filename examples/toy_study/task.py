"""The toy task and its run: seeded random search towards a fixed target."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from thymio_adapt.adapt.learners.random_search import RandomSearch, RandomSearchConfig
from thymio_adapt.config import ConfigError

#: the experiment keys of a toy config, with their allowed ranges
LIMITS = {"dimensions": (1, 100), "evaluations": (1, 100_000), "repetitions": (1, 1000)}


@dataclass(frozen=True)
class ToyExperiment:
    """One toy variant: its name, seed, size and budget."""

    name: str
    seed: int
    dimensions: int
    evaluations: int
    repetitions: int

    @classmethod
    def from_dict(cls, data: dict) -> "ToyExperiment":
        toy = data.get("toy")
        if not isinstance(toy, dict):
            raise ConfigError("toy: must be a mapping of dimensions, evaluations, repetitions")
        unknown = set(toy) - set(LIMITS)
        if unknown:
            raise ConfigError(f"toy.{sorted(unknown)[0]}: unknown field; fields: {sorted(LIMITS)}")
        values = {}
        for key, (lo, hi) in LIMITS.items():
            v = toy.get(key, lo if key != "evaluations" else 50)
            if not isinstance(v, int) or isinstance(v, bool) or not lo <= v <= hi:
                raise ConfigError(f"toy.{key}: must be an integer in [{lo}, {hi}], got {v!r}")
            values[key] = v
        seed = data.get("seed", 0)
        if not isinstance(seed, int) or seed < 0:
            raise ConfigError(f"seed: must be a non-negative integer, got {seed!r}")
        return cls(name=str(data.get("name", "toy")), seed=seed, **values)

    def to_dict(self) -> dict:
        return {"name": self.name, "seed": self.seed, "toy": {
            "dimensions": self.dimensions, "evaluations": self.evaluations,
            "repetitions": self.repetitions}}


class _Box:
    """The memome space of the task: weights in [-1, 1], all used."""

    def __init__(self, n: int):
        self.n = n

    def random(self, rng: np.random.Generator) -> np.ndarray:
        return rng.uniform(-1.0, 1.0, self.n)

    def used(self, genome) -> np.ndarray:
        return np.ones(self.n, dtype=bool)


def fitness(weights: np.ndarray) -> float:
    """Return ``1 - mean squared distance`` to the target (0.5 in every dimension)."""
    return float(1.0 - np.mean((weights - 0.5) ** 2))


def run(exp: ToyExperiment, seed: int) -> list[dict]:
    """Return one record per evaluation: the evaluation, the challenger's and the best fitness."""
    rng = np.random.default_rng(seed)
    space = _Box(exp.dimensions)
    learner = RandomSearch(RandomSearchConfig(), space)
    best = space.random(rng)
    best_f = fitness(best)
    records = []
    for k in range(exp.evaluations):
        challenger = learner.mutate(best, np.ones(exp.dimensions), rng)
        f = fitness(challenger)
        better = f > best_f
        learner.tell(better)
        if better:
            best, best_f = challenger, f
        records.append({"evaluation": k, "fitness": f, "best": best_f})
    return records
