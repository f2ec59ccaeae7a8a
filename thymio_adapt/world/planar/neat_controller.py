"""
NEAT networks as planar-world controllers: one padded parameter row per robot, one compiled step.

The bridge between the packed NEAT networks (:mod:`thymio_adapt.controllers.neat_network`) and the
planar world's compiled closed loop
(:meth:`thymio_adapt.world.planar.world.PlanarWorld.run_steps`): :func:`pack_rows` flattens one
:class:`~thymio_adapt.controllers.neat_network.PackedNetwork` per robot into one float64 row each
(padded to the longest), and :func:`neat_controller` (``@njit``, the world's controller signature
``ctrl(i, prox, inputs, params, state, out2)``) steps robot ``i``'s network on its row.

What the controller does per step (seed 001, original code ``ci-group/ECAL_SocialLearning``):
network input x = 2·s − 1 for every sensor value s in [0, 1] (``NEATNeuralNetwork.propagateInputs``
scales its inputs to [−1, 1]), the network steps as the original's recursion
(:mod:`~thymio_adapt.controllers.neat_network`: one program of evaluations, then each node's
latest value kept for the next step), and outputs o drive the wheels (o − 0.5)·2·max_speed
(JBotEvolver ``TwoWheelActuator``; output 0 = left wheel, as
:func:`thymio_adapt.world.planar.controllers.sigmoid_perceptron`), which the world clips to
±max_speed as the actuator does.

Row layout (all float64; integers are stored exactly): a header of :data:`HEADER` values
(n_in, n_commit, n_eval, n_links, n_out, n_slots, max_speed, plain: 1 when every evaluation
is one of the seed's two neurons of a sum), then eval_act, eval_agg, eval_bias, eval_resp
(n_eval each), link_start (n_eval + 1), link_src, link_w (n_links each), out_slot (n_out),
commit_src, commit_dst (n_commit each); evaluation k writes slot n_in + k (as every packed
network's ``eval_slot``). The state row holds the slot values (n_slots) and a work area (the
most links of an evaluation); zero it at the start of an evaluation (a new network, like
``NEATNeuralNetwork.reset``).

Here, next to the planar world's other compiled controllers (:mod:`.controllers`), because it is
compiled for ``run_steps`` and cached on disk with the world's cache-folder fix
(:mod:`thymio_adapt.numba_cache`).

:func:`pack_genome_rows` makes the same (params, state) straight from a genome (the batch
runner's per-evaluation path: the genes read in Python, the recursion compiled); the controller
runs without numba's reference counting.

May import numpy, numba, :mod:`thymio_adapt.numba_cache`, :mod:`.kernel`, :mod:`.jit_cache`
and :mod:`thymio_adapt.controllers.neat_network`.
"""

from __future__ import annotations

import numpy as np

from thymio_adapt.numba_cache import ensure_cache_dir

ensure_cache_dir()

from numba import njit  # noqa: E402

from thymio_adapt.controllers.neat_network import (  # noqa: E402
    ACTIVATION_CODES,
    AGGREGATION_CODES,
    MAX_CALLS,
    NEAT4J_CODES,
    NEAT4J_SIGMOID,
    NEAT4J_TANH,
    PackedNetwork,
    _function_names,
    neat4j_node,
    node_codes,
    node_value,
)
from thymio_adapt.world.planar import kernel as K  # noqa: E402
from thymio_adapt.world.planar.jit_cache import stamped_njit  # noqa: E402

H_NIN, H_NCOMMIT, H_NEVAL, H_NLINK, H_NOUT, H_NSLOT, H_SPEED, H_PLAIN = range(8)
HEADER = 8
#: :func:`_pack_program_row`'s failures (else the index of a node without compiled functions)
_MISSING, _TOO_LONG = -2, -3


def row_length(net: PackedNetwork) -> int:
    """Values :func:`pack_row` writes for ``net``."""
    return (
        HEADER + 4 * net.n_eval + (net.n_eval + 1) + 2 * len(net.link_w) + len(net.out_slot)
        + 2 * len(net.commit_src)
    )  # fmt: skip


def _plain(act, agg) -> bool:
    """Whether every evaluation is the seed's neuron of a sum (the controller's quick path)."""
    return bool(np.all(np.isin(act, NEAT4J_CODES)) and np.all(agg == 0))


