"""
NEAT networks as the seed's NEAT4J runs them, compiled to flat arrays and stepped by numba.

The original (``ci-group/ECAL_SocialLearning``, ``JBotEvolver/src/evolutionaryrobotics/evolution/
neat/core/NEATNeuralNet.java``) computes each output by a recursion over its sources
(``neuronOutput``, lines 76-105), outputs in order, a source's links in genome order:

- a link from an input pin gives the current input;
- a self-link gives the node's own last value; a link from a node of smaller *depth* gives that
  node's last value (its latest evaluation, in this step or the previous one);
- any other link is evaluated recursively, in this step: a chain of hidden nodes is computed in
  one step (neat-python's ``RecurrentNetwork`` delays by one step per node instead).

Depths are numbered by a depth-first walk from the outputs in order, a node keeping the first
depth it is given (``assignNeuronDepth``, lines 149-168; inputs count as deepest). A node with no
enabled incoming link outputs -1 (``NEATNeuron.activate``, lines 77-80: "acting as a bias
neuron"). Values start at 0 (a new network per evaluation, ``NEATNeuralNetwork.reset``).

The recursion memoises nothing: a node feeding two others is evaluated twice, and a recurrent read
between the two can see either value. :func:`pack_genome` runs the recursion once on the genome
and records it as a straight program of evaluations, each reading slots fixed at packing time
(inputs, earlier evaluations of this step, values kept from the previous step); an evaluation
whose node and read slots equal an earlier one's is that one (same operations on the same
numbers), so a feed-forward network evaluates each node once. :func:`activate` (``@njit``) runs
the program, then copies each node's latest value into its kept slot for the next step.
:class:`ReferenceNetwork` is the original's recursion transcribed line for line, for tests.

The neurons of the seed: an output (activation ``neat4j_sigmoid``) gives 1/(1+exp(sf·(Σ - b)))
with Σ the weighted sum of its inputs in link order, b the gene's ``bias`` and sf its
``response`` (the sigmoid factor; ``NEATNeuron.activate`` lines 81-90, ``SigmoidFunction.activate``
line 29); a hidden node (``neat4j_tanh``) gives tanh(Σ - b), exactly ±1 beyond |Σ - b| > 20, and
ignores sf (``NEATNeuralNet.createActivationFunction`` lines 183-194, ``TanhFunction.activate``
lines 17-24; the original's ``FastMath.expQuick`` approximates exp, here exp). Every other
activation and aggregation of neat-python, by code (:data:`ACTIVATION_CODES`,
:data:`AGGREGATION_CODES`), is neat-python's node f(bias + response·agg(inputs)) with the library's
clamps, stepped in the same order.

``state`` holds the slot values (inputs first); zero it to reset. ``scratch`` holds the link
products of one node (``new_scratch``), so a step allocates nothing. :class:`NetworkBatch`
concatenates many packed networks so a compiled loop can step any of them with
:func:`activate_in_batch` (views, no copies).

May import numpy, numba and neat-python.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

ACTIVATIONS = (
    "sigmoid", "tanh", "sin", "gauss", "relu", "elu", "lelu", "selu", "softplus", "identity",
    "clamped", "inv", "log", "exp", "abs", "hat", "square", "cube", "neat4j_sigmoid",
    "neat4j_tanh",
)  # fmt: skip
AGGREGATIONS = ("sum", "product", "max", "min", "maxabs", "median", "mean")
ACTIVATION_CODES = {name: i for i, name in enumerate(ACTIVATIONS)}
AGGREGATION_CODES = {name: i for i, name in enumerate(AGGREGATIONS)}
#: the code of the seed's neuron 1/(1+exp(sf·(Σ - b)))
NEAT4J_SIGMOID = ACTIVATION_CODES["neat4j_sigmoid"]
#: the code of the seed's hidden neuron tanh(Σ - b), clamped to ±1 beyond |Σ - b| > 20
NEAT4J_TANH = ACTIVATION_CODES["neat4j_tanh"]
#: the seed's two neurons (outputs and hidden nodes)
NEAT4J_CODES = (NEAT4J_SIGMOID, NEAT4J_TANH)
#: the clamp of NEAT4J's tanh (TanhFunction.java:18-21)
TANH_CLAMP = 20.0
#: recursive calls a packing may make (the original's recursion is exponential in the worst case)
MAX_CALLS = 1_000_000


@dataclass(frozen=True)
class PackedNetwork:
    """One network as a program (see module docstring); slot k < n_in is input pin -(k+1)."""

    n_in: int
    n_slots: int
    eval_slot: np.ndarray  # int64[n_eval]: slot each evaluation writes, in execution order
    eval_act: np.ndarray  # int64[n_eval]
    eval_agg: np.ndarray  # int64[n_eval]
    eval_bias: np.ndarray  # float64[n_eval]
    eval_resp: np.ndarray  # float64[n_eval]
    link_start: np.ndarray  # int64[n_eval + 1]: evaluation k reads links link_start[k]:[k+1]
    link_src: np.ndarray  # int64[n_links]: slot read
    link_w: np.ndarray  # float64[n_links]
    out_slot: np.ndarray  # int64[n_out]: the evaluation each output returns
    commit_src: np.ndarray  # int64[n_commit]: a node's latest evaluation this step ...
    commit_dst: np.ndarray  # int64[n_commit]: ... copied into its slot read next step
    eval_keys: tuple  # neat-python node key of every evaluation

    @property
    def n_eval(self) -> int:
        return len(self.eval_slot)

    def new_state(self) -> np.ndarray:
        return np.zeros(self.n_slots)

    @property
    def max_links(self) -> int:
        return int(np.diff(self.link_start).max()) if self.n_eval else 0

    def new_scratch(self) -> np.ndarray:
        return np.zeros(max(1, self.max_links))


def _function_names(defs) -> dict:
    return {id(f): name for name, f in defs.functions.items()}


def node_codes(node, gc, acts=None, aggs=None) -> tuple[int, int]:
    """
    Return the (activation, aggregation) codes of a node gene.

    The library's function for each name (its error for an unknown one), then that function's
    name; ValueError for a function with no compiled version.
    """
    acts = _function_names(gc.activation_defs) if acts is None else acts
    aggs = _function_names(gc.aggregation_function_defs) if aggs is None else aggs
    codes = []
    for name, defs, known, table, what in (
        (node.activation, gc.activation_defs, acts, ACTIVATION_CODES, "activation"),
        (node.aggregation, gc.aggregation_function_defs, aggs, AGGREGATION_CODES, "aggregation"),
    ):
        f = defs.get(name)
        if known.get(id(f)) not in table:
            raise ValueError(f"{what} {name!r} of node {node.key} has no compiled version")
        codes.append(table[known[id(f)]])
    return codes[0], codes[1]


def depths(output_keys, sources: dict, is_pin, nodes) -> dict:
    """
    Return the node depths of ``NEATNeuralNet.assignNeuronDepth`` (NEATNeuralNet.java:149-168).

    A depth-first walk from the outputs in order through the sources in link order; a node keeps
    the first depth it is given (its caller's + 1), pins are not numbered (they count as
    deepest). A source that is neither a pin nor a node gene raises KeyError.
    """
    depth: dict = {}

    def walk(keys, d):
        for k in keys:
            if is_pin(k):
                continue
            if k not in nodes:
                raise KeyError(k)
            if k not in depth:
                depth[k] = d
                walk([s for s, _ in sources.get(k, ())], d + 1)

    walk(output_keys, 0)
    return depth


def pack_genome(genome, config) -> PackedNetwork:
    """
    Pack a genome as the program of the original's recursion (module docstring).

    ``NEATNeuralNet.neuronOutput`` (NEATNeuralNet.java:76-105) run once on the structure: every
    read it makes is resolved to a slot (an input, an earlier evaluation of the step, or a node's
    value kept from the previous step), and an evaluation equal to an earlier one (the same node
    reading the same slots) is that one.
    """
    gc = config.genome_config
    n_in = len(gc.input_keys)
    pins = {k: j for j, k in enumerate(gc.input_keys)}
    sources: dict = {}
    for (i, o), cg in genome.connections.items():  # NEATNeuralNet.createLinks: enabled, in order
        if cg.enabled:
            sources.setdefault(o, []).append((i, cg.weight))
    nodes = genome.nodes
    depth = depths(gc.output_keys, sources, pins.__contains__, nodes)
    evals: list = []  # (node key, reads); a read is ("i", pin) | ("e", evaluation) | ("p", key)
    memo: dict = {}
    latest: dict = {}  # node key -> its latest evaluation in this step
    kept: set = set()  # nodes whose previous-step value is read
    calls = [0]

    def last(k):  # NEATNeuron.lastActivation
        if k in latest:
            return ("e", latest[k])
        kept.add(k)
        return ("p", k)

    def output(k):  # NEATNeuralNet.neuronOutput
        if k in pins:
            return ("i", pins[k])
        calls[0] += 1
        if calls[0] > MAX_CALLS:
            raise RuntimeError(f"the network's recursion exceeds {MAX_CALLS} evaluations")
        reads = []
        for s, _ in sources.get(k, ()):
            if s == k:  # self recurrent
                reads.append(last(k))
            elif s not in pins and depth[k] > depth[s]:  # recurrent
                reads.append(last(s))
            else:
                reads.append(output(s))
        sig = (k, tuple(reads))
        e = memo.get(sig)
        if e is None:
            e = memo[sig] = len(evals)
            evals.append((k, reads))
        latest[k] = e
        return ("e", e)

    outs = [output(k) for k in gc.output_keys]
    n_eval = len(evals)
    kept_slot = {}
    for k in nodes:  # kept slots after the evaluations, in the genome's node order
        if k in kept:
            kept_slot[k] = n_in + n_eval + len(kept_slot)

    def slot(read):
        kind, v = read
        return v if kind == "i" else n_in + v if kind == "e" else kept_slot[v]

    acts = _function_names(gc.activation_defs)
    aggs = _function_names(gc.aggregation_function_defs)
    act, agg, bias, resp, start, src, w = [], [], [], [], [0], [], []
    for k, reads in evals:
        node = nodes[k]
        a, g = node_codes(node, gc, acts, aggs)
        act.append(a)
        agg.append(g)
        bias.append(node.bias)
        resp.append(node.response)
        for (_, weight), read in zip(sources.get(k, ()), reads):
            src.append(slot(read))
            w.append(weight)
        start.append(len(src))
    commits = [(n_in + latest[k], s) for k, s in kept_slot.items() if k in latest]
    i64 = np.int64
    return PackedNetwork(
        n_in=n_in,
        n_slots=n_in + n_eval + len(kept_slot),
        eval_slot=np.arange(n_in, n_in + n_eval, dtype=i64),
        eval_act=np.asarray(act, i64),
        eval_agg=np.asarray(agg, i64),
        eval_bias=np.asarray(bias, np.float64),
        eval_resp=np.asarray(resp, np.float64),
        link_start=np.asarray(start, i64),
        link_src=np.asarray(src, i64),
        link_w=np.asarray(w, np.float64),
        out_slot=np.asarray([slot(r) for r in outs], i64),
        commit_src=np.asarray([c for c, _ in commits], i64),
        commit_dst=np.asarray([d for _, d in commits], i64),
        eval_keys=tuple(k for k, _ in evals),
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
    return math.pow(z, 3.0)  # cube: C pow, as Python's float ** int (z*z*z rounds twice)


@njit(cache=False, inline="always")
def neat4j_sigmoid(s, bias, sf):
    """
    Return the seed's neuron on the weighted sum ``s``: 1/(1+exp(sf·(s - bias))).

    NEATNeuron.activate (NEATNeuron.java:89-90: ``neuronIp += -1 * bias``) and
    SigmoidFunction.activate (SigmoidFunction.java:29); unclamped, as Java (exp overflows to inf,
    giving 0).
    """
    return 1.0 / (1.0 + math.exp(sf * (s - bias)))


@njit(cache=False, inline="always")
def neat4j_tanh(s, bias):
    """
    Return the seed's hidden neuron on the weighted sum ``s``: tanh(s - bias), ±1 beyond ±20.

    NEATNeuron.activate (``neuronIp += -1 * bias``) and TanhFunction.activate
    (TanhFunction.java:17-24: (1 - e^(-2x)) / (1 + e^(-2x)), -1 below -20, 1 above 20).
    """
    x = s - bias
    if x < -TANH_CLAMP:
        return -1.0
    if x > TANH_CLAMP:
        return 1.0
    e = math.exp(-2.0 * x)
    return (1.0 - e) / (1.0 + e)


@njit(cache=False, inline="always")
def neat4j_node(code, s, bias, sf):
    """Return one of the seed's two neurons (``code`` in :data:`NEAT4J_CODES`) on ``s``."""
    if code == NEAT4J_TANH:
        return neat4j_tanh(s, bias)
    return neat4j_sigmoid(s, bias, sf)


