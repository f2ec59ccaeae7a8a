"""
Vectorised evaluation of a feed-forward CPPN over many query points at once.

A CPPN is given as plain data (node genes and enabled connections, neat-python's key convention:
inputs -1..-n, outputs 0..m-1) so this module needs numpy only. Activation functions are the ones
of the seed's CPPN library (nn2 ``cppn.hpp``, ``AfCppn``: sine, signed sigmoid, gaussian, clamped
linear); their scalar forms are registered with neat-python by the seed-002 genome.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Iterable, Mapping

import numpy as np


def _sine(x):
    return np.sin(x)


def _ssigmoid(x):
    # nn2 AfCppn sigmoid: ((1 / (1 + exp(-p))) - 0.5) * 2  ==  tanh(p / 2)
    return np.tanh(0.5 * x)


def _gaussian(x):
    return np.exp(-np.square(x))


def _linear(x):
    # nn2 AfCppn linear: min(max(p, -3), 3) / 3
    return np.clip(x, -3.0, 3.0) / 3.0


CPPN_ACTIVATIONS: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "nn2_sine": _sine,
    "nn2_sigmoid": _ssigmoid,
    "nn2_gaussian": _gaussian,
    "nn2_linear": _linear,
}


@dataclass(frozen=True)
class _Node:
    key: int
    bias: float
    response: float
    act: Callable[[np.ndarray], np.ndarray]
    inputs: tuple[tuple[int, float], ...]


class CompiledCppn:
    """
    Feed-forward network evaluated on an (N, num_inputs) array; returns (N, num_outputs).

    Nodes that cannot reach an output are dropped; an output with no incoming path gives
    act(bias). Recurrent connections (not produced with ``feed_forward = True``) are ignored.
    """

    def __init__(
        self,
        num_inputs: int,
        num_outputs: int,
        nodes: Mapping[int, tuple[float, float, str]],
        connections: Iterable[tuple[int, int, float]],
    ):
        self.num_inputs = num_inputs
        self.num_outputs = num_outputs
        conns = [(i, o, w) for i, o, w in connections]
        incoming: dict[int, list[tuple[int, float]]] = {}
        for i, o, w in conns:
            incoming.setdefault(o, []).append((i, w))
        # nodes required for the outputs (reverse reachability)
        required = set(range(num_outputs))
        frontier = list(required)
        while frontier:
            n = frontier.pop()
            for i, _ in incoming.get(n, ()):
                if i >= 0 and i not in required and i in nodes:
                    required.add(i)
                    frontier.append(i)
        # topological order over required nodes (Kahn); cycles are broken by ignoring back edges
        order: list[int] = []
        done = set(range(-num_inputs, 0))
        pending = sorted(required)
        while pending:
            progressed = False
            rest = []
            for n in pending:
                srcs = [i for i, _ in incoming.get(n, ()) if i < 0 or i in required]
                if all(s in done for s in srcs):
                    order.append(n)
                    done.add(n)
                    progressed = True
                else:
                    rest.append(n)
            if not progressed:  # a cycle: evaluate the smallest key with what is known
                n = rest.pop(0)
                order.append(n)
                done.add(n)
            pending = rest
        self._nodes = []
        for n in order:
            bias, response, act = nodes[n]
            if act not in CPPN_ACTIVATIONS:
                raise ValueError(
                    f"unknown CPPN activation {act!r}; allowed: {', '.join(CPPN_ACTIVATIONS)}"
                )
            ins = tuple(
                (i, w)
                for i, w in incoming.get(n, ())
                if (i < 0 or i in required) and i >= -num_inputs
            )
            self._nodes.append(_Node(n, float(bias), float(response), CPPN_ACTIVATIONS[act], ins))
        self._position = {n.key: k for k, n in enumerate(self._nodes)}

    @classmethod
    def from_genome(cls, genome, num_inputs: int, num_outputs: int) -> "CompiledCppn":
        """Build from any object with neat-python's ``nodes`` / ``connections`` gene dicts."""
        nodes = {k: (g.bias, g.response, g.activation) for k, g in genome.nodes.items()}
        conns = [(k[0], k[1], c.weight) for k, c in genome.connections.items() if c.enabled]
        return cls(num_inputs, num_outputs, nodes, conns)

    @classmethod
    def from_dict(cls, d: Mapping, num_inputs: int, num_outputs: int) -> "CompiledCppn":
        """
        Build from the plain genome dict of the seed-002 genome's ``cppn_to_dict``.

        ``nodes`` [[key, bias, response, activation, aggregation]], ``connections`` [[in, out,
        weight, enabled, innovation]].
        """
        nodes = {int(n[0]): (float(n[1]), float(n[2]), str(n[3])) for n in d["nodes"]}
        conns = [(int(c[0]), int(c[1]), float(c[2])) for c in d["connections"] if c[3]]
        return cls(num_inputs, num_outputs, nodes, conns)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != self.num_inputs:
            raise ValueError(f"CPPN expects (N, {self.num_inputs}) inputs, got {x.shape}")
        values: dict[int, np.ndarray] = {-(i + 1): x[:, i] for i in range(self.num_inputs)}
        zero = np.zeros(x.shape[0])
        for node in self._nodes:
            s = zero
            for i, w in node.inputs:
                v = values.get(i)
                if v is not None:
                    s = s + w * v
            values[node.key] = node.act(node.bias + node.response * s)
        out = (
            np.stack([values[o] for o in range(self.num_outputs)], axis=1)
            if self.num_outputs
            else np.zeros((x.shape[0], 0))
        )
        return np.nan_to_num(out, nan=0.0, posinf=0.0, neginf=0.0)  # original: NaN outputs -> 0