def state_length(net: PackedNetwork) -> int:
    """State values :func:`neat_controller` needs for ``net`` (slots + work area)."""
    return net.n_slots + net.max_links


def pack_row(net: PackedNetwork, max_speed: float, out: np.ndarray | None = None) -> np.ndarray:
    """One controller row for ``net`` (written into ``out`` when given, the rest left as is)."""
    n = row_length(net)
    row = np.zeros(n) if out is None else out
    if row.shape[0] < n:
        raise ValueError(f"row of {row.shape[0]} values cannot hold a network needing {n}")
    if not np.array_equal(net.eval_slot, net.n_in + np.arange(net.n_eval)):
        raise ValueError("evaluation k must write slot n_in + k")
    row[H_NIN] = net.n_in
    row[H_NCOMMIT] = len(net.commit_src)
    row[H_NEVAL] = net.n_eval
    row[H_NLINK] = len(net.link_w)
    row[H_NOUT] = len(net.out_slot)
    row[H_NSLOT] = net.n_slots
    row[H_SPEED] = max_speed
    row[H_PLAIN] = 1.0 if _plain(net.eval_act, net.eval_agg) else 0.0
    k = HEADER
    for part in (
        net.eval_act,
        net.eval_agg,
        net.eval_bias,
        net.eval_resp,
        net.link_start,
        net.link_src,
        net.link_w,
        net.out_slot,
        net.commit_src,
        net.commit_dst,
    ):
        row[k:k + len(part)] = part
        k += len(part)
    return row


def pack_rows(nets, max_speed: float) -> tuple[np.ndarray, np.ndarray]:
    """(params, state): one padded row per network, state zeroed (ready for ``run_steps``)."""
    nets = list(nets)
    if not nets:
        raise ValueError("pack_rows needs at least one network")
    params = np.zeros((len(nets), max(row_length(n) for n in nets)))
    for i, net in enumerate(nets):
        pack_row(net, max_speed, params[i])
    state = np.zeros((len(nets), max(1, max(state_length(n) for n in nets))))
    return params, state


class _Codes:
    """
    Activation / aggregation codes by the genes' names.

    As :func:`pack_genome` finds them (the library's function for the name, then that function's
    name), per genome config.
    """

    def __init__(self, gc):
        acts = _function_names(gc.activation_defs)
        aggs = _function_names(gc.aggregation_function_defs)
        # -1: a function with no compiled version
        self.act = {
            name: ACTIVATION_CODES.get(acts.get(id(f)), -1)
            for name, f in gc.activation_defs.functions.items()
        }
        self.agg = {
            name: AGGREGATION_CODES.get(aggs.get(id(f)), -1)
            for name, f in gc.aggregation_function_defs.functions.items()
        }
        self.n_in = len(gc.input_keys)
        self.n_out = len(gc.output_keys)
        if list(gc.input_keys) != [-(k + 1) for k in range(self.n_in)] or list(
            gc.output_keys
        ) != list(range(self.n_out)):  # neat-python's own numbering, which the packer assumes
            raise ValueError(f"unexpected pin keys {gc.input_keys} / {gc.output_keys}")


@njit(cache=True, error_model="numpy", inline="always")
def row_offsets(n_eval, n_link, n_out):
    """
    Where the parts of a row begin (the module docstring's layout).

    (eval_act, eval_agg, eval_bias, eval_resp, link_start, link_src, link_w, out_slot,
    commit_src) for ``n_eval`` evaluations, ``n_link`` links and ``n_out`` outputs (commit_dst
    follows commit_src): the packer and the controller share it.
    """
    o_act = HEADER
    o_agg = o_act + n_eval
    o_bias = o_agg + n_eval
    o_resp = o_bias + n_eval
    o_start = o_resp + n_eval
    o_src = o_start + n_eval + 1
    o_w = o_src + n_link
    o_out = o_w + n_link
    o_csrc = o_out + n_out
    return o_act, o_agg, o_bias, o_resp, o_start, o_src, o_w, o_out, o_csrc


@njit(cache=True, error_model="numpy")
def _grown(a, n):
    """Return ``a`` with room for at least ``n`` values (doubled; the first values kept)."""
    if n <= a.shape[0]:
        return a
    b = np.empty(max(n, 2 * a.shape[0]), a.dtype)
    b[:a.shape[0]] = a
    return b


