"""
HyperNEAT controller of seed 002: a layered network whose weights a CPPN draws on a 2D substrate.

Network (P Sec. III-B): inputs from the body's sensors (2 per sensor organ: distance and beacon)
plus one constant bias input, two hidden layers of 10 signed-sigmoid nodes, one signed-sigmoid
output per actuator (wheels, then joints). Node coordinates are polar (r, theta) as in the original
code's substrates (AREF experiments/common/FixedMorphology.cpp: inputs on r = 1 at the sensor's
bearing, outputs on r = 0.8, hidden nodes on r = 0.5; channel offset pi/12 for a sensor's second
input); our additions: the second hidden layer on r = 0.25 (angles offset by half a step), and the
bias input at (0, 0). Each weight is the CPPN's output for (r_src, theta_src, r_dst, theta_dst),
thresholded and scaled as MultiNEAT does (|w| <= threshold -> no link). Biases are 0
(MultiNEAT m_query_weights_only, as in the original substrates).

May import numpy, ``robots`` and this package.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

Cppn = Callable[[np.ndarray], np.ndarray]  # (N, 4) -> (N, 1)


def _wrap(theta: np.ndarray) -> np.ndarray:
    return (np.asarray(theta, float) + math.pi) % (2 * math.pi) - math.pi


@dataclass(frozen=True)
class Substrate:
    layers: tuple[
        np.ndarray, ...
    ]  # each (n_nodes, 2) polar coordinates; first = inputs, last = outputs

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(layer) for layer in self.layers)


def make_substrate(
    sensor_bearings: Sequence[float],
    actuator_bearings: Sequence[float],
    hidden: Sequence[int] = (10, 10),
) -> Substrate:
    """Substrate for a body with sensors and actuators at the given bearings (rad, body frame)."""
    s = np.asarray(sensor_bearings, float)
    inputs = [(0.0, 0.0)]
    for th in s:
        inputs += [(1.0, float(_wrap(th))), (1.0, float(_wrap(th + math.pi / 12)))]
    layers = [np.array(inputs, float)]
    n_layers = len(hidden)
    for li, n in enumerate(hidden):
        r = 0.5 * (n_layers - li) / n_layers
        th = _wrap(-math.pi + 2 * math.pi * np.arange(n) / n + li * math.pi / n)
        layers.append(np.column_stack([np.full(n, r), th]))
    a = np.asarray(actuator_bearings, float)
    layers.append(
        np.column_stack([np.full(len(a), 0.8), _wrap(a)]) if len(a) else np.zeros((0, 2))
    )
    return Substrate(tuple(layers))


def _ssigmoid(x: np.ndarray) -> np.ndarray:
    return np.tanh(0.5 * x)  # 2 / (1 + exp(-x)) - 1: signed sigmoid


class HyperNeatController:
    """
    Feed-forward network built from a weight CPPN on a substrate.

    ``step`` maps sensor inputs (distance and beacon per sensor, without the bias) to actuator
    commands in [-1, 1].
    """

    def __init__(
        self,
        substrate: Substrate,
        cppn: Cppn,
        link_threshold: float = 0.2,
        max_weight: float = 5.0,
    ):
        self.substrate = substrate
        self.weights: list[np.ndarray] = []
        for src, dst in zip(substrate.layers[:-1], substrate.layers[1:]):
            if len(src) == 0 or len(dst) == 0:
                self.weights.append(np.zeros((len(dst), len(src))))
                continue
            pairs = np.concatenate(
                [np.repeat(dst, len(src), axis=0), np.tile(src, (len(dst), 1))], axis=1
            )
            # CPPN inputs: (source r, source theta, target r, target theta)
            q = np.asarray(cppn(pairs[:, [2, 3, 0, 1]]))[:, 0]
            q = np.clip(np.nan_to_num(q), -1.0, 1.0)
            mag = np.where(
                np.abs(q) > link_threshold,
                (np.abs(q) - link_threshold) / (1 - link_threshold),
                0.0,
            )
            self.weights.append((np.sign(q) * mag * max_weight).reshape(len(dst), len(src)))

    @property
    def n_inputs(self) -> int:
        return self.substrate.shape[0] - 1

    @property
    def n_outputs(self) -> int:
        return self.substrate.shape[-1]

    def step(self, sensors: np.ndarray) -> np.ndarray:
        x = np.concatenate([[1.0], np.asarray(sensors, float)])
        for w in self.weights:
            x = _ssigmoid(w @ x)
        return x
