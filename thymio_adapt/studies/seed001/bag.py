"""
Seed-001 (robot-to-robot NEAT) runs as rosbag2 (MCAP) bags, on the core's bag machinery.

That is :mod:`thymio_adapt.bags.bagio`.

One bag = one repetition:

========================  ==============================================  =================
topic                     type                                            content
========================  ==============================================  =================
``/experiment/config``    ``std_msgs/msg/String``                         experiment YAML
``/experiment/seed001``   ``std_msgs/msg/String``                         run metadata YAML
``/<robot>/fitness``      ``thymio_adapt_msgs/msg/NeatFitnessRecord``     each evaluation
``/swarm/neat_genome``    ``thymio_adapt_msgs/msg/NeatGenome``            each exchange
========================  ==============================================  =================

Stamps are simulated time: an evaluation's record is stamped at its end, an exchange at the end
of its generation. The field mapping (:func:`fitness_fields`, :func:`genome_fields`) is shared
with the ``r2r`` node's rclpy messages.

May import what :mod:`thymio_adapt.bags.bagio` may (records are duck-typed: ``.exchange``'s
EvaluationRecord and ExchangeRecord, never imported here).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
import struct
from typing import Any

import numpy as np
import yaml

from thymio_adapt import names
from thymio_adapt.bags.bagio import (
    CONFIG_TOPIC,
    STRING_TYPE,
    BagReadError,
    BagRecorder,
    _time_msg,
    _time_seconds,
    typestore,
)
from thymio_adapt.bags.convert import seconds_to_ns
from thymio_adapt.config.safe_yaml import MAX_BYTES, YamlError, load_text

FITNESS_TYPE = "thymio_adapt_msgs/msg/NeatFitnessRecord"
GENOME_TYPE = "thymio_adapt_msgs/msg/NeatGenome"
GENOME_TOPIC = "/swarm/neat_genome"
META_TOPIC = "/experiment/seed001"


# --------------------------------------------------------------------------------------------
# records <-> message fields


def fitness_fields(rec, evaluation: int, max_fitness: float, rejected: int = 0) -> dict[str, Any]:
    """
    Return the fields of a NeatFitnessRecord message.

    Fields (all but ``stamp``) of a NeatFitnessRecord for an
    :class:`~..adapt.neat.r2r.EvaluationRecord`.
    """
    return {
        "robot": rec.robot,
        "evaluation": int(evaluation),
        "generation": int(rec.generation),
        "individual": int(rec.individual),
        "genome_key": int(rec.genome_key),
        "fitness": float(rec.fitness),
        "nodes": int(rec.nodes),
        "connections": int(rec.connections),
        "species": int(rec.species),
        "received": bool(rec.received),
        "max_fitness": float(max_fitness),
        "rejected_messages": int(rejected),
    }


def genome_fields(rec, array=list) -> dict[str, Any]:
    """
    Return the fields of a NeatGenome message.

    Fields (all but ``stamp``) of a NeatGenome for an :class:`~..adapt.neat.r2r.ExchangeRecord`.
    """
    g = rec.genome or {"key": -1, "nodes": [], "connections": []}
    nodes, conns = g["nodes"], g["connections"]
    i64 = (lambda v: array(np.asarray(v, dtype=np.int64))) if array is not list else list
    f64 = (lambda v: array(np.asarray(v, dtype=np.float64))) if array is not list else list
    b = (lambda v: array(np.asarray(v, dtype=bool))) if array is not list else list
    return {
        "sender": rec.sender,
        "receiver": rec.receiver,
        "generation": int(rec.generation),
        "fitness": float(rec.fitness),
        "replaced_fitness": float(rec.replaced_fitness),
        "accepted": bool(rec.accepted),
        "reason": str(rec.reason),
        "genome_key": int(g["key"]),
        "node_keys": i64([n["key"] for n in nodes]),
        "node_bias": f64([n["bias"] for n in nodes]),
        "node_response": f64([n["response"] for n in nodes]),
        "node_activation": [str(n["activation"]) for n in nodes],
        "node_aggregation": [str(n["aggregation"]) for n in nodes],
        "conn_in": i64([c["in"] for c in conns]),
        "conn_out": i64([c["out"] for c in conns]),
        "conn_innovation": i64([c["innovation"] for c in conns]),
        "conn_weight": f64([c["weight"] for c in conns]),
        "conn_enabled": b([c["enabled"] for c in conns]),
        "chromosome": i64(g.get("chromosome", [])),
    }


def genome_dict_from_msg(msg) -> dict:
    """Return the genome dict (serialize format) a NeatGenome message carries."""
    return {
        "key": int(msg.genome_key),
        "nodes": [
            {
                "key": int(k),
                "bias": float(bi),
                "response": float(r),
                "activation": str(a),
                "aggregation": str(ag),
            }
            for k, bi, r, a, ag in zip(
                msg.node_keys,
                msg.node_bias,
                msg.node_response,
                msg.node_activation,
                msg.node_aggregation,
            )
        ],
        "connections": [
            {
                "in": int(i),
                "out": int(o),
                "innovation": int(n),
                "weight": float(w),
                "enabled": bool(e),
            }
            for i, o, n, w, e in zip(
                msg.conn_in, msg.conn_out, msg.conn_innovation, msg.conn_weight, msg.conn_enabled
            )
        ],
        "chromosome": [int(e) for e in getattr(msg, "chromosome", [])],
    }


# --------------------------------------------------------------------------------------------
# writer


_FITNESS_LAYOUTS: dict = {}


def _fitness_layout(name_bytes: int) -> struct.Struct:
    """
    Return the CDR layout of a NeatFitnessRecord whose robot name has ``name_bytes`` bytes.

    Little-endian CDR: a 4-byte encapsulation header, then every field at a multiple of its own
    size counted from the end of the header (the string: a uint32 length with its NUL, the bytes,
    the NUL).
    """
    layout = _FITNESS_LAYOUTS.get(name_bytes)
    if layout is None:
        fmt, off = ["<4s"], 0
        for code, size in (("i", 4), ("I", 4), ("I", 4), (f"{name_bytes + 1}s", 1), ("I", 4),
                           ("I", 4), ("I", 4), ("q", 8), ("d", 8), ("I", 4), ("I", 4), ("i", 4),
                           ("?", 1), ("d", 8), ("I", 4)):  # fmt: skip
            pad = -off % size
            fmt.append("x" * pad + code)
            off += pad + (name_bytes + 1 if code.endswith("s") else size)
        layout = _FITNESS_LAYOUTS[name_bytes] = struct.Struct("".join(fmt))
    return layout


def fitness_cdr(rec, evaluation: int, t_ns: int, max_fitness: float, rejected: int = 0) -> bytes:
    """
    Return the CDR bytes of :func:`fitness_fields`'s message stamped ``t_ns``.

    What rosbags' ``serialize_cdr`` makes of it, byte for byte (tested), without building the
    message object: a run writes 20 000 of them, and the generic path cost about 30 us each.
    """
    name = rec.robot.encode()
    return _fitness_layout(len(name)).pack(
        b"\x00\x01\x00\x00",
        t_ns // 1_000_000_000,
        t_ns % 1_000_000_000,
        len(name) + 1,
        name,
        int(evaluation),
        int(rec.generation),
        int(rec.individual),
        int(rec.genome_key),
        float(rec.fitness),
        int(rec.nodes),
        int(rec.connections),
        int(rec.species),
        bool(rec.received),
        float(max_fitness),
        int(rejected),
    )


class NeatBagWriter:
    """
    Writes one seed-001 run.

    A :class:`~thymio_adapt.bags.bagio.BagRecorder` underneath: ``with``, always closed.
    """

    def __init__(self, path: str | Path, config_yaml: str, meta: dict | None = None):
        self.recorder = BagRecorder(path, config_yaml)
        self.meta = meta or {}

    def __enter__(self):
        self.recorder.open()
        text = yaml.safe_dump(self.meta, sort_keys=True)
        self._write(META_TOPIC, typestore().types[STRING_TYPE](data=text), 0)
        return self

    def __exit__(self, *exc):
        self.recorder.close()
        return False

    def _write(self, topic, msg, t_ns):
        from thymio_adapt.bags.bagio import serialize

        self.recorder.write_raw(topic, msg.__msgtype__, serialize(msg), t_ns)

    def write_fitness(
        self, rec, evaluation: int, stamp: float, max_fitness: float, rejected: int = 0
    ) -> None:
        """Append one evaluation's NeatFitnessRecord (packed by :func:`fitness_cdr`)."""
        t_ns = seconds_to_ns(stamp)
        self.recorder.write_raw(
            names.fitness_topic(rec.robot),
            FITNESS_TYPE,
            fitness_cdr(rec, evaluation, t_ns, max_fitness, rejected),
            t_ns,
        )

    def write_exchange(self, rec, stamp: float) -> None:
        T = typestore().types[GENOME_TYPE]
        t_ns = seconds_to_ns(stamp)
        self._write(
            GENOME_TOPIC, T(stamp=_time_msg(t_ns), **genome_fields(rec, array=lambda a: a)), t_ns
        )