@njit(cache=True, error_model="numpy")
def _pack_program_row(conn, nodes, n_in, n_out, max_speed):
    """
    Return the controller row of a genome (see :func:`pack_genome_rows`), compiled.

    :func:`~thymio_adapt.controllers.neat_network.pack_genome`'s program, made the same way:
    the depths of ``assignNeuronDepth``, then ``neuronOutput``'s recursion (both with explicit
    stacks), an evaluation equal to an earlier one being that one. ``conn`` (n_c, 4): source,
    target, enabled (0/1), weight of every connection gene in the genome's order; ``nodes``
    (n_n, 5): key, activation code, aggregation code, bias, response of every node gene (code
    -1: none compiled). Returns (row, state length, failed, key): ``failed`` is -1 when the row
    is complete, the index in ``nodes`` of the first evaluated node without compiled functions,
    :data:`_MISSING` when node ``key`` is reached but has no gene, or :data:`_TOO_LONG` past
    ``MAX_CALLS`` evaluations.
    """
    n_c = conn.shape[0]
    n_n = nodes.shape[0]
    # links by target: a node's enabled incoming links in genome order (createLinks)
    src = np.empty(n_c, np.int64)  # source: node index, or -1 - pin, or n_n (no such node)
    dst = np.full(n_c, -1, np.int64)
    count = np.zeros(n_n + 1, np.int64)
    for c in range(n_c):
        if conn[c, 2] == 0.0:
            continue
        for j in range(n_n):
            if nodes[j, 0] == conn[c, 1]:
                dst[c] = j
                break
        if dst[c] < 0:
            continue
        a = conn[c, 0]
        if -n_in <= a <= -1 and a == int(a):
            src[c] = int(a)  # pin -(k + 1) is -1 - k
        else:
            src[c] = n_n
            for j in range(n_n):
                if nodes[j, 0] == a:
                    src[c] = j
                    break
        count[dst[c] + 1] += 1
    for j in range(n_n):
        count[j + 1] += count[j]
    first = count[:n_n].copy()  # node j's links are links[first[j]:count[j + 1]]
    links = np.empty(max(1, count[n_n]), np.int64)
    fill = first.copy()
    for c in range(n_c):
        if dst[c] >= 0:
            links[fill[dst[c]]] = c
            fill[dst[c]] += 1
    # assignNeuronDepth: depth-first from the outputs, a node keeps its first depth
    out_node = np.full(n_out, -1, np.int64)
    depth = np.full(n_n, -1, np.int64)
    st_node = np.empty(n_n + 1, np.int64)
    st_pos = np.empty(n_n + 1, np.int64)
    for o in range(n_out):
        for j in range(n_n):
            if nodes[j, 0] == o:
                out_node[o] = j
                break
        j = out_node[o]
        if j < 0:
            return np.zeros(1), 0, _MISSING, float(o)
        if depth[j] != -1:
            continue
        depth[j] = 0
        sp = 1
        st_node[0], st_pos[0] = j, first[j]
        while sp > 0:
            t = st_node[sp - 1]
            p = st_pos[sp - 1]
            if p < count[t + 1]:
                st_pos[sp - 1] = p + 1
                s = src[links[p]]
                if s < 0:
                    continue
                if s == n_n:
                    return np.zeros(1), 0, _MISSING, conn[links[p], 0]
                if depth[s] == -1:
                    depth[s] = depth[t] + 1
                    st_node[sp], st_pos[sp] = s, first[s]
                    sp += 1
            else:
                sp -= 1
    # neuronOutput: reads are pin k -> k, evaluation e -> n_in + e, node j's kept value -> -1 - j
    latest = np.full(n_n, -1, np.int64)
    kept = np.zeros(n_n, np.bool_)
    reads = np.empty(max(1, count[n_n]), np.int64)  # the reads of the frames on the stack
    f_start = np.empty(n_n + 1, np.int64)
    ev_node = np.empty(16, np.int64)
    ev_same = np.empty(16, np.int64)  # the node's evaluation before this one (-1: none)
    node_ev = np.full(n_n, -1, np.int64)  # a node's last evaluation
    ev_start = np.zeros(17, np.int64)  # evaluation e's reads: ev_reads[ev_start[e]:[e + 1]]
    ev_reads = np.empty(64, np.int64)
    out_eval = np.empty(n_out, np.int64)
    n_eval = 0
    calls = 0
    for o in range(n_out):
        calls += 1
        sp = 1
        rp = 0
        st_node[0], st_pos[0], f_start[0] = out_node[o], first[out_node[o]], 0
        while sp > 0:
            t = st_node[sp - 1]
            p = st_pos[sp - 1]
            if p < count[t + 1]:
                st_pos[sp - 1] = p + 1
                s = src[links[p]]
                if s < 0:
                    reads[rp] = -1 - s
                    rp += 1
                    continue
                if s == t or depth[t] > depth[s]:  # self recurrent, recurrent
                    if latest[s] >= 0:
                        reads[rp] = n_in + latest[s]
                    else:
                        kept[s] = True
                        reads[rp] = -1 - s
                    rp += 1
                    continue
                calls += 1
                if calls > MAX_CALLS:
                    return np.zeros(1), 0, _TOO_LONG, 0.0
                st_node[sp], st_pos[sp], f_start[sp] = s, first[s], rp
                sp += 1
                continue
            a = f_start[sp - 1]
            n = rp - a
            e = -1
            q = node_ev[t]
            while q >= 0:  # the same node reading the same slots: the same value
                same = True
                for r in range(n):
                    if ev_reads[ev_start[q] + r] != reads[a + r]:
                        same = False
                        break
                if same:
                    e = q
                    break
                q = ev_same[q]
            if e < 0:
                e = n_eval
                ev_node = _grown(ev_node, e + 1)
                ev_same = _grown(ev_same, e + 1)
                ev_start = _grown(ev_start, e + 2)
                ev_reads = _grown(ev_reads, ev_start[e] + n)
                ev_node[e] = t
                ev_same[e] = node_ev[t]
                node_ev[t] = e
                for r in range(n):
                    ev_reads[ev_start[e] + r] = reads[a + r]
                ev_start[e + 1] = ev_start[e] + n
                n_eval += 1
            latest[t] = e
            rp = a
            sp -= 1
            if sp > 0:
                reads[rp] = n_in + e
                rp += 1
            else:
                out_eval[o] = e
    for q in range(n_eval):
        j = ev_node[q]
        if nodes[j, 1] < 0.0 or nodes[j, 2] < 0.0:
            return np.zeros(1), 0, j, 0.0
    kept_slot = np.full(n_n, -1, np.int64)
    n_kept = 0
    n_commit = 0
    for j in range(n_n):  # kept slots after the evaluations, in the genome's node order
        if kept[j]:
            kept_slot[j] = n_in + n_eval + n_kept
            n_kept += 1
            n_commit += latest[j] >= 0
    n_link = ev_start[n_eval]
    o_act, o_agg, o_bias, o_resp, o_start, o_src, o_w, o_out, o_csrc = row_offsets(
        n_eval, n_link, n_out
    )
    row = np.zeros(o_csrc + 2 * n_commit)
    max_links = 0
    plain = True
    for q in range(n_eval):
        j = ev_node[q]
        plain = (
            plain and (nodes[j, 1] == NEAT4J_SIGMOID or nodes[j, 1] == NEAT4J_TANH)
            and nodes[j, 2] == 0.0
        )
        row[o_act + q] = nodes[j, 1]
        row[o_agg + q] = nodes[j, 2]
        row[o_bias + q] = nodes[j, 3]
        row[o_resp + q] = nodes[j, 4]
        row[o_start + q] = ev_start[q]
        n = ev_start[q + 1] - ev_start[q]
        max_links = max(max_links, n)
        for r in range(n):
            code = ev_reads[ev_start[q] + r]
            row[o_src + ev_start[q] + r] = code if code >= 0 else kept_slot[-1 - code]
            row[o_w + ev_start[q] + r] = conn[links[first[j] + r], 3]
    row[o_start + n_eval] = n_link
    for o in range(n_out):
        row[o_out + o] = n_in + out_eval[o]
    c = 0
    for j in range(n_n):
        if kept[j] and latest[j] >= 0:
            row[o_csrc + c] = n_in + latest[j]
            row[o_csrc + n_commit + c] = kept_slot[j]
            c += 1
    n_slots = n_in + n_eval + n_kept
    row[H_NIN] = n_in
    row[H_NCOMMIT] = n_commit
    row[H_NEVAL] = n_eval
    row[H_NLINK] = n_link
    row[H_NOUT] = n_out
    row[H_NSLOT] = n_slots
    row[H_SPEED] = max_speed
    row[H_PLAIN] = 1.0 if plain else 0.0
    return row, max(1, n_slots + max_links), -1, 0.0


