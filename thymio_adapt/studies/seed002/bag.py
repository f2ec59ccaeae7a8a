"""
Seed-002 (DLES) runs as rosbag2 (MCAP) bags, written and read with ``rosbags`` (no rclpy).

One bag = one repetition, on the machinery of :mod:`thymio_adapt.bags.bagio` (its typestore,
recorder and errors):

=========================  ============================================  ===================
topic                      type                                          content
=========================  ============================================  ===================
``/experiment/config``     ``std_msgs/msg/String``                       experiment YAML
``/dles/evaluation``       ``thymio_adapt_msgs/msg/DlesEvaluation``      each evaluation
``/dles/generation_best``  ``thymio_adapt_msgs/msg/DlesGenerationBest``  each generation end
``/dles/best_controller``  ``std_msgs/msg/String``                       its best's controller
=========================  ============================================  ===================

``/dles/best_controller`` holds, for each generation end, the controller CPPN whose evaluation
gave the best's assigned fitness (JSON ``{"sequence", "outer_generation", "individual",
"fitness", "controller"}``, same ``sequence`` and time as its DlesGenerationBest): the genome's
own for evolution only, the best learned one for Lamarckian and Baldwinian -- a Baldwinian genome
keeps its inherited controller, so its genome alone cannot replay the fitness it was assigned.
(AREFramework logs the learned controller genome of each body likewise,
``experiments/mnipes_v2/MNIPESLoggings.cpp:48-54``.) It is a topic of its own so that
DlesGenerationBest (and the ROS node's messages) stay as they are; a bag without it reads back
with ``controller`` None.

Every record carries ``sequence``, its index in the run's record stream (evaluations and
generation ends share one counter); the bag timestamp is the logical clock ``(sequence + 1) ms``
(runs are deterministic, so are their bags). The same field mapping (:func:`evaluation_fields`,
:func:`best_fields`) serves the ROS node's rclpy messages.

Records are written duck-typed (anything with the fields of ``adapt.dles.DlesEvaluation`` /
``DlesGenerationBest``) and read back as plain field mappings (:func:`read_dles_bag`); the typed
records and the validated configuration come from
:func:`thymio_adapt.studies.seed002.load.read_dles_run`. May import what
:mod:`thymio_adapt.bags.bagio` may, and ``robots`` (the descriptor code); never ``adapt``.
"""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from thymio_adapt.bags.bagio import (
    CONFIG_TOPIC,
    STRING_TYPE,
    BagReadError,
    BagRecorder,
    _time_msg,
    find_bags,
    serialize,
    typestore,
)
from thymio_adapt.config.safe_yaml import load_file

EVALUATION_TOPIC = "/dles/evaluation"
BEST_TOPIC = "/dles/generation_best"
EVALUATION_TYPE = "thymio_adapt_msgs/msg/DlesEvaluation"
BEST_TYPE = "thymio_adapt_msgs/msg/DlesGenerationBest"
CONTROLLER_TOPIC = "/dles/best_controller"
OUTER = -1  # DlesEvaluation.OUTER: the outer loop's own evaluation
#: bag time per record [ns] (logical clock)
RECORD_NS = 1_000_000
#: a run still being written keeps its bag under a folder ending in this (readers skip it)
WORK_SUFFIX = ".work"


def record_t_ns(sequence: int) -> int:
    return (int(sequence) + 1) * RECORD_NS


# --------------------------------------------------------------------------------------------
# records <-> message fields (shared with node.py)


def _shared_fields(rec, experiment: str, sequence: int, array) -> dict[str, Any]:
    """Return the fields both DLES messages have (all but ``inner_generation`` and ``stamp``)."""
    from thymio_adapt.robots.modular.body import descriptor_code

    return {
        "experiment": experiment,
        "variant": rec.variant,
        "sequence": int(sequence),
        "outer_generation": int(rec.outer_generation),
        "individual": int(rec.individual),
        "fitness": float(rec.fitness),
        "descriptor": array([int(c) for c in rec.descriptor]),
        "code": descriptor_code(rec.descriptor),
    }


def evaluation_fields(rec, experiment: str, sequence: int, array=list) -> dict[str, Any]:
    """Fields (all but ``stamp``) of a DlesEvaluation message for a ``DlesEvaluation`` record."""
    fields = _shared_fields(rec, experiment, sequence, array)
    fields["inner_generation"] = (
        OUTER if rec.inner_generation is None else int(rec.inner_generation)
    )
    fields["reason"] = str(rec.reason)
    return fields


