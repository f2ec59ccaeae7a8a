"""
Write and read experiment runs as rosbag2 (MCAP) bags with ``rosbags`` (no rclpy needed).

One bag = one run (one repetition). Topics, the very ones the ROS graph publishes:

======================  =========================================  =======================
topic                   type                                       content
======================  =========================================  =======================
``/experiment/config``  ``std_msgs/msg/String``                    the config YAML, once
``/swarm/genome``       ``thymio_adapt_msgs/msg/Genome``           every genome broadcast
``/swarm/memome``       ``thymio_adapt_msgs/msg/Memome``           every memome broadcast
``/<robot>/fitness``    ``thymio_adapt_msgs/msg/FitnessRecord``    one per evaluation
======================  =========================================  =======================

Timestamps: a record's ``stamp`` (seconds, sim time) becomes the message's ``stamp`` field
(``builtin_interfaces/Time``); the bag timestamp is the run's start (``start_ns``, wall time) plus
``round(stamp * 1e9)`` (must be >= 0), so players show when the run happened. The config message
is at ``config_t_ns`` (default 0) after the start. Metadata: ``ros_distro: jazzy``, each topic's
offered QoS (:func:`offered_qos`), and the run's provenance in ``custom_data``
(:func:`bag_provenance`). ``rosbags`` does not require
monotone timestamps: messages may be written in any order, the MCAP chunk index sorts them on
reading (as long as the bag was closed, which :class:`BagRecorder` always does, also after an
exception). The reader never relies on order anyway: it sorts the records itself.

May import numpy, yaml, rosbags, the config, :mod:`thymio_adapt.names`,
:mod:`thymio_adapt.records`, :mod:`thymio_adapt.provenance` and :mod:`.convert`; never ``ros``.
"""

from __future__ import annotations

import contextlib
import functools
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from thymio_adapt import names
from thymio_adapt.config import ConfigError, ExperimentConfig, config_from_dict
from thymio_adapt.config.safe_yaml import YamlError, load_file, load_text
from thymio_adapt.names import (  # noqa: F401  (re-exported for readers of bags)
    fitness_topic,
    natural_key,
)
from thymio_adapt.records import FitnessRecord, GenomeBroadcast, MemomeBroadcast, ParamChange
from thymio_adapt.bags.convert import message_fields, record_from_message, seconds_to_ns

MSG_PACKAGE = "thymio_adapt_msgs"
GENOME_TYPE = f"{MSG_PACKAGE}/msg/Genome"
MEMOME_TYPE = f"{MSG_PACKAGE}/msg/Memome"
FITNESS_TYPE = f"{MSG_PACKAGE}/msg/FitnessRecord"
STRING_TYPE = "std_msgs/msg/String"
MSG_NAMES = ("Genome", "Memome", "FitnessRecord")

GENOME_TOPIC = names.GENOME
MEMOME_TOPIC = names.MEMOME
CONFIG_TOPIC = names.CONFIG
PARAM_TOPIC = names.PARAM_CHANGES

#: rosbag2 metadata version written (9 = Jazzy).
BAG_VERSION = 9
#: ``ros_distro`` written in the metadata (rosbags writes its own name there)
ROS_DISTRO = "jazzy"


def offered_qos(topic: str) -> tuple[str, str, int]:
    """
    Return the QoS (reliability, durability, depth) the graph offers on ``topic``.

    (reliability, durability, depth) the graph offers on ``topic`` (:mod:`thymio_adapt.ros.topics`;
    a test keeps the two in step): recorded in the bag, so a replay offers the same -- the
    transient-local fitness topic replays as transient-local.
    """
    if topic == CONFIG_TOPIC or topic == "/tf_static" or topic.endswith("/robot_description"):
        return "RELIABLE", "TRANSIENT_LOCAL", 1
    if topic in (GENOME_TOPIC, MEMOME_TOPIC):
        return "RELIABLE", "VOLATILE", 1000
    if topic.endswith("/" + names.FITNESS):
        return "RELIABLE", "TRANSIENT_LOCAL", 10000
    if topic in (names.CLOCK, "/" + names.PROXIMITY_RAW) or topic.endswith(
        "/" + names.PROXIMITY_RAW
    ):
        return "RELIABLE", "VOLATILE", 50
    if topic == "/tf":
        return "RELIABLE", "VOLATILE", 100
    return "RELIABLE", "VOLATILE", 10