def pack_genome_rows(genome, config, max_speed: float) -> tuple[np.ndarray, np.ndarray]:
    """
    ``pack_rows([pack_genome(genome, config)], max_speed)`` straight from the genome.

    Without the Python packer and its intermediate arrays (the batch runner packs one genome
    per evaluation, 20 000 per run). Same row, value for value, and the same errors. The genes'
    numbers are read in Python, the rest is compiled (:func:`_pack_program_row`).
    """
    gc = config.genome_config
    codes = gc.__dict__.get("_thymio_pack_codes")
    if codes is None:
        codes = gc._thymio_pack_codes = _Codes(gc)
    flat: list = []
    for (i, o), cg in genome.connections.items():
        flat += (i, o, cg.enabled, cg.weight)
    conn = np.array(flat, dtype=np.float64).reshape(-1, 4)
    act, agg = codes.act, codes.agg
    flat = []
    for k, n in genome.nodes.items():
        flat += (k, act.get(n.activation, -1), agg.get(n.aggregation, -1), n.bias, n.response)
    nodes = np.array(flat, dtype=np.float64).reshape(-1, 5)
    row, n_state, failed, key = _pack_program_row(
        conn, nodes, codes.n_in, codes.n_out, float(max_speed)
    )
    if failed == _MISSING:
        raise KeyError(int(key))  # as the Python packer: a reached node without a gene
    if failed == _TOO_LONG:
        raise RuntimeError(f"the network's recursion exceeds {MAX_CALLS} evaluations")
    if failed >= 0:
        node_codes(list(genome.nodes.values())[failed], gc)  # raises the packer's error
        raise AssertionError("a node without compiled functions was packed")
    return row.reshape(1, -1), np.zeros((1, n_state))


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def _before(u, v):
    """Ascending order with NaN last, as ``np.sort``."""
    return u < v or (v != v and u == u)


