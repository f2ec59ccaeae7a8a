"""
NEAT networks compiled to flat arrays and stepped by numba, with neat-python's exact semantics.

:func:`pack_genome` builds neat-python's own ``FeedForwardNetwork`` or ``RecurrentNetwork`` from a
genome (so node selection, evaluation order and link order are the library's) and flattens its
``node_evals`` into :class:`PackedNetwork` arrays. :func:`activate` (``@njit``) then steps it:

- feed-forward: nodes are evaluated in order, each reading the current values (inputs and nodes
  evaluated before it), as ``FeedForwardNetwork.activate``;
- recurrent: every evaluated node reads the *previous* step's values (inputs are the current ones)
  and all are written together, which is what ``RecurrentNetwork``'s two swapped buffers do
  (nodes it never evaluates stay 0 in both buffers).

``state`` holds the values of every slot (inputs first, then the nodes, pins' order as
neat-python); zero it to reset, like ``RecurrentNetwork.reset``. ``scratch`` is a work buffer of at
least ``n_eval + max_links`` floats (``new_scratch``), so a step allocates nothing.
:class:`NetworkBatch` concatenates many packed networks so a compiled evaluation loop can step any
of them with :func:`activate_in_batch` (views, no copies).

Activation and aggregation functions: all of neat-python's built-ins, by code
(:data:`ACTIVATION_CODES`, :data:`AGGREGATION_CODES`), with the library's clamps.

May import numpy, numba and neat-python.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from neat.nn import FeedForwardNetwork, RecurrentNetwork
from numba import njit

ACTIVATIONS = (
    "sigmoid", "tanh", "sin", "gauss", "relu", "elu", "lelu", "selu", "softplus", "identity",
    "clamped", "inv", "log", "exp", "abs", "hat", "square", "cube",
)  # fmt: skip
AGGREGATIONS = ("sum", "product", "max", "min", "maxabs", "median", "mean")
ACTIVATION_CODES = {name: i for i, name in enumerate(ACTIVATIONS)}
AGGREGATION_CODES = {name: i for i, name in enumerate(AGGREGATIONS)}


@dataclass(frozen=True)
class PackedNetwork:
    """One network as arrays (see module docstring); slot k < n_in is input pin -(k+1)."""

    n_in: int
    n_slots: int
    recurrent: bool
    eval_slot: np.ndarray  # int64[n_eval]: slot written by each evaluated node, in order
    eval_act: np.ndarray  # int64[n_eval]
    eval_agg: np.ndarray  # int64[n_eval]
    eval_bias: np.ndarray  # float64[n_eval]
    eval_resp: np.ndarray  # float64[n_eval]
    link_start: np.ndarray  # int64[n_eval + 1]: node k reads links link_start[k]:link_start[k+1]
    link_src: np.ndarray  # int64[n_links]: source slot
    link_w: np.ndarray  # float64[n_links]
    out_slot: np.ndarray  # int64[n_out]
    slot_keys: tuple  # neat-python node key of every slot

    @property
    def n_eval(self) -> int:
        return len(self.eval_slot)

    def new_state(self) -> np.ndarray:
        return np.zeros(self.n_slots)

    @property
    def max_links(self) -> int:
        return int(np.diff(self.link_start).max()) if self.n_eval else 0

    def new_scratch(self) -> np.ndarray:
        return np.zeros(max(1, self.n_eval + self.max_links))


def _function_names(defs) -> dict:
    return {id(f): name for name, f in defs.functions.items()}


def pack_genome(genome, config, recurrent: bool | None = None) -> PackedNetwork:
    """Pack a genome via neat-python's own network construction (recurrent unless feed_forward)."""
    gc = config.genome_config
    if recurrent is None:
        recurrent = not gc.feed_forward
    net = (
        RecurrentNetwork.create(genome, config)
        if recurrent
        else FeedForwardNetwork.create(genome, config)
    )
    acts = _function_names(gc.activation_defs)
    aggs = _function_names(gc.aggregation_function_defs)

    slots = {k: i for i, k in enumerate(gc.input_keys)}

    def slot(key):
        if key not in slots:
            slots[key] = len(slots)
        return slots[key]

    for k in gc.output_keys:
        slot(k)
    eval_slot, eval_act, eval_agg, bias, resp, start, src, w = [], [], [], [], [], [0], [], []
    for node, act, agg, b, r, links in net.node_evals:
        name = acts.get(id(act))
        if name not in ACTIVATION_CODES:
            raise ValueError(f"activation {name or act!r} of node {node} has no compiled version")
        agg_name = aggs.get(id(agg))
        if agg_name not in AGGREGATION_CODES:
            raise ValueError(
                f"aggregation {agg_name or agg!r} of node {node} has no compiled version"
            )
        eval_slot.append(slot(node))
        eval_act.append(ACTIVATION_CODES[name])
        eval_agg.append(AGGREGATION_CODES[agg_name])
        bias.append(b)
        resp.append(r)
        for i, weight in links:
            src.append(slot(i))
            w.append(weight)
        start.append(len(src))
    return PackedNetwork(
        n_in=len(gc.input_keys),
        n_slots=len(slots),
        recurrent=bool(recurrent),
        eval_slot=np.asarray(eval_slot, np.int64),
        eval_act=np.asarray(eval_act, np.int64),
        eval_agg=np.asarray(eval_agg, np.int64),
        eval_bias=np.asarray(bias, np.float64),
        eval_resp=np.asarray(resp, np.float64),
        link_start=np.asarray(start, np.int64),
        link_src=np.asarray(src, np.int64),
        link_w=np.asarray(w, np.float64),
        out_slot=np.asarray([slots[k] for k in gc.output_keys], np.int64),
        slot_keys=tuple(slots),
    )


