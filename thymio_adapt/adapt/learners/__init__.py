"""
Individual learners: what proposes the next memome to try, and how it adapts its step size.

A learner plug-in is one module holding its config section (``learning: {type: <key>}``, a
:class:`~thymio_adapt.config.Section` with a ``Literal`` field ``type`` and the re-evaluation
fields every learner section has) and a factory ``(section, memome_space) -> Learner``, registered
with ``thymio_adapt.config.register("learner", Section, factory)``. Shipped: :mod:`.es` (the
seed's (1+1)-ES) and :mod:`.random_search` (a baseline, and the plug-in test's learner).

ROS-free; may import numpy, :mod:`thymio_adapt.config` and the memome spaces of :mod:`..memome`.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np


class Learner(Protocol):
    #: the step size reported in every fitness record (``sigma``)
    sigma: float

    def reset(self) -> None:
        """Forget what was learned about the step size (a new individual starts)."""

    def mutate(
        self, weights: np.ndarray, genome: np.ndarray, rng: np.random.Generator
    ) -> np.ndarray:
        """
        Return a challenger for the current memome ``weights`` under ``genome``.

        A new array.
        """

    def tell(self, success: bool) -> None:
        """Tell whether the challenger replaced the champion (True) or not."""