def _qos_profiles(topic: str) -> list:
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )

    reliability, durability, depth = offered_qos(topic)
    infinite = QosTime(9223372036, 854775807)  # rmw's "no deadline / lifespan / lease"
    return [
        Qos(
            QosHistory.KEEP_LAST,
            depth,
            QosReliability[reliability],
            QosDurability[durability],
            infinite,
            infinite,
            QosLiveliness.AUTOMATIC,
            infinite,
            False,
        )
    ]


class BagError(Exception):
    """Base class of bag problems."""


class BagReadError(BagError):
    """
    A bag that cannot be read (missing, truncated, broken, or without a config message).

    The message always starts with the offending path.
    """


def msg_dir() -> Path:
    """
    Directory holding Genome.msg, Memome.msg and FitnessRecord.msg.

    Looks in the package (``thymio_adapt/msg``, the copy shipped in a wheel) first, then in the
    source tree (``thymio_adapt/../msg_defs/msg``).
    """
    package = Path(__file__).resolve().parent.parent
    candidates = (package / "msg", package.parent / "msg_defs" / "msg")
    for cand in candidates:
        if all((cand / f"{name}.msg").is_file() for name in MSG_NAMES):
            return cand
    raise BagError(
        "message definitions not found; looked for "
        + ", ".join(f"{n}.msg" for n in MSG_NAMES)
        + " in "
        + " and ".join(str(c) for c in candidates)
    )


def _base_store():
    from rosbags.typesys import Stores, get_typestore

    store = getattr(Stores, "ROS2_JAZZY", None) or Stores.ROS2_HUMBLE
    return get_typestore(store)


@functools.lru_cache(maxsize=1)
def typestore():
    """Return the Jazzy typestore with every ``thymio_adapt_msgs`` type registered (cached)."""
    from rosbags.typesys import get_types_from_msg

    store = _base_store()
    directory = msg_dir()
    types: dict[str, Any] = {}
    for path in sorted(directory.glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), f"{MSG_PACKAGE}/msg/{path.stem}"))
    store.register(types)
    return store


# --------------------------------------------------------------------------------------------
# conversion records <-> messages


def _time_msg(t_ns: int):
    Time = typestore().types["builtin_interfaces/msg/Time"]
    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


def _time_seconds(t) -> float:
    return (int(t.sec) * 1_000_000_000 + int(t.nanosec)) / 1e9


_TYPES = {GenomeBroadcast: GENOME_TYPE, MemomeBroadcast: MEMOME_TYPE, FitnessRecord: FITNESS_TYPE}


def _to_msg(rec):
    T = typestore().types[_TYPES[type(rec)]]
    return T(stamp=_time_msg(seconds_to_ns(rec.stamp)), **message_fields(rec, sequence=np.array))


def genome_to_msg(rec: GenomeBroadcast):
    return _to_msg(rec)


def memome_to_msg(rec: MemomeBroadcast):
    return _to_msg(rec)


def fitness_to_msg(rec: FitnessRecord):
    return _to_msg(rec)


def genome_from_msg(msg) -> GenomeBroadcast:
    return record_from_message(GenomeBroadcast, msg, _time_seconds(msg.stamp))


def memome_from_msg(msg) -> MemomeBroadcast:
    return record_from_message(MemomeBroadcast, msg, _time_seconds(msg.stamp))


def fitness_from_msg(msg) -> FitnessRecord:
    return record_from_message(FitnessRecord, msg, _time_seconds(msg.stamp))


def serialize(msg) -> bytes:
    """CDR bytes of a typestore message (what an rclpy raw subscription would deliver)."""
    return bytes(typestore().serialize_cdr(msg, msg.__msgtype__))


# --------------------------------------------------------------------------------------------
# writer


def _with_distro(metadata: str) -> str:
    """rosbag2 metadata YAML with ``ros_distro: jazzy`` (rosbags writes ``rosbags``)."""
    return metadata.replace("ros_distro: rosbags", f"ros_distro: {ROS_DISTRO}")


def bag_provenance(path: str | Path) -> dict[str, str]:
    """
    Return the provenance a bag's metadata carries.

    :mod:`thymio_adapt.provenance`; {} if none.
    """
    from thymio_adapt.provenance import from_custom_data

    path = Path(path)
    meta = path / "metadata.yaml" if path.is_dir() else path.with_name("metadata.yaml")
    if not meta.is_file():
        return {}
    try:
        data = load_file(meta)
    except YamlError as exc:
        raise BagReadError(f"{path}: unreadable metadata.yaml: {exc}") from None
    info = data.get("rosbag2_bagfile_information") if isinstance(data, dict) else None
    return from_custom_data(info.get("custom_data") if isinstance(info, dict) else None)