@njit(cache=False, inline="always")
def node_value(code, s, bias, resp):
    """Return a node's value from its aggregated input ``s`` (NEAT4J's or neat-python's node)."""
    if code == NEAT4J_SIGMOID:
        return neat4j_sigmoid(s, bias, resp)
    if code == NEAT4J_TANH:
        return neat4j_tanh(s, bias)
    return _act(code, bias + resp * s)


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
    n_in, eval_slot, eval_act, eval_agg, eval_bias, eval_resp, link_start, link_src, link_w,
    out_slot, commit_src, commit_dst, inputs, state, scratch, outputs,
):  # fmt: skip
    """
    One step: write ``inputs`` into ``state``, run the evaluations, keep the latest values.

    Copy the outputs into ``outputs``. An evaluation without links gives -1 (NEATNeuron.java:77).
    """
    for k in range(n_in):
        state[k] = inputs[k]
    for k in range(eval_slot.shape[0]):
        a, b = link_start[k], link_start[k + 1]
        if a == b:
            value = -1.0
        else:
            for j in range(a, b):
                scratch[j - a] = state[link_src[j]] * link_w[j]
            s = _aggregate(eval_agg[k], scratch, b - a)
            value = node_value(eval_act[k], s, eval_bias[k], eval_resp[k])
        state[eval_slot[k]] = value
    for j in range(out_slot.shape[0]):
        outputs[j] = state[out_slot[j]]
    for j in range(commit_src.shape[0]):
        state[commit_dst[j]] = state[commit_src[j]]


