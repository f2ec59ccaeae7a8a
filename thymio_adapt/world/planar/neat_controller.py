"""
NEAT networks as planar-world controllers: one padded parameter row per robot, one compiled step.

The bridge between the packed NEAT networks (:mod:`thymio_adapt.controllers.neat_network`) and the
planar world's compiled closed loop
(:meth:`thymio_adapt.world.planar.world.PlanarWorld.run_steps`): :func:`pack_rows` flattens one
:class:`~thymio_adapt.controllers.neat_network.PackedNetwork` per robot into one float64 row each
(padded to the longest), and :func:`neat_controller` (``@njit``, the world's controller signature
``ctrl(i, prox, inputs, params, state, out2)``) steps robot ``i``'s network on its row.

What the controller does per step (seed 001, original code ``ci-group/ECAL_SocialLearning``):
network input x = 2·s − 1 for every sensor value s in [0, 1] (the seed's NEAT network scales its
inputs to [−1, 1]; H3's note), the network steps with neat-python's semantics (the recurrent
network's two buffers, or feed-forward order), and outputs o in [0, 1] drive the wheels
(o − 0.5)·2·max_speed (JBotEvolver TwoWheelActuator; output 0 = left wheel, as
:func:`thymio_adapt.world.planar.controllers.sigmoid_perceptron`).

Row layout (all float64; integers are stored exactly): a header of :data:`HEADER` values
(n_in, recurrent, n_eval, n_links, n_out, n_slots, max_speed), then eval_slot, eval_act,
eval_agg, eval_bias, eval_resp (n_eval each), link_start (n_eval + 1), link_src, link_w
(n_links each), out_slot (n_out). The state row holds the slot values (n_slots) and a work area
(n_eval + max links of a node); zero it at the start of an evaluation (a fresh network, like
``RecurrentNetwork.create``).

Here, next to the planar world's other compiled controllers (:mod:`.controllers`), because it is
compiled for ``run_steps`` and cached on disk with the world's cache-folder fix
(:mod:`thymio_adapt.numba_cache`).

:func:`pack_genome_rows` makes the same (params, state) straight from a genome (the batch
runner's per-evaluation path); the controller runs without numba's reference counting.

May import numpy, numba, :mod:`thymio_adapt.numba_cache`, :mod:`.kernel`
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
    PackedNetwork,
    _act,
    _function_names,
    pack_genome,
)
from thymio_adapt.world.planar import kernel as K  # noqa: E402

H_NIN, H_REC, H_NEVAL, H_NLINK, H_NOUT, H_NSLOT, H_SPEED = range(7)
HEADER = 7


def row_length(net: PackedNetwork) -> int:
    """Values :func:`pack_row` writes for ``net``."""
    return HEADER + 5 * net.n_eval + (net.n_eval + 1) + 2 * len(net.link_w) + len(net.out_slot)


def state_length(net: PackedNetwork) -> int:
    """State values :func:`neat_controller` needs for ``net`` (slots + work area)."""
    return net.n_slots + net.n_eval + net.max_links


def pack_row(net: PackedNetwork, max_speed: float, out: np.ndarray | None = None) -> np.ndarray:
    """One controller row for ``net`` (written into ``out`` when given, the rest left as is)."""
    n = row_length(net)
    row = np.zeros(n) if out is None else out
    if row.shape[0] < n:
        raise ValueError(f"row of {row.shape[0]} values cannot hold a network needing {n}")
    row[H_NIN] = net.n_in
    row[H_REC] = 1.0 if net.recurrent else 0.0
    row[H_NEVAL] = net.n_eval
    row[H_NLINK] = len(net.link_w)
    row[H_NOUT] = len(net.out_slot)
    row[H_NSLOT] = net.n_slots
    row[H_SPEED] = max_speed
    k = HEADER
    for part in (
        net.eval_slot,
        net.eval_act,
        net.eval_agg,
        net.eval_bias,
        net.eval_resp,
        net.link_start,
        net.link_src,
        net.link_w,
        net.out_slot,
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
def row_offsets(n_eval, n_link):
    """
    Where the parts of a row begin (the module docstring's layout), and its output slots.

    (eval_slot, eval_act, eval_agg, eval_bias, eval_resp, link_start, link_src, link_w, out_slot)
    for ``n_eval`` evaluated nodes and ``n_link`` links: the packer and the controller share it.
    """
    o_slot = HEADER
    o_act = o_slot + n_eval
    o_agg = o_act + n_eval
    o_bias = o_agg + n_eval
    o_resp = o_bias + n_eval
    o_start = o_resp + n_eval
    o_src = o_start + n_eval + 1
    o_w = o_src + n_link
    return o_slot, o_act, o_agg, o_bias, o_resp, o_start, o_src, o_w, o_w + n_link


@njit(cache=True, error_model="numpy")
def _has(keys, n, k) -> bool:
    for j in range(n):
        if keys[j] == k:
            return True
    return False


@njit(cache=True, error_model="numpy")
def required_keys(conn, n_in, n_out):
    """
    neat-python's ``required_for_output(inputs, outputs, connections)``, compiled.

    ``conn`` (n, >= 2): source and target key of every connection (enabled or not, as the library
    is given them); the inputs are keys -1 … -n_in, the outputs 0 … n_out - 1. The same set, as an
    array (outputs first, then layer by layer): each layer is the nodes outside the set so far
    that feed the previous layer, and the search stops at the first layer holding inputs only.
    """
    n_c = conn.shape[0]
    cap = 2 * n_c + n_out + 1
    req = np.empty(cap)
    seen = np.empty(cap)
    layer = np.empty(cap)
    found = np.empty(cap)
    for k in range(n_out):
        req[k] = k
        seen[k] = k
        layer[k] = k
    n_req = n_seen = n_layer = n_out
    while True:
        n_found = 0
        for c in range(n_c):
            a = conn[c, 0]
            if _has(layer, n_layer, conn[c, 1]) and not _has(seen, n_seen, a):
                if not _has(found, n_found, a):
                    found[n_found] = a
                    n_found += 1
        if n_found == 0:
            break
        hidden = 0
        for j in range(n_found):
            a = found[j]
            if not (-n_in <= a <= -1):
                req[n_req] = a
                n_req += 1
                hidden += 1
        if hidden == 0:
            break
        for j in range(n_found):
            seen[n_seen] = found[j]
            n_seen += 1
            layer[j] = found[j]
        n_layer = n_found
    return req[:n_req].copy()


@njit(cache=True, error_model="numpy")
def _slot(slots, n, k):
    """Return (slot of key k, slots used): k's slot, given the next one when it has none yet."""
    for j in range(n):
        if slots[j] == k:
            return j, n
    slots[n] = k
    return n, n + 1


@njit(cache=True, error_model="numpy")
def _pack_recurrent_row(conn, nodes, n_in, n_out, max_speed):
    """
    Return the controller row of a recurrent genome (see :func:`pack_genome_rows`), compiled.

    ``conn`` (n_c, 4): source, target, enabled (0/1), weight of every connection gene in the
    genome's order; ``nodes`` (n_n, 5): key, activation code, aggregation code, bias, response of
    every node gene (code -1: none compiled). Returns (row, state length, failed): ``failed`` is
    the index in ``nodes`` of the first evaluated node without compiled functions, -2 - j when
    target key ``conn[j, 1]`` has no node gene, else -1 (and the row is then complete).
    """
    n_c = conn.shape[0]
    req = required_keys(conn, n_in, n_out)
    n_r = req.shape[0]
    kept = np.zeros(n_c, np.bool_)
    targets = np.empty(n_c)
    n_t = 0
    for c in range(n_c):  # RecurrentNetwork.create: enabled, required, grouped by target
        if conn[c, 2] == 0.0:
            continue
        if not (_has(req, n_r, conn[c, 1]) or _has(req, n_r, conn[c, 0])):
            continue
        kept[c] = True
        if not _has(targets, n_t, conn[c, 1]):
            targets[n_t] = conn[c, 1]
            n_t += 1
    n_link = 0
    for c in range(n_c):
        n_link += kept[c]
    slots = np.empty(n_in + n_out + n_t + n_link)
    for j in range(n_in):
        slots[j] = -(j + 1)
    for j in range(n_out):
        slots[n_in + j] = j
    n_s = n_in + n_out
    o_slot, o_act, o_agg, o_bias, o_resp, o_start, o_src, o_w, o_out = row_offsets(n_t, n_link)
    row = np.zeros(o_out + n_out)
    li = 0
    max_links = 0
    for t in range(n_t):
        key = targets[t]
        found = -1
        for j in range(nodes.shape[0]):
            if nodes[j, 0] == key:
                found = j
                break
        if found < 0:
            for c in range(n_c):
                if kept[c] and conn[c, 1] == key:
                    return row, 0, -2 - c
        if nodes[found, 1] < 0.0 or nodes[found, 2] < 0.0:
            return row, 0, found
        slot, n_s = _slot(slots, n_s, key)
        row[o_slot + t] = slot
        row[o_act + t] = nodes[found, 1]
        row[o_agg + t] = nodes[found, 2]
        row[o_bias + t] = nodes[found, 3]
        row[o_resp + t] = nodes[found, 4]
        row[o_start + t] = li
        links = 0
        for c in range(n_c):
            if kept[c] and conn[c, 1] == key:
                slot, n_s = _slot(slots, n_s, conn[c, 0])
                row[o_src + li] = slot
                row[o_w + li] = conn[c, 3]
                li += 1
                links += 1
        max_links = max(max_links, links)
    row[o_start + n_t] = li
    for j in range(n_out):
        row[o_out + j] = n_in + j
    row[H_NIN] = n_in
    row[H_REC] = 1.0
    row[H_NEVAL] = n_t
    row[H_NLINK] = n_link
    row[H_NOUT] = n_out
    row[H_NSLOT] = n_s
    row[H_SPEED] = max_speed
    return row, max(1, n_s + n_t + max_links), -1


def pack_genome_rows(genome, config, max_speed: float) -> tuple[np.ndarray, np.ndarray]:
    """
    ``pack_rows([pack_genome(genome, config)], max_speed)`` straight from the genome.

    Without building neat-python's network object and the intermediate arrays (the batch runner
    packs one genome per evaluation, 20 000 per run). Same row, value for value: the same
    connections in the same order (``RecurrentNetwork.create``: enabled, required for an output,
    grouped by target in order of first appearance) and the same slots (inputs, outputs, then first
    use). The genes' numbers are read in Python, the rest is compiled
    (:func:`_pack_recurrent_row`). A feed-forward genome config goes through :func:`pack_genome`.
    """
    gc = config.genome_config
    if gc.feed_forward:
        return pack_rows([pack_genome(genome, config)], max_speed)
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
    row, n_state, failed = _pack_recurrent_row(
        conn, nodes, codes.n_in, codes.n_out, float(max_speed)
    )
    if failed <= -2:
        raise KeyError(int(conn[-2 - failed, 1]))  # as the library: genome.nodes[target]
    if failed >= 0:
        key, node = list(genome.nodes.items())[failed]
        for name, defs, what in (
            (node.activation, gc.activation_defs, "activation"),
            (node.aggregation, gc.aggregation_function_defs, "aggregation"),
        ):
            if (act if what == "activation" else agg).get(name, -1) < 0:
                defs.get(name)  # the library's error for an unknown name
                raise ValueError(f"{what} {name!r} of node {key} has no compiled version")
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


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def _general_nodes(
    i, params, state, recurrent, n_eval, o_slot, o_act, o_agg, o_bias, o_resp, o_start, o_src,
    o_w, work, prod
):
    """Every node of robot ``i``'s network with its own aggregation and activation."""
    for k in range(n_eval):
        a = int(params[i, o_start + k])
        b = int(params[i, o_start + k + 1])
        agg = int(params[i, o_agg + k])
        if agg == 0:
            s = 0.0
            for j in range(a, b):
                s += state[i, int(params[i, o_src + j])] * params[i, o_w + j]
        else:
            for j in range(a, b):
                state[i, prod + j - a] = state[i, int(params[i, o_src + j])] * params[i, o_w + j]
            s = _aggregate_row(agg, state, i, prod, b - a)
        value = _act(int(params[i, o_act + k]), params[i, o_bias + k] + params[i, o_resp + k] * s)
        if recurrent:
            state[i, work + k] = value
        else:
            state[i, int(params[i, o_slot + k])] = value


# Without numba's reference counting (it allocates nothing; see the kernel's ``_hot``): the
# counting of its five array arguments took about half of a step of the network. The median
# aggregation's sort (which allocates) stays in :func:`_aggregate_row`, a counted function.
@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def neat_controller(i, prox, inputs, params, state, out):
    """Robot ``i``'s NEAT network on its inputs scaled to [−1, 1]; wheels (o − 0.5)·2·max."""
    n_in = int(params[i, H_NIN])
    recurrent = params[i, H_REC] != 0.0
    n_eval = int(params[i, H_NEVAL])
    n_link = int(params[i, H_NLINK])
    n_slot = int(params[i, H_NSLOT])
    o_slot, o_act, o_agg, o_bias, o_resp, o_start, o_src, o_w, o_out = row_offsets(n_eval, n_link)
    work = n_slot  # per-node results (recurrent), then the link products
    prod = n_slot + n_eval
    m = inputs.shape[1]
    for k in range(n_in):
        state[i, k] = (2.0 * inputs[i, k] - 1.0) if k < m else -1.0
    plain = recurrent  # the seed's networks: recurrent, every node a sum into a sigmoid
    for k in range(n_eval):
        if params[i, o_act + k] != 0.0 or params[i, o_agg + k] != 0.0:
            plain = False
    if plain:  # the same operations in the same order, without the per-node dispatch
        a = int(params[i, o_start])
        for k in range(n_eval):
            b = int(params[i, o_start + k + 1])
            s = 0.0
            for j in range(a, b):
                s += state[i, int(params[i, o_src + j])] * params[i, o_w + j]
            state[i, work + k] = _act(0, params[i, o_bias + k] + params[i, o_resp + k] * s)
            a = b
    else:
        _general_nodes(i, params, state, recurrent, n_eval, o_slot, o_act, o_agg, o_bias,
                       o_resp, o_start, o_src, o_w, work, prod)
    if recurrent:
        for k in range(n_eval):
            state[i, int(params[i, o_slot + k])] = state[i, work + k]
    speed = params[i, H_SPEED]
    o_left = state[i, int(params[i, o_out])]
    o_right = state[i, int(params[i, o_out + 1])]
    out[0] = (o_left - 0.5) * 2.0 * speed
    out[1] = (o_right - 0.5) * 2.0 * speed


def python_wheels(net, inputs: np.ndarray, max_speed: float) -> np.ndarray:
    """
    Run the same step through neat-python's own network object ``net``.

    Reference, for tests.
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