@njit(cache=False, inline="always")
def _act(code, z):
    if code == 0:  # sigmoid
        z = max(-60.0, min(60.0, 5.0 * z))
        return 1.0 / (1.0 + math.exp(-z))
    if code == 1:  # tanh
        z = max(-60.0, min(60.0, 2.5 * z))
        return math.tanh(z)
    if code == 2:  # sin
        z = max(-60.0, min(60.0, 5.0 * z))
        return math.sin(z)
    if code == 3:  # gauss
        z = max(-3.4, min(3.4, z))
        return math.exp(-5.0 * z**2)
    if code == 4:  # relu
        return z if z > 0.0 else 0.0
    if code == 5:  # elu
        return z if z > 0.0 else math.exp(z) - 1
    if code == 6:  # lelu
        return z if z > 0.0 else 0.005 * z
    if code == 7:  # selu
        lam = 1.0507009873554804934193349852946
        alpha = 1.6732632423543772848170429916717
        return lam * z if z > 0.0 else lam * alpha * (math.exp(z) - 1)
    if code == 8:  # softplus
        z = max(-60.0, min(60.0, 5.0 * z))
        return 0.2 * math.log(1 + math.exp(z))
    if code == 9:  # identity
        return z
    if code == 10:  # clamped
        return max(-1.0, min(1.0, z))
    if code == 11:  # inv (neat-python returns 0 on ArithmeticError, i.e. z == 0)
        return 0.0 if z == 0.0 else 1.0 / z
    if code == 12:  # log
        return math.log(max(1e-7, z))
    if code == 13:  # exp
        return math.exp(max(-60.0, min(60.0, z)))
    if code == 14:  # abs
        return abs(z)
    if code == 15:  # hat
        return max(0.0, 1 - abs(z))
    if code == 16:  # square
        return z**2
    return z**3  # cube