def activate_packed(net: PackedNetwork, inputs, state, scratch, outputs) -> None:
    """:func:`activate` on a :class:`PackedNetwork` (convenience for Python callers)."""
    activate(
        net.n_in, net.eval_slot, net.eval_act, net.eval_agg, net.eval_bias, net.eval_resp,
        net.link_start, net.link_src, net.link_w, net.out_slot, net.commit_src, net.commit_dst,
        inputs, state, scratch, outputs,
    )  # fmt: skip


@dataclass(frozen=True)
class NetworkBatch:
    """
    Many packed networks concatenated; network i's arrays are the [off[i]:off[i+1]] slices.

    Slot indices stay local to each network (``link_src`` indexes that network's state row).
    ``state`` for the batch is float64[n_networks, max_slots], ``scratch`` float64[max_scratch].
    """

    n_in: np.ndarray  # int64[n]
    eval_off: np.ndarray  # int64[n + 1]
    link_off: np.ndarray  # int64[n + 1]
    out_off: np.ndarray  # int64[n + 1]
    commit_off: np.ndarray  # int64[n + 1]
    eval_slot: np.ndarray
    eval_act: np.ndarray
    eval_agg: np.ndarray
    eval_bias: np.ndarray
    eval_resp: np.ndarray
    link_start: np.ndarray  # int64[total_eval + n]: per network n_eval + 1 local offsets
    link_src: np.ndarray
    link_w: np.ndarray
    out_slot: np.ndarray
    commit_src: np.ndarray
    commit_dst: np.ndarray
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
            eval_off=offsets([n.n_eval for n in nets]),
            link_off=offsets([len(n.link_w) for n in nets]),
            out_off=offsets([len(n.out_slot) for n in nets]),
            commit_off=offsets([len(n.commit_src) for n in nets]),
            eval_slot=cat("eval_slot", np.int64),
            eval_act=cat("eval_act", np.int64),
            eval_agg=cat("eval_agg", np.int64),
            eval_bias=cat("eval_bias", np.float64),
            eval_resp=cat("eval_resp", np.float64),
            link_start=cat("link_start", np.int64),
            link_src=cat("link_src", np.int64),
            link_w=cat("link_w", np.float64),
            out_slot=cat("out_slot", np.int64),
            commit_src=cat("commit_src", np.int64),
            commit_dst=cat("commit_dst", np.int64),
            max_slots=max((n.n_slots for n in nets), default=0),
            max_scratch=max((n.max_links for n in nets), default=0),
        )

    def arrays(self) -> tuple:
        """Return the arrays :func:`activate_in_batch` takes, in its argument order."""
        return (
            self.n_in, self.eval_off, self.link_off, self.out_off, self.commit_off,
            self.eval_slot, self.eval_act, self.eval_agg, self.eval_bias, self.eval_resp,
            self.link_start, self.link_src, self.link_w, self.out_slot, self.commit_src,
            self.commit_dst,
        )  # fmt: skip

    def new_state(self) -> np.ndarray:
        return np.zeros((len(self.n_in), max(1, self.max_slots)))

    def new_scratch(self) -> np.ndarray:
        return np.zeros(max(1, self.max_scratch))