class BagRecorder:
    """
    Context manager writing one run to a new MCAP rosbag2 directory ``path``.

    ``path`` must not exist yet (rosbags never overwrites). The config YAML is written first on
    ``/experiment/config`` at ``config_t_ns``. On leaving the ``with`` block the bag is always
    closed properly (index + metadata.yaml), also when an exception is propagating, so everything
    written so far stays readable. Without ``with``, call :meth:`open` (or just write: the first
    write opens the bag) and :meth:`close` (idempotent; a bag is finished only by close, a killed
    process leaves an unreadable MCAP without index). Writing is serialised by a lock, so ROS
    callbacks from several threads may share one recorder.
    """

    def __init__(
        self,
        path: str | Path,
        config_yaml: str,
        *,
        config_t_ns: int = 0,
        start_ns: int | None = None,
        provenance: dict[str, str] | None = None,
    ) -> None:
        """
        Open the bag writer.

        ``start_ns``: wall time [ns since the epoch] the run's time 0 maps to in the bag's
        timestamps (default: now), so a player shows when the run happened, not 1970; the messages'
        own ``stamp`` fields stay in run time. ``provenance``: written to the bag's ``custom_data``
        (default: :func:`thymio_adapt.provenance.provenance` of this process).
        """
        import time

        from thymio_adapt.provenance import provenance as _provenance

        if not isinstance(config_yaml, str):
            raise TypeError(
                f"config_yaml must be the YAML text (str), got {type(config_yaml).__name__}"
            )
        self.path = Path(path)
        self.config_yaml = config_yaml
        self.config_t_ns = int(config_t_ns)
        self.start_ns = time.time_ns() if start_ns is None else int(start_ns)
        self.provenance = dict(provenance) if provenance is not None else _provenance()
        self.provenance.setdefault("start_ns", str(self.start_ns))
        self._writer = None
        self._connections: dict[tuple[str, str], Any] = {}
        self._lock = threading.Lock()
        self._open_lock = threading.Lock()
        self._opened = False
        self.message_count = 0
        #: the live parameter changes written (also put in the metadata at close)
        self.param_changes: list = []
        #: why the run's messages may not all be genuine (:mod:`thymio_adapt.ros.writer_audit`);
        #: put in the metadata at close as provenance ``tainted`` when not empty
        self.tainted = ""
        #: why the same seed may give another run (provenance ``not_reproducible``)
        self.not_reproducible = ""

    # -- lifecycle
    def open(self) -> "BagRecorder":  # noqa: A003 (a writer opens, as io's do)
        from rosbags.rosbag2 import StoragePlugin, WriterError

        from thymio_adapt.bags.mcap_storage import BagWriter

        if self._writer is not None:
            raise BagError(f"{self.path}: recorder already open")
        try:
            writer = BagWriter(self.path, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP)
            writer.open()
        except WriterError as exc:
            raise BagError(f"{self.path}: cannot create bag: {exc}") from None
        from thymio_adapt.provenance import to_custom_data

        for key, value in to_custom_data(self.provenance).items():
            writer.set_custom_data(key, value)
        storage_close = writer.storage.close

        def close_with_distro(version, metadata: str):  # the metadata record inside the MCAP
            storage_close(version, _with_distro(metadata))

        writer.storage.close = close_with_distro
        self._writer = writer
        self._opened = True
        String = typestore().types[STRING_TYPE]
        self._write_msg(CONFIG_TOPIC, String(data=self.config_yaml), self.config_t_ns)
        return self

    def close(self) -> None:
        with self._lock:
            writer, self._writer = self._writer, None
            if writer is None:
                return
            if self.param_changes:  # the live changes in the metadata too (rerun reads either)
                import json

                writer.set_custom_data(
                    "thymio_adapt.param_changes",
                    json.dumps([json.loads(c.to_json()) for c in self.param_changes]),
                )
            remarks = {"tainted": self.tainted, "not_reproducible": self.not_reproducible}
            for key, text in remarks.items():
                if text:
                    writer.set_custom_data(f"thymio_adapt.{key}", text[:4000])
            try:
                writer.close()
            except BaseException:
                with contextlib.suppress(Exception):
                    writer.abort()
                raise
            meta = self.path / "metadata.yaml"
            meta.write_text(_with_distro(meta.read_text()))

    @property
    def is_open(self) -> bool:
        return self._writer is not None

    def __enter__(self) -> "BagRecorder":
        return self.open()

    def __exit__(self, exc_type, exc, tb) -> bool:
        # Close (not abort) also on errors: the data written so far is kept and indexed.
        self.close()
        return False

    # -- writing
    def _connection(self, topic: str, msgtype: str):
        key = (topic, msgtype)
        conn = self._connections.get(key)
        if conn is None:
            ts = typestore()
            if msgtype not in ts.types:
                raise BagError(
                    f"{self.path}: unknown message type {msgtype!r} for topic {topic!r}"
                )
            conn = self._writer.add_connection(
                topic, msgtype, typestore=ts, offered_qos_profiles=_qos_profiles(topic)
            )
            self._connections[key] = conn
        return conn

    def write_raw(self, topic: str, msgtype: str, cdr: bytes, t_ns: int) -> None:
        """
        Append already-serialised CDR (e.g. from an rclpy raw subscription) at ``t_ns``.

        ``msgtype`` is the full name, e.g. ``thymio_adapt_msgs/msg/Genome``; it must be known to
        :func:`typestore` (the three thymio types or any standard Jazzy type). Connections are
        added on first use.
        """
        t_ns = int(t_ns)
        if t_ns < 0:
            raise ValueError(f"timestamp {t_ns} ns must be >= 0")
        if not self._opened:  # first write without ``with``/open(): open lazily
            with self._open_lock:
                if not self._opened:
                    self.open()
        with self._lock:
            if self._writer is None:
                raise BagError(f"{self.path}: recorder is not open (already closed)")
            conn = self._connection(topic, msgtype)
            self._writer.write(conn, self.start_ns + t_ns, bytes(cdr))  # run time -> wall time
            self.message_count += 1

    def flush(self) -> int:
        """
        Make everything written so far durable.

        Close the pending MCAP chunk (a complete, indexed record in the file) and push it to the
        disk (fsync). A writer killed later loses only what came after; :func:`read_run` recovers
        the complete chunks. Returns the file's size. OSError (disk full, file size limit)
        propagates: the caller stops the run.
        """
        import os

        with self._lock:
            storage = getattr(self._writer, "storage", None) if self._writer is not None else None
            if storage is None:
                return 0
            if storage.chunk.bio.tell():
                storage.close_chunk()
            storage.bio.flush()
            os.fsync(storage.bio.fileno())
            return storage.bio.tell()

    def abort(self) -> None:
        """
        Give up a writer whose disk failed.

        Release the file without writing more (what was flushed stays recoverable).
        """
        with self._lock:
            writer, self._writer = self._writer, None
            storage = getattr(writer, "storage", None)
            bio = getattr(storage, "bio", None)
            if bio is not None:
                with contextlib.suppress(Exception):
                    bio.close()

    def _write_msg(self, topic: str, msg, t_ns: int) -> None:
        self.write_raw(topic, msg.__msgtype__, serialize(msg), t_ns)

    def write_genome(self, rec: GenomeBroadcast) -> None:
        self._write_msg(GENOME_TOPIC, genome_to_msg(rec), seconds_to_ns(rec.stamp))

    def write_memome(self, rec: MemomeBroadcast) -> None:
        self._write_msg(MEMOME_TOPIC, memome_to_msg(rec), seconds_to_ns(rec.stamp))

    def write_fitness(self, rec: FitnessRecord) -> None:
        self._write_msg(fitness_topic(rec.robot), fitness_to_msg(rec), seconds_to_ns(rec.stamp))

    def write_param_change(self, change) -> None:
        """Record a live parameter change (:class:`thymio_adapt.adapt.live.ParamChange`)."""
        String = typestore().types[STRING_TYPE]
        self._write_msg(PARAM_TOPIC, String(data=change.to_json()), seconds_to_ns(change.stamp))
        self.param_changes.append(change)