def best_fields(rec, experiment: str, sequence: int, array=list) -> dict[str, Any]:
    """
    Return the fields of a DlesGenerationBest message.

    Fields (all but ``stamp``) of a DlesGenerationBest message for a ``DlesGenerationBest`` record.
    """
    names = [str(n) for n, _ in rec.reasons]
    counts = [int(c) for _, c in rec.reasons]
    return {
        **_shared_fields(rec, experiment, sequence, array),
        "genome_json": json.dumps(rec.genome, sort_keys=True),
        "diversity": float(rec.diversity),
        "mean_fitness": float(rec.mean_fitness),
        "reason_names": names,
        "reason_counts": array(counts) if array is not list else counts,
        "overwritten": int(rec.overwritten),
    }


def _is_best(rec) -> bool:
    return hasattr(rec, "genome")


def evaluation_dict(msg) -> dict[str, Any]:
    """
    Return the fields of a DlesEvaluation message as a record mapping.

    The fields of a DlesEvaluation message as a record mapping (``inner_generation`` None for the
    outer evaluation), without ``stamp``, ``sequence``, ``experiment`` and ``code``.
    """
    inner = int(msg.inner_generation)
    return {
        "outer_generation": int(msg.outer_generation),
        "individual": int(msg.individual),
        "inner_generation": None if inner < 0 else inner,
        "fitness": float(msg.fitness),
        "descriptor": tuple(int(c) for c in msg.descriptor),
        "variant": str(msg.variant),
        "reason": str(msg.reason),
    }


#: a genome or controller JSON longer than this is refused (a generation best is a few kB)
MAX_JSON = 4_000_000
#: what a hostile JSON record raises: it is left out and counted, the rest of the bag is read
_JSON_ERRORS = (ValueError, TypeError, KeyError, RecursionError, OverflowError)


def _json(text: str):
    """``json.loads`` of a record's JSON text, at most :data:`MAX_JSON` characters."""
    if len(text) > MAX_JSON:
        raise ValueError(f"JSON of {len(text)} characters (at most {MAX_JSON})")
    return json.loads(text)


def best_dict(msg) -> dict[str, Any]:
    """Return the fields of a DlesGenerationBest message as a record mapping (genome parsed)."""
    return {
        "outer_generation": int(msg.outer_generation),
        "individual": int(msg.individual),
        "fitness": float(msg.fitness),
        "descriptor": tuple(int(c) for c in msg.descriptor),
        "variant": str(msg.variant),
        "genome": _json(msg.genome_json),
        "diversity": float(msg.diversity),
        "mean_fitness": float(msg.mean_fitness),
        "reasons": tuple((str(n), int(c)) for n, c in zip(msg.reason_names, msg.reason_counts)),
        "overwritten": int(msg.overwritten),
    }


def to_msg(rec, experiment: str, sequence: int):
    """Return the rosbags typestore message of a DLES record."""
    is_eval = not _is_best(rec)
    T = typestore().types[EVALUATION_TYPE if is_eval else BEST_TYPE]
    fields_of = evaluation_fields if is_eval else best_fields
    kw = fields_of(rec, experiment, sequence, array=lambda v: np.asarray(v, dtype=np.uint32))
    kw["descriptor"] = np.asarray(kw["descriptor"], dtype=np.uint8)
    return T(stamp=_time_msg(record_t_ns(sequence)), **kw)


# --------------------------------------------------------------------------------------------
# writer


class DlesBagWriter:
    """
    Writes one DLES run.

    A :class:`~thymio_adapt.bags.bagio.BagRecorder` underneath; same lifecycle: ``with``, always
    closed cleanly. ``write(record, sequence)`` appends a DlesEvaluation or DlesGenerationBest
    record.
    """

    def __init__(self, path: str | Path, config_yaml: str, experiment: str):
        self.recorder = BagRecorder(path, config_yaml)
        self.experiment = experiment
        self.path = Path(path)

    def __enter__(self) -> "DlesBagWriter":
        self.recorder.open()
        return self

    def __exit__(self, *exc) -> bool:
        self.close()
        return False

    def open(self) -> "DlesBagWriter":  # noqa: A003 (a writer opens, as io's do)
        self.recorder.open()
        return self

    def close(self) -> None:
        self.recorder.close()

    def write(self, rec, sequence: int) -> None:
        msg = to_msg(rec, self.experiment, sequence)
        topic = EVALUATION_TOPIC if msg.__msgtype__ == EVALUATION_TYPE else BEST_TOPIC
        self.recorder.write_raw(topic, msg.__msgtype__, serialize(msg), record_t_ns(sequence))
        if topic == BEST_TOPIC and getattr(rec, "controller", None) is not None:
            text = controller_json(rec, sequence)
            String = typestore().types[STRING_TYPE]
            self.recorder.write_raw(
                CONTROLLER_TOPIC, STRING_TYPE, serialize(String(data=text)), record_t_ns(sequence)
            )


def controller_json(rec, sequence: int) -> str:
    """Return the ``/dles/best_controller`` text of a ``DlesGenerationBest`` record."""
    return json.dumps(
        {
            "sequence": int(sequence),
            "outer_generation": int(rec.outer_generation),
            "individual": int(rec.individual),
            "fitness": float(rec.fitness),
            "controller": rec.controller,
        },
        sort_keys=True,
    )