@njit(cache=False)
def activate_in_batch(
    n_in, eval_off, link_off, out_off, commit_off, eval_slot, eval_act, eval_agg, eval_bias,
    eval_resp, link_start, link_src, link_w, out_slot, commit_src, commit_dst, i, inputs,
    state_row, scratch, outputs,
):  # fmt: skip
    """Step network ``i`` of a :class:`NetworkBatch` (``state_row`` = that network's state row)."""
    e0, e1 = eval_off[i], eval_off[i + 1]
    l0, l1 = link_off[i], link_off[i + 1]
    o0, o1 = out_off[i], out_off[i + 1]
    c0, c1 = commit_off[i], commit_off[i + 1]
    s0 = e0 + i  # each network stores n_eval + 1 link offsets
    activate(
        n_in[i], eval_slot[e0:e1], eval_act[e0:e1], eval_agg[e0:e1], eval_bias[e0:e1],
        eval_resp[e0:e1], link_start[s0:s0 + (e1 - e0) + 1], link_src[l0:l1], link_w[l0:l1],
        out_slot[o0:o1], commit_src[c0:c1], commit_dst[c0:c1], inputs, state_row, scratch,
        outputs,
    )  # fmt: skip


class _Neuron:
    """A ``NEATNeuron`` (NEATNeuron.java): value, depth, sources and its function."""

    __slots__ = ("key", "pin", "depth", "last", "sources", "weights", "fn")

    def __init__(self, key, pin=None, fn=None):
        self.key, self.pin, self.fn = key, pin, fn
        self.depth, self.last, self.sources, self.weights = -1, 0.0, [], []

    def activate(self, values):  # NEATNeuron.activate (NEATNeuron.java:70-98)
        self.last = -1.0  # "acting as a bias neuron"
        if self.pin is None:
            if values:
                self.last = self.fn(values, self.weights)
        else:
            self.last = values[0]
        return self.last


