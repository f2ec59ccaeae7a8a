"""
What a new individual's memome starts from when evolution replaces the old one.

- ``none`` (seed 000): a fresh random memome -- learned weights die with the individual;
- ``baldwinian``: the memome the parent was born with -- learning shaped which genome was
  selected, but its results are not passed on;
- ``lamarckian``: the parent's learned (current) memome is passed on.

:data:`INHERITANCE` maps ``evolution.inheritance`` to the rule. May import numpy only.
"""

from __future__ import annotations

import numpy as np


class NoInheritance:

    def memome(self, parent, space, rng: np.random.Generator) -> np.ndarray:
        return space.random(rng)


class Baldwinian:

    def memome(self, parent, space, rng: np.random.Generator) -> np.ndarray:
        return np.array(parent.inherited, dtype=float)


class Lamarckian:

    def memome(self, parent, space, rng: np.random.Generator) -> np.ndarray:
        return np.array(parent.weights, dtype=float)


INHERITANCE = {"none": NoInheritance, "baldwinian": Baldwinian, "lamarckian": Lamarckian}
