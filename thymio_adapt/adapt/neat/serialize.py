"""
NEAT genomes as plain dicts for messages and bags, and the checks a received genome must pass.

A genome dict::

    {"key": 7,
     "nodes": [{"key": 0, "bias": 0.1, "response": 1.0, "activation": "neat4j_sigmoid",
                "aggregation": "sum"}, ...],
     "connections": [{"in": -1, "out": 0, "innovation": 123, "weight": 0.5, "enabled": True}, ...],
     "chromosome": [0, 1, -2, ...]}

``chromosome`` (optional) is the genome's NEAT4J gene order after the pins
(:func:`.genome.chromosome`): ``c >= 0`` is connection ``c`` of the list, ``-1 - n`` is node
``n`` of the list (a hidden node); each connection and hidden node once. Without it (or empty)
the order is the connections', then the hidden nodes'. ``innovation`` is the sender's number;
the receiving robot numbers the genes itself.

Node keys: outputs 0..n_out-1, hidden nodes the registry's ids (>= 2**44); connection ends may
also be input pins -1..-n_in. :func:`validate_genome_dict` raises :class:`GenomeRejected` with a
short ``reason`` code (for reject counters) and a message saying what is wrong, as seed 000's
broadcast checks do.

May import neat-python, :mod:`.innovation` and the standard library.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from neat.activations import ActivationFunctionSet
from neat.aggregations import AggregationFunctionSet

from thymio_adapt.adapt.neat.innovation import node_depth

#: neat-python's activations and the seed's two neurons (:func:`.genome.neat4j_sigmoid`, tanh)
KNOWN_ACTIVATIONS = frozenset(ActivationFunctionSet().functions) | {
    "neat4j_sigmoid", "neat4j_tanh"
}
KNOWN_AGGREGATIONS = frozenset(AggregationFunctionSet().functions)
MAX_NODES = 1000
MAX_CONNECTIONS = 10_000
_MAX_ID = 2**62


class GenomeRejected(ValueError):
    """A received genome that must not enter a population; ``reason`` is a short code."""

    def __init__(self, reason: str, message: str):
        super().__init__(f"{reason}: {message}")
        self.reason = reason


def genome_to_dict(genome) -> dict:
    """Plain-data copy of a neat-python genome (node and connection genes, in genome order)."""
    out = {
        "key": int(genome.key),
        "nodes": [
            {
                "key": int(k),
                "bias": float(n.bias),
                "response": float(n.response),
                "activation": str(n.activation),
                "aggregation": str(n.aggregation),
            }
            for k, n in genome.nodes.items()
        ],
        "connections": [
            {
                "in": int(c.key[0]),
                "out": int(c.key[1]),
                "innovation": int(c.innovation),
                "weight": float(c.weight),
                "enabled": bool(c.enabled),
            }
            for c in genome.connections.values()
        ],
    }
    order = genome.__dict__.get("chromosome")
    if order is not None:
        node_at = {k: n for n, k in enumerate(genome.nodes)}
        conn_at = {k: c for c, k in enumerate(genome.connections)}
        out["chromosome"] = [
            conn_at[k] if isinstance(k, tuple) else -1 - node_at[k] for k in order
        ]
    return out


def genome_from_dict(d: Mapping, genome_config, key: int | None = None, genome_type=None):
    """Rebuild a genome of ``genome_config``'s gene types (validate the dict first)."""
    from thymio_adapt.adapt.neat.genome import SeedGenome

    genome = (genome_type or SeedGenome)(int(d["key"]) if key is None else key)
    for n in d["nodes"]:
        node = genome_config.node_gene_type(int(n["key"]))
        node.bias = float(n["bias"])
        node.response = float(n["response"])
        node.activation = str(n["activation"])
        node.aggregation = str(n["aggregation"])
        node.time_constant = 1.0  # unused by these networks; neat-python's default
        genome.nodes[node.key] = node
    for c in d["connections"]:
        gene = genome_config.connection_gene_type(
            (int(c["in"]), int(c["out"])), innovation=int(c["innovation"])
        )
        gene.weight = float(c["weight"])
        gene.enabled = bool(c["enabled"])
        genome.connections[gene.key] = gene
    order = d.get("chromosome")
    if order:
        node_keys = [int(n["key"]) for n in d["nodes"]]
        conn_keys = [(int(c["in"]), int(c["out"])) for c in d["connections"]]
        genome.chromosome = tuple(
            conn_keys[e] if e >= 0 else node_keys[-1 - e] for e in order
        )
    return genome