# --------------------------------------------------------------------------------------------
# reader


@dataclass
class RunData:
    """
    Everything one bag holds.

    ``config`` is an :class:`ExperimentConfig`, or the raw mapping when the recorded YAML no
    longer validates (then ``config_error`` says why). ``fitness`` is sorted by (robot, evaluation)
    with robot names in natural order; ``genomes``/``memomes`` by stamp (then sender).
    """

    path: Path
    config: ExperimentConfig | dict[str, Any]
    config_yaml: str
    fitness: list[FitnessRecord] = field(default_factory=list)
    genomes: list[GenomeBroadcast] = field(default_factory=list)
    memomes: list[MemomeBroadcast] = field(default_factory=list)
    config_error: str | None = None
    #: live parameter changes made during the run (:class:`thymio_adapt.adapt.live.ParamChange`)
    param_changes: list = field(default_factory=list)
    #: set when the bag's writer died: what was recovered (complete chunks only)
    recovered: str | None = None

    @property
    def robots(self) -> list[str]:
        return sorted({r.robot for r in self.fitness}, key=natural_key)


def _parse_config(path: Path, text: str) -> tuple[ExperimentConfig | dict[str, Any], str | None]:
    try:
        data = load_text(text)
    except YamlError as exc:
        raise BagReadError(f"{path}: the {CONFIG_TOPIC} message: {exc}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise BagReadError(f"{path}: the {CONFIG_TOPIC} message is not a YAML mapping")
    try:
        return config_from_dict(data, source=f"{path} {CONFIG_TOPIC}"), None
    except ConfigError as exc:
        return data, str(exc)


def read_run(path: str | Path) -> RunData:
    """
    Read one bag (rosbag2 directory or bare ``.mcap`` file) into a :class:`RunData`.

    Raises :class:`BagReadError` (message starting with the path) when the bag is missing,
    truncated or otherwise unreadable, or has no ``/experiment/config`` message. Unknown topics
    are ignored; when several config messages exist the earliest is used.
    """
    from thymio_adapt.bags.scan import earliest_config, scan_bag

    path = Path(path)
    configs: list[tuple[int, str]] = []
    fitness: list[FitnessRecord] = []
    genomes: list[GenomeBroadcast] = []
    memomes: list[MemomeBroadcast] = []
    changes: list = []

    def take(topic, msgtype, t_ns, raw, deserialize):
        if topic == CONFIG_TOPIC and msgtype == STRING_TYPE:
            configs.append((t_ns, str(deserialize(raw, msgtype).data)))
        elif topic == PARAM_TOPIC and msgtype == STRING_TYPE:
            changes.append(ParamChange.from_json(str(deserialize(raw, msgtype).data)))
        elif msgtype == GENOME_TYPE:
            genomes.append(genome_from_msg(deserialize(raw, msgtype)))
        elif msgtype == MEMOME_TYPE:
            memomes.append(memome_from_msg(deserialize(raw, msgtype)))
        elif msgtype == FITNESS_TYPE:
            fitness.append(fitness_from_msg(deserialize(raw, msgtype)))

    def restart():
        for kept in (configs, fitness, genomes, memomes, changes):
            kept.clear()

    recovered = scan_bag(path, take, restart)
    config_yaml = earliest_config(path, configs)
    config, config_error = _parse_config(path, config_yaml)
    fitness.sort(key=lambda r: (natural_key(r.robot), r.evaluation, r.stamp))
    genomes.sort(key=lambda g: (g.stamp, natural_key(g.sender), g.evaluation))
    memomes.sort(key=lambda m: (m.stamp, natural_key(m.sender), m.evaluation))
    return RunData(
        path=path,
        config=config,
        config_yaml=config_yaml,
        fitness=fitness,
        genomes=genomes,
        memomes=memomes,
        config_error=config_error,
        recovered=recovered,
        param_changes=sorted(changes, key=lambda c: (natural_key(c.robot), c.evaluation)),
    )


def find_bags(dirs: Iterable[str | Path]) -> list[Path]:
    """
    rosbag2 directories (with metadata.yaml) and bare ``.mcap`` files under ``dirs``, recursively.

    A path given directly may itself be a bag directory or an ``.mcap`` file. Files inside a bag
    directory are not reported separately. The result is sorted and free of duplicates. A path that
    does not exist raises FileNotFoundError.
    """
    found: dict[Path, Path] = {}

    def add(p: Path) -> None:
        found.setdefault(p.resolve(), p)

    def walk(d: Path) -> None:
        if (d / "metadata.yaml").is_file():
            add(d)
            return
        for child in sorted(d.iterdir()):
            if child.is_dir():
                walk(child)
            elif child.is_file() and child.suffix == ".mcap":
                add(child)

    if isinstance(dirs, (str, Path)):
        dirs = [dirs]
    for entry in dirs:
        p = Path(entry)
        if not p.exists():
            raise FileNotFoundError(f"{p}: no such file or directory")
        if p.is_dir():
            walk(p)
        elif p.suffix == ".mcap":
            add(p)
    return sorted(found.values(), key=lambda p: str(p))