# --------------------------------------------------------------------------------------------
# reader


@dataclass
class NeatRunData:
    """
    Everything a seed-001 bag holds.

    The config (raw mapping and YAML), per-evaluation fitness as a structured numpy array (robot
    index, evaluation, generation, individual, fitness, nodes, connections, species, received),
    robot names, the exchanges (dicts) and, for a bag whose writer died, how it was recovered
    (:func:`~thymio_adapt.bags.scan.scan_bag`).
    """

    path: Path
    config: dict[str, Any]
    config_yaml: str
    robots: list[str]
    fitness: np.ndarray
    exchanges: list[dict] = field(default_factory=list)
    meta: dict[str, Any] = field(
        default_factory=dict
    )  # config_id, design, generations, neat INI, ...
    recovered: str | None = None


FITNESS_DTYPE = np.dtype(
    [
        ("robot", np.int32),
        ("evaluation", np.int64),
        ("generation", np.int64),
        ("individual", np.int64),
        ("fitness", np.float64),
        ("nodes", np.int64),
        ("connections", np.int64),
        ("species", np.int64),
        ("received", np.bool_),
        ("stamp", np.float64),
    ]
)


def is_neat_bag(path: str | Path) -> bool:
    """Whether the bag's metadata lists a NeatFitnessRecord topic (cheap: reads metadata.yaml)."""
    meta = Path(path) / "metadata.yaml"
    try:  # bytes: a metadata.yaml of random bytes is simply not a seed-001 bag
        with open(meta, "rb") as f:
            return FITNESS_TYPE.encode() in f.read(MAX_BYTES + 1)
    except OSError:
        return False