class ReferenceNetwork:
    """
    The original's network transcribed from NEATNeuralNet.java and NEATNeuron.java, for tests.

    Plain Python: the recursion of ``neuronOutput`` without any memo, each neuron's
    ``lastActivation``, the depths of ``assignNeuronDepth``. The seed's neuron sums in link order
    and adds -bias as Java does; other activations are neat-python's own Python functions on
    ``bias + response·agg``, as ``RecurrentNetwork`` applies them.
    """

    def __init__(self, genome, config):
        gc = config.genome_config
        neurons = {k: _Neuron(k, pin=j) for j, k in enumerate(gc.input_keys)}
        for k, node in genome.nodes.items():
            neurons[k] = _Neuron(k, fn=self._function(node, gc))
        for (i, o), cg in genome.connections.items():  # createLinks: enabled links in order
            if cg.enabled:
                neurons[o].sources.append(neurons[i])
                neurons[o].weights.append(cg.weight)
        self.outputs = [neurons[k] for k in gc.output_keys]
        self._assign_depth(self.outputs, 0)

    @staticmethod
    def _function(node, gc):
        agg = gc.aggregation_function_defs.get(node.aggregation)
        bias, response = node.bias, node.response
        plain = node.aggregation == "sum"

        def neat4j_input(values, weights):
            if plain:  # NEATNeuron.activate's loop
                ip = 0.0
                for v, w in zip(values, weights):
                    ip += v * w
            else:
                ip = agg([v * w for v, w in zip(values, weights)])
            return ip + -1 * bias

        if node.activation == "neat4j_sigmoid":

            def neat4j(values, weights):
                ip = neat4j_input(values, weights)
                try:
                    return 1.0 / (1.0 + math.exp(response * ip))
                except OverflowError:  # Java's Math.exp gives inf
                    return 0.0

            return neat4j
        if node.activation == "neat4j_tanh":

            def neat4j_hidden(values, weights):
                ip = neat4j_input(values, weights)
                if ip < -20:  # TanhFunction.activate
                    return -1.0
                if ip > 20:
                    return 1.0
                return (1 - math.exp(-2 * ip)) / (1 + math.exp(-2 * ip))

            return neat4j_hidden
        act = gc.activation_defs.get(node.activation)
        return lambda values, weights: act(
            bias + response * agg([v * w for v, w in zip(values, weights)])
        )

    def _assign_depth(self, neurons, depth):  # NEATNeuralNet.assignNeuronDepth
        for n in neurons:
            if n.pin is None:
                if n.depth == -1:
                    n.depth = depth
                    self._assign_depth(n.sources, depth + 1)
            else:
                n.depth = math.inf  # Integer.MAX_VALUE

    def _output(self, neuron, x):  # NEATNeuralNet.neuronOutput
        if neuron.pin is not None:
            return neuron.activate([x[neuron.pin]])
        values = []
        for s in neuron.sources:
            if neuron.key == s.key:
                values.append(neuron.last)
            elif neuron.depth > s.depth:
                values.append(s.last)
            else:
                values.append(self._output(s, x))
        return neuron.activate(values)

    def activate(self, inputs) -> list[float]:
        """One step (``NEATNeuralNet.execute``): each output's recursion, outputs in order."""
        return [self._output(n, list(inputs)) for n in self.outputs]
