"""
HyperNEAT controller of seed 002: a network whose weights a CPPN draws on a 2D substrate.

Substrate (P Sec. III-B): inputs from the body's sensors (2 per sensor organ: distance and beacon)
plus one constant bias input, two hidden layers of 10 signed-sigmoid nodes, one signed-sigmoid
output per actuator (wheels, then joints). Node coordinates are polar (r, theta) as in the original
code's substrates (AREF experiments/common/FixedMorphology.cpp:26-48: inputs on r = 1 at the
sensor's bearing, outputs on r = 0.8, hidden nodes on r = 0.5; channel offset pi/12 for a sensor's
second input); our additions: the second hidden layer on r = 0.25 (angles offset by half a step),
and the bias input at (0, 0). Each weight is the CPPN's output for (r_src, theta_src, r_dst,
theta_dst), clipped to [-1, 1], times ``max_weight``; biases are 0 (m_query_weights_only).
MultiNEAT as AREF uses it (ci-group/MultiNEAT a727ce8 src/Genome.cpp:1196-1209) keeps every
queried link and applies no link threshold: ``link_threshold`` 0 is that rule, a positive value
drops |q| <= threshold and rescales the rest (the usual HyperNEAT expression threshold).

Networks (``network``), citing AREF at 305d7c25 (the last commit with the DLES experiment,
experiments/morphneuro) and ci-group/MultiNEAT a727ce8:

- ``multineat`` (the original): MultiNEAT keeps no layers, only hidden coordinates, so all hidden
  nodes form one pool. Links are those of the DLES experiment's recurrent substrate (#isRNN 1,
  morphneuro/parameters.csv:29; CPPNIndividual.cpp:195-203): input->hidden, hidden->hidden
  including self-loops, hidden->output, output->hidden; no input->output, output->output or
  output self-loops (the query rule: Genome.cpp:1002-1050). One control step is NNControl::update
  (experiments/common/NNControl.cpp:5-23): Flush() (zero every node: NeuralNetwork.cpp:575-582),
  set the inputs, then two synchronous ActivateUseInternalBias() passes (#UseInternalBias 1,
  parameters.csv:55; biases are 0): each node takes the signed sigmoid of the weighted sum of
  all nodes' previous activations (NeuralNetwork.cpp:409-440; af_sigmoid_signed with slope 1 =
  tanh(x / 2), NeuralNetwork.cpp:55-64 and Genome.cpp:880-922).
  Because of the flush the network is memoryless, and after two passes the commands are
  ssig(W_ho ssig(W_ih x)): the hidden->hidden and output->hidden links never reach an output.
  In the original, legs move under constant commands because joints follow an oscillator whose
  frequency the command sets (jointControllerType 2, parameters.csv:105; Morphology.cpp:41-48,
  misc/utilities.cpp:57-69), which is the simulator's job, not the network's.
- ``recurrent`` (OURS): the same links and two passes per control step, without the flush, so
  node activations carry over between control steps (a discrete-time recurrent network that can
  oscillate with constant inputs); ``reset()`` zeroes them and runs at construction, so a new
  controller starts every evaluation from rest.
- ``layered``: consecutive layers only (input -> hidden 1 -> hidden 2 -> output), one pass per
  step, memoryless.

May import numpy, ``robots`` and this package.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

Cppn = Callable[[np.ndarray], np.ndarray]  # (N, 4) -> (N, 1)
NETWORKS: tuple[str, ...] = ("multineat", "recurrent", "layered")
PASSES_PER_STEP = 2  # NNControl.cpp:12-20: two Activate() calls per control step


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

    @property
    def hidden(self) -> np.ndarray:
        """Coordinates of every hidden node, layer after layer (MultiNEAT's m_hidden_coords)."""
        mid = self.layers[1:-1]
        return np.concatenate(mid) if mid else np.zeros((0, 2))


@dataclass(frozen=True)
class Links:
    """
    Which link kinds the pooled networks query (MultiNEAT Substrate m_allow_* flags).

    The defaults are AREF's recurrent DLES substrate (morphneuro/CPPNIndividual.cpp:195-203);
    input->output, output->output and output self-loops are off there and not offered.
    """

    hidden_hidden: bool = True  # m_allow_hidden_hidden_links (i != j)
    looped_hidden: bool = True  # m_allow_looped_hidden_links (i == j)
    output_hidden: bool = True  # m_allow_output_hidden_links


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


def _query(
    cppn: Cppn, src: np.ndarray, dst: np.ndarray, threshold: float, max_weight: float
) -> np.ndarray:
    """Weights (len(dst), len(src)) the CPPN draws for every src -> dst pair."""
    if len(src) == 0 or len(dst) == 0:
        return np.zeros((len(dst), len(src)))
    pairs = np.concatenate([np.repeat(dst, len(src), axis=0), np.tile(src, (len(dst), 1))], axis=1)
    # CPPN inputs: (source r, source theta, target r, target theta)
    q = np.asarray(cppn(pairs[:, [2, 3, 0, 1]]))[:, 0]
    q = np.clip(np.nan_to_num(q), -1.0, 1.0)
    mag = np.where(np.abs(q) > threshold, (np.abs(q) - threshold) / (1 - threshold), 0.0)
    return (np.sign(q) * mag * max_weight).reshape(len(dst), len(src))


class HyperNeatController:
    """
    Network built from a weight CPPN on a substrate (``network``: see the module docstring).

    ``step`` maps sensor inputs (distance and beacon per sensor, without the bias) to actuator
    commands in [-1, 1]; ``reset`` returns a ``recurrent`` network to rest.
    """

    def __init__(
        self,
        substrate: Substrate,
        cppn: Cppn,
        link_threshold: float = 0.0,
        max_weight: float = 5.0,
        network: str = "multineat",
        links: Links = Links(),
    ):
        if network not in NETWORKS:
            raise ValueError(f"unknown network {network!r}; allowed: {', '.join(NETWORKS)}")
        self.substrate = substrate
        self.network = network
        self.links = links
        self.weights: list[np.ndarray] = []
        args = (link_threshold, max_weight)
        if network == "layered":
            for src, dst in zip(substrate.layers[:-1], substrate.layers[1:]):
                self.weights.append(_query(cppn, src, dst, *args))
            return
        inp, hid, out = substrate.layers[0], substrate.hidden, substrate.layers[-1]
        self.w_in = _query(cppn, inp, hid, *args)  # input -> hidden
        self.w_out = _query(cppn, hid, out, *args)  # hidden -> output
        w_hh = _query(cppn, hid, hid, *args)
        diag = np.eye(len(hid), dtype=bool)
        if not links.hidden_hidden:
            w_hh[~diag] = 0.0
        if not links.looped_hidden:
            w_hh[diag] = 0.0
        self.w_hh = w_hh  # hidden -> hidden (self-loops on the diagonal)
        w_oh = _query(cppn, out, hid, *args)
        self.w_oh = w_oh if links.output_hidden else np.zeros_like(w_oh)  # output -> hidden
        self.reset()

    @property
    def n_inputs(self) -> int:
        return self.substrate.shape[0] - 1

    @property
    def n_outputs(self) -> int:
        return self.substrate.shape[-1]

    @property
    def memoryless(self) -> bool:
        """Say whether ``step`` is a pure function of its sensors (no state between steps)."""
        return self.network != "recurrent"

    def reset(self) -> None:
        """Zero every node's activation (MultiNEAT Flush), as at the start of an evaluation."""
        if self.network != "layered":
            self._h = np.zeros(len(self.w_hh))
            self._o = np.zeros(len(self.w_out))

    def step(self, sensors: np.ndarray) -> np.ndarray:
        x = np.concatenate([[1.0], np.asarray(sensors, float)])
        if self.network == "layered":
            for w in self.weights:
                x = _ssigmoid(w @ x)
            return x
        if self.network == "multineat":
            self.reset()
        drive = self.w_in @ x
        h, o = self._h, self._o
        for _ in range(PASSES_PER_STEP):  # synchronous: every node reads the previous pass
            h, o = _ssigmoid(drive + self.w_hh @ h + self.w_oh @ o), _ssigmoid(self.w_out @ h)
        self._h, self._o = h, o
        return o.copy()