# --------------------------------------------------------------------------------------------
# reader


@dataclass
class DlesBagContent:
    """
    What one DLES bag holds, as plain data.

    The config YAML and the records' field mappings (:func:`evaluation_dict`, :func:`best_dict`),
    each list in record order (``sequence``).
    """

    path: Path
    config_yaml: str
    evaluations: list[dict[str, Any]] = field(default_factory=list)
    bests: list[dict[str, Any]] = field(default_factory=list)
    #: records left out because their JSON could not be read, by topic
    rejected: dict[str, int] = field(default_factory=dict)


def is_dles_bag(path: str | Path) -> bool:
    """Whether a bag holds seed-002 records (cheap: looks at metadata.yaml's topic list)."""
    p = Path(path)
    meta = p / "metadata.yaml" if p.is_dir() else None
    if meta is None or not meta.is_file():
        return False
    try:
        info = load_file(meta)["rosbag2_bagfile_information"]
        topics = {t["topic_metadata"]["name"] for t in info.get("topics_with_message_count", [])}
    except Exception:
        return False
    return EVALUATION_TOPIC in topics


def find_dles_bags(dirs: Iterable[str | Path] | str | Path) -> list[Path]:
    """DLES bags under ``dirs`` (recursively), skipping runs still being written (``*.work``)."""
    return [
        p
        for p in find_bags(dirs)
        if is_dles_bag(p) and not any(part.endswith(WORK_SUFFIX) for part in p.parts)
    ]


def bag_config_yaml(path: str | Path) -> str | None:
    """
    Return the configuration YAML a bag was recorded with (reads that topic only).

    None if unreadable.
    """
    from rosbags.highlevel import AnyReader

    try:
        with AnyReader([Path(path)], default_typestore=typestore()) as reader:
            conns = [
                c
                for c in reader.connections
                if c.topic == CONFIG_TOPIC and c.msgtype == STRING_TYPE
            ]
            for conn, _, raw in reader.messages(connections=conns):
                return str(reader.deserialize(raw, conn.msgtype).data)
    except Exception:
        return None
    return None


def read_dles_bag(path: str | Path) -> DlesBagContent:
    """
    Read one DLES bag.

    Raises :class:`~thymio_adapt.bags.bagio.BagReadError` (message starting with the path) when the
    bag is missing, broken, has no config message or no DLES records.
    """
    from thymio_adapt.bags.scan import earliest_config, scan_bag

    path = Path(path)
    configs: list[tuple[int, str]] = []
    evals: list[tuple[int, Any]] = []
    bests: list[tuple[int, Any]] = []
    controllers: dict[int, Any] = {}
    rejected: Counter[str] = Counter()

    def take(topic, msgtype, t_ns, raw, deserialize):
        if topic == CONFIG_TOPIC and msgtype == STRING_TYPE:
            configs.append((t_ns, str(deserialize(raw, msgtype).data)))
        elif topic == CONTROLLER_TOPIC and msgtype == STRING_TYPE:
            try:
                c = _json(str(deserialize(raw, msgtype).data))
                controllers[int(c["sequence"])] = c["controller"]
            except _JSON_ERRORS:
                rejected[topic] += 1
        elif msgtype == EVALUATION_TYPE:
            m = deserialize(raw, msgtype)
            evals.append((int(m.sequence), evaluation_dict(m)))
        elif msgtype == BEST_TYPE:
            m = deserialize(raw, msgtype)
            try:
                bests.append((int(m.sequence), best_dict(m)))
            except _JSON_ERRORS:
                rejected[topic] += 1

    def restart():
        for kept in (configs, evals, bests, controllers, rejected):
            kept.clear()

    scan_bag(path, take, restart)
    config_yaml = earliest_config(path, configs)
    if not evals:
        raise BagReadError(f"{path}: no {EVALUATION_TOPIC} records; not a seed-002 (DLES) run")
    evals.sort(key=lambda e: e[0])
    bests.sort(key=lambda b: b[0])
    for seq, b in bests:
        b["controller"] = controllers.get(seq)
    return DlesBagContent(path, config_yaml, [e for _, e in evals], [b for _, b in bests],
                          dict(rejected))


__all__ = [
    "BEST_TOPIC",
    "BEST_TYPE",
    "CONTROLLER_TOPIC",
    "DlesBagContent",
    "DlesBagWriter",
    "EVALUATION_TOPIC",
    "EVALUATION_TYPE",
    "bag_config_yaml",
    "best_dict",
    "best_fields",
    "controller_json",
    "evaluation_dict",
    "evaluation_fields",
    "find_dles_bags",
    "is_dles_bag",
    "read_dles_bag",
    "record_t_ns",
]