def read_neat_run(path: str | Path) -> NeatRunData:
    """Read one seed-001 bag (BagReadError, starting with the path, when it cannot be read)."""
    from thymio_adapt.bags.scan import earliest_config, scan_bag

    path = Path(path)
    configs: list[tuple[int, str]] = []
    meta_text: list[str] = []
    rows: list[tuple] = []
    exchanges: list[dict] = []

    def take(topic, msgtype, t_ns, raw, deserialize):
        if msgtype == STRING_TYPE and topic == CONFIG_TOPIC:
            configs.append((t_ns, str(deserialize(raw, STRING_TYPE).data)))
        elif msgtype == STRING_TYPE and topic == META_TOPIC:
            meta_text[:] = [str(deserialize(raw, STRING_TYPE).data)]
        elif msgtype == FITNESS_TYPE:
            m = deserialize(raw, FITNESS_TYPE)
            rows.append(
                (
                    str(m.robot),
                    int(m.evaluation),
                    int(m.generation),
                    int(m.individual),
                    float(m.fitness),
                    int(m.nodes),
                    int(m.connections),
                    int(m.species),
                    bool(m.received),
                    _time_seconds(m.stamp),
                )
            )
        elif msgtype == GENOME_TYPE:
            m = deserialize(raw, GENOME_TYPE)
            exchanges.append(
                {
                    "stamp": _time_seconds(m.stamp),
                    "sender": str(m.sender),
                    "receiver": str(m.receiver),
                    "generation": int(m.generation),
                    "fitness": float(m.fitness),
                    "replaced_fitness": float(m.replaced_fitness),
                    "accepted": bool(m.accepted),
                    "reason": str(m.reason),
                    "genome": genome_dict_from_msg(m),
                }
            )

    def restart():
        for kept in (configs, meta_text, rows, exchanges):
            kept.clear()

    recovered = scan_bag(path, take, restart)
    text = earliest_config(path, configs)
    try:
        data = load_text(text) or {}
        meta = load_text(meta_text[0]) if meta_text else {}
    except YamlError as exc:
        raise BagReadError(f"{path}: the {CONFIG_TOPIC} or {META_TOPIC} message: {exc}") from None
    if not isinstance(data, dict):
        raise BagReadError(f"{path}: the {CONFIG_TOPIC} message is not a YAML mapping")
    robots = sorted({r[0] for r in rows}, key=names.natural_key)
    index = {r: i for i, r in enumerate(robots)}
    arr = np.array([(index[r[0]],) + r[1:] for r in rows], dtype=FITNESS_DTYPE)
    arr = np.sort(arr, order=["robot", "evaluation"]) if arr.size else arr
    exchanges.sort(key=lambda e: (e["generation"], names.natural_key(e["receiver"])))
    return NeatRunData(
        path, data, text, robots, arr, exchanges, meta if isinstance(meta, dict) else {}, recovered
    )


__all__ = [
    "FITNESS_DTYPE",
    "FITNESS_TYPE",
    "GENOME_TOPIC",
    "GENOME_TYPE",
    "META_TOPIC",
    "NeatBagWriter",
    "NeatRunData",
    "fitness_fields",
    "genome_dict_from_msg",
    "genome_fields",
    "is_neat_bag",
    "read_neat_run",
]