@njit(cache=True, error_model="numpy", _nrt=False)
def _sort_in_place(state, i, a, n):
    """Sort state[i, a:a+n] in place by insertion (a few values; ``np.sort`` would allocate)."""
    for p in range(a + 1, a + n):
        v = state[i, p]
        q = p - 1
        while q >= a and _before(v, state[i, q]):
            state[i, q + 1] = state[i, q]
            q -= 1
        state[i, q + 1] = v


@njit(cache=True, error_model="numpy", _nrt=False)
def _aggregate_row(code, state, i, a, n):
    """neat-python's aggregation ``code`` over state[i, a:a+n] (codes of :mod:`.neat_network`)."""
    if code == 0:  # sum, left to right from 0 as Python's sum
        s = 0.0
        for k in range(n):
            s += state[i, a + k]
        return s
    if code == 1:  # product
        p = 1.0
        for k in range(n):
            p *= state[i, a + k]
        return p
    if n == 0:
        return 0.0
    if code == 2 or code == 3 or code == 4:  # max, min, maxabs (first extreme)
        m = state[i, a]
        for k in range(1, n):
            v = state[i, a + k]
            if (code == 2 and v > m) or (code == 3 and v < m) or (code == 4 and abs(v) > abs(m)):
                m = v
        return m
    if code == 5:  # median (neat-python's median2)
        if n <= 2:
            s = 0.0
            for k in range(n):
                s += state[i, a + k]
            return s / n
        _sort_in_place(state, i, a, n)  # the products are scratch: sorted where they lie
        if n % 2 == 1:
            return state[i, a + n // 2]
        return (state[i, a + n // 2 - 1] + state[i, a + n // 2]) / 2.0
    s = 0.0  # mean
    for k in range(n):
        s += state[i, a + k]
    return s / n


@stamped_njit(error_model="numpy", _nrt=False, inline="always")
def _general_nodes(
    i, params, state, n_in, n_eval, o_act, o_agg, o_bias, o_resp, o_start, o_src, o_w, prod
):
    """Every evaluation of robot ``i``'s network with its own aggregation and activation."""
    for k in range(n_eval):
        a = int(params[i, o_start + k])
        b = int(params[i, o_start + k + 1])
        if a == b:
            value = -1.0  # NEATNeuron.activate: no input, "acting as a bias neuron"
        else:
            agg = int(params[i, o_agg + k])
            if agg == 0:
                s = 0.0
                for j in range(a, b):
                    s += state[i, int(params[i, o_src + j])] * params[i, o_w + j]
            else:
                for j in range(a, b):
                    state[i, prod + j - a] = (
                        state[i, int(params[i, o_src + j])] * params[i, o_w + j]
                    )
                s = _aggregate_row(agg, state, i, prod, b - a)
            value = node_value(
                int(params[i, o_act + k]), s, params[i, o_bias + k], params[i, o_resp + k]
            )
        state[i, n_in + k] = value


# Without numba's reference counting (it allocates nothing; see the kernel's ``_hot``): the
# counting of its five array arguments took about half of a step of the network. The median
# aggregation's sort (which allocates) stays in :func:`_aggregate_row`, a counted function.
@stamped_njit(error_model="numpy", _nrt=False, inline="always")
def neat_controller(i, prox, inputs, params, state, out):
    """Robot ``i``'s NEAT network on its inputs scaled to [−1, 1]; wheels (o − 0.5)·2·max."""
    n_in = int(params[i, H_NIN])
    n_commit = int(params[i, H_NCOMMIT])
    n_eval = int(params[i, H_NEVAL])
    n_link = int(params[i, H_NLINK])
    n_out = int(params[i, H_NOUT])
    n_slot = int(params[i, H_NSLOT])
    o_act, o_agg, o_bias, o_resp, o_start, o_src, o_w, o_out, o_csrc = row_offsets(
        n_eval, n_link, n_out
    )
    m = inputs.shape[1]
    for k in range(n_in):
        state[i, k] = (2.0 * inputs[i, k] - 1.0) if k < m else -1.0
    if params[i, H_PLAIN] != 0.0:  # the seed's networks: the same operations, no dispatch
        a = int(params[i, o_start])
        for k in range(n_eval):
            b = int(params[i, o_start + k + 1])
            if a == b:
                value = -1.0
            else:
                s = 0.0
                for j in range(a, b):
                    s += state[i, int(params[i, o_src + j])] * params[i, o_w + j]
                value = neat4j_node(
                    int(params[i, o_act + k]), s, params[i, o_bias + k], params[i, o_resp + k]
                )
            state[i, n_in + k] = value
            a = b
    else:
        _general_nodes(i, params, state, n_in, n_eval, o_act, o_agg, o_bias, o_resp, o_start,
                       o_src, o_w, n_slot)
    speed = params[i, H_SPEED]
    o_left = state[i, int(params[i, o_out])]
    o_right = state[i, int(params[i, o_out + 1])]
    for c in range(n_commit):  # each node's latest value, read as its last one next step
        state[i, int(params[i, o_csrc + n_commit + c])] = state[i, int(params[i, o_csrc + c])]
    out[0] = (o_left - 0.5) * 2.0 * speed
    out[1] = (o_right - 0.5) * 2.0 * speed


def python_wheels(net, inputs: np.ndarray, max_speed: float) -> np.ndarray:
    """
    Run the same step through a reference network object ``net`` (``activate(list)``).

    Reference, for tests (:class:`~thymio_adapt.controllers.neat_network.ReferenceNetwork`).
    """
    o = net.activate([2.0 * float(v) - 1.0 for v in inputs])
    return np.array([(o[0] - 0.5) * 2.0 * max_speed, (o[1] - 0.5) * 2.0 * max_speed])


__all__ = [
    "HEADER",
    "neat_controller",
    "pack_genome_rows",
    "pack_row",
    "pack_rows",
    "python_wheels",
    "row_length",
    "state_length",
]


# Seed 001's closed loop, cached on disk (:func:`.kernel.cached_loop`).
@K.cached_loop(neat_controller, K.delivered_reward)
def loop_neat_delivered(
    cparams, cstate, rparams, n_steps, measure_from, rewards, seen_prox, seen_inputs, out,
    world_args,
):
    """Seed 001's closed loop: :func:`neat_controller` and the pucks delivered."""
    return K.run_loop_inline(
        neat_controller,
        cparams,
        cstate,
        K.delivered_reward,
        rparams,
        n_steps,
        measure_from,
        rewards,
        seen_prox,
        seen_inputs,
        False,  # pucks delivered reads no sensor
        out,
        world_args,
    )