@njit(cache=False)
def _aggregate(code, values, n):
    if code == 0:  # sum (Python's sum: left to right from 0)
        s = 0.0
        for k in range(n):
            s += values[k]
        return s
    if code == 1:  # product
        p = 1.0
        for k in range(n):
            p *= values[k]
        return p
    if n == 0:
        return 0.0
    if code == 2:  # max
        m = values[0]
        for k in range(1, n):
            if values[k] > m:
                m = values[k]
        return m
    if code == 3:  # min
        m = values[0]
        for k in range(1, n):
            if values[k] < m:
                m = values[k]
        return m
    if code == 4:  # maxabs: first of the largest |x|
        m = values[0]
        for k in range(1, n):
            if abs(values[k]) > abs(m):
                m = values[k]
        return m
    if code == 5:  # median (neat-python's median2)
        if n <= 2:
            s = 0.0
            for k in range(n):
                s += values[k]
            return s / n
        v = np.sort(values[:n])
        if n % 2 == 1:
            return v[n // 2]
        return (v[n // 2 - 1] + v[n // 2]) / 2.0
    s = 0.0  # mean
    for k in range(n):
        s += values[k]
    return s / n


@njit(cache=False)
def activate(
    n_in, recurrent, eval_slot, eval_act, eval_agg, eval_bias, eval_resp, link_start, link_src,
    link_w, out_slot, inputs, state, scratch, outputs,
):  # fmt: skip
    """
    One step: write ``inputs`` into ``state``, update the nodes.

    Copy outputs into ``outputs``.
    """
    for k in range(n_in):
        state[k] = inputs[k]
    n_eval = eval_slot.shape[0]
    products = scratch[n_eval:]
    for k in range(n_eval):
        a, b = link_start[k], link_start[k + 1]
        for j in range(a, b):
            products[j - a] = state[link_src[j]] * link_w[j]
        s = _aggregate(eval_agg[k], products, b - a)
        value = _act(eval_act[k], eval_bias[k] + eval_resp[k] * s)
        if recurrent:
            scratch[k] = value
        else:
            state[eval_slot[k]] = value
    if recurrent:
        for k in range(n_eval):
            state[eval_slot[k]] = scratch[k]
    for j in range(out_slot.shape[0]):
        outputs[j] = state[out_slot[j]]


def activate_packed(net: PackedNetwork, inputs, state, scratch, outputs) -> None:
    """:func:`activate` on a :class:`PackedNetwork` (convenience for Python callers)."""
    activate(
        net.n_in, net.recurrent, net.eval_slot, net.eval_act, net.eval_agg, net.eval_bias,
        net.eval_resp, net.link_start, net.link_src, net.link_w, net.out_slot, inputs, state,
        scratch, outputs,
    )  # fmt: skip


@dataclass(frozen=True)
class NetworkBatch:
    """
    Many packed networks concatenated; network i's arrays are the [off[i]:off[i+1]] slices.

    Slot indices stay local to each network (``link_src`` indexes that network's state row).
    ``state`` for the batch is float64[n_networks, max_slots], ``scratch`` float64[max_scratch].
    """

    n_in: np.ndarray  # int64[n]
    recurrent: np.ndarray  # bool[n]
    eval_off: np.ndarray  # int64[n + 1]
    link_off: np.ndarray  # int64[n + 1]
    out_off: np.ndarray  # int64[n + 1]
    eval_slot: np.ndarray
    eval_act: np.ndarray
    eval_agg: np.ndarray
    eval_bias: np.ndarray
    eval_resp: np.ndarray
    link_start: np.ndarray  # int64[total_eval + n]: per network n_eval + 1 local offsets
    link_src: np.ndarray
    link_w: np.ndarray
    out_slot: np.ndarray
    max_slots: int
    max_scratch: int

    @classmethod
    def pack(cls, nets) -> NetworkBatch:
        nets = list(nets)

        def offsets(sizes):
            return np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)

        cat = lambda name, dtype: (  # noqa: E731
            np.concatenate([getattr(n, name) for n in nets]).astype(dtype)
            if nets
            else np.zeros(0, dtype)
        )
        return cls(
            n_in=np.asarray([n.n_in for n in nets], np.int64),
            recurrent=np.asarray([n.recurrent for n in nets], np.bool_),
            eval_off=offsets([n.n_eval for n in nets]),
            link_off=offsets([len(n.link_w) for n in nets]),
            out_off=offsets([len(n.out_slot) for n in nets]),
            eval_slot=cat("eval_slot", np.int64),
            eval_act=cat("eval_act", np.int64),
            eval_agg=cat("eval_agg", np.int64),
            eval_bias=cat("eval_bias", np.float64),
            eval_resp=cat("eval_resp", np.float64),
            link_start=cat("link_start", np.int64),
            link_src=cat("link_src", np.int64),
            link_w=cat("link_w", np.float64),
            out_slot=cat("out_slot", np.int64),
            max_slots=max((n.n_slots for n in nets), default=0),
            max_scratch=max((n.n_eval + n.max_links for n in nets), default=0),
        )

    def arrays(self) -> tuple:
        """Return the arrays :func:`activate_in_batch` takes, in its argument order."""
        return (
            self.n_in, self.recurrent, self.eval_off, self.link_off, self.out_off, self.eval_slot,
            self.eval_act, self.eval_agg, self.eval_bias, self.eval_resp, self.link_start,
            self.link_src, self.link_w, self.out_slot,
        )  # fmt: skip

    def new_state(self) -> np.ndarray:
        return np.zeros((len(self.n_in), max(1, self.max_slots)))

    def new_scratch(self) -> np.ndarray:
        return np.zeros(max(1, self.max_scratch))


@njit(cache=False)
def activate_in_batch(
    n_in, recurrent, eval_off, link_off, out_off, eval_slot, eval_act, eval_agg, eval_bias,
    eval_resp, link_start, link_src, link_w, out_slot, i, inputs, state_row, scratch, outputs,
):  # fmt: skip
    """Step network ``i`` of a :class:`NetworkBatch` (``state_row`` = that network's state row)."""
    e0, e1 = eval_off[i], eval_off[i + 1]
    l0, l1 = link_off[i], link_off[i + 1]
    o0, o1 = out_off[i], out_off[i + 1]
    s0 = e0 + i  # each network stores n_eval + 1 link offsets
    activate(
        n_in[i], recurrent[i], eval_slot[e0:e1], eval_act[e0:e1], eval_agg[e0:e1],
        eval_bias[e0:e1], eval_resp[e0:e1], link_start[s0:s0 + (e1 - e0) + 1], link_src[l0:l1],
        link_w[l0:l1], out_slot[o0:o1], inputs, state_row, scratch, outputs,
    )  # fmt: skip