def _int(value, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise GenomeRejected("bad_type", f"{what} must be an integer, got {value!r}")
    if not -_MAX_ID < value < _MAX_ID:
        raise GenomeRejected("bad_id", f"{what} {value} outside ±2**62")
    return value


def _finite(value, what: str, bound: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise GenomeRejected("bad_type", f"{what} must be a number, got {value!r}")
    if not math.isfinite(value):
        raise GenomeRejected("non_finite", f"{what} is {value}")
    if abs(value) > bound:
        raise GenomeRejected("out_of_range", f"{what} {value} beyond ±{bound}")
    return float(value)


def validate_genome_dict(
    d,
    *,
    num_inputs: int,
    num_outputs: int,
    sender: str | int | None = None,
    self_id: str | int | None = None,
    fitness: float | None = None,
    activations=KNOWN_ACTIVATIONS,
    aggregations=KNOWN_AGGREGATIONS,
    max_nodes: int = MAX_NODES,
    max_connections: int = MAX_CONNECTIONS,
    max_abs_value: float = 1e6,
) -> None:
    """Raise GenomeRejected unless ``d`` is a well-formed genome dict for this network shape."""
    if sender is not None and self_id is not None and sender == self_id:
        raise GenomeRejected("own_message", f"sender {sender!r} is this robot")
    if fitness is not None:
        _finite(fitness, "fitness", 1e300)
    if not isinstance(d, Mapping):
        raise GenomeRejected("bad_type", f"genome must be a mapping, got {type(d).__name__}")
    missing = {"key", "nodes", "connections"} - set(d)
    if missing:
        raise GenomeRejected("missing_field", f"genome lacks {', '.join(sorted(missing))}")
    _int(d["key"], "genome key")
    nodes, connections = d["nodes"], d["connections"]
    if not isinstance(nodes, (list, tuple)) or not isinstance(connections, (list, tuple)):
        raise GenomeRejected("bad_type", "nodes and connections must be lists")
    if len(nodes) > max_nodes:
        raise GenomeRejected("too_large", f"{len(nodes)} nodes > {max_nodes}")
    if len(connections) > max_connections:
        raise GenomeRejected("too_large", f"{len(connections)} connections > {max_connections}")

    node_keys: set[int] = set()
    for i, n in enumerate(nodes):
        if not isinstance(n, Mapping):
            raise GenomeRejected("bad_type", f"node {i} must be a mapping")
        lacking = {"key", "bias", "response", "activation", "aggregation"} - set(n)
        if lacking:
            raise GenomeRejected("missing_field", f"node {i} lacks {', '.join(sorted(lacking))}")
        k = _int(n["key"], f"node {i} key")
        if k < 0:
            raise GenomeRejected(
                "bad_node", f"node key {k} is an input pin (inputs are not node genes)"
            )
        if k in node_keys:
            raise GenomeRejected("duplicate", f"node {k} appears twice")
        if k >= num_outputs and node_depth(k) < 1:
            raise GenomeRejected(
                "bad_node", f"hidden node {k} is not a node id of the registry (>= 2**44)"
            )
        node_keys.add(k)
        _finite(n["bias"], f"node {k} bias", max_abs_value)
        _finite(n["response"], f"node {k} response", max_abs_value)
        if n["activation"] not in activations:
            raise GenomeRejected(
                "unknown_activation",
                f"node {k} activation {n['activation']!r}; known: "
                f"{', '.join(sorted(activations))}",
            )
        if n["aggregation"] not in aggregations:
            raise GenomeRejected(
                "unknown_aggregation",
                f"node {k} aggregation {n['aggregation']!r}; known: "
                f"{', '.join(sorted(aggregations))}",
            )
    absent = [o for o in range(num_outputs) if o not in node_keys]
    if absent:
        raise GenomeRejected("missing_output", f"output node(s) {absent} missing")

    inputs = set(range(-num_inputs, 0))
    seen: set[tuple[int, int]] = set()
    for i, c in enumerate(connections):
        if not isinstance(c, Mapping):
            raise GenomeRejected("bad_type", f"connection {i} must be a mapping")
        lacking = {"in", "out", "innovation", "weight", "enabled"} - set(c)
        if lacking:
            raise GenomeRejected(
                "missing_field", f"connection {i} lacks {', '.join(sorted(lacking))}"
            )
        a, b = _int(c["in"], f"connection {i} in"), _int(c["out"], f"connection {i} out")
        _int(c["innovation"], f"connection {i} innovation")
        if a not in node_keys and a not in inputs:
            raise GenomeRejected("dangling", f"connection {a}->{b} starts at unknown node {a}")
        if b not in node_keys:
            raise GenomeRejected("dangling", f"connection {a}->{b} ends at unknown node {b}")
        if (a, b) in seen:
            raise GenomeRejected("duplicate", f"connection {a}->{b} appears twice")
        seen.add((a, b))
        _finite(c["weight"], f"connection {a}->{b} weight", max_abs_value)
        if not isinstance(c["enabled"], bool):
            raise GenomeRejected("bad_type", f"connection {a}->{b} enabled must be a bool")
    _check_chromosome(d.get("chromosome"), nodes, len(connections), num_outputs)


def _check_chromosome(order, nodes, n_conns: int, num_outputs: int) -> None:
    """Raise GenomeRejected unless ``order`` is empty or lists each link and hidden node once."""
    if order is None:
        return
    if not isinstance(order, (list, tuple)):
        raise GenomeRejected("bad_type", "chromosome must be a list")
    if not order:
        return
    hidden = {-1 - n for n, node in enumerate(nodes) if not 0 <= node["key"] < num_outputs}
    expected = set(range(n_conns)) | hidden
    entries = [_int(e, "chromosome entry") for e in order]
    if len(entries) != len(expected) or set(entries) != expected:
        raise GenomeRejected(
            "bad_chromosome",
            f"chromosome must list each of the {n_conns} connections and {len(hidden)} hidden "
            f"nodes once; got {len(entries)} entries",
        )
