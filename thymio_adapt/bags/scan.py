"""
Walk every message of a bag once, for every study's reader: one set of checks, one recovery.

:func:`scan_bag` opens a rosbag2 directory or a bare ``.mcap`` file with rosbags' ``AnyReader``
and hands each message to the caller's ``take(topic, msgtype, t_ns, raw, deserialize)``. What a
reader of this project's bags must not trust is handled here, the same for every study:

- a missing path or a directory that is no rosbag2 bag is a :class:`~.bagio.BagReadError`;
- ``metadata.yaml`` is screened with the project's safe YAML loader first (rosbags parses it with
  plain PyYAML: aliases and size unbounded);
- a bag whose writer died (no ``metadata.yaml``, or a file rosbags cannot read) is recovered up to
  its last complete MCAP chunk (:mod:`.recover`): ``restart()`` drops what ``take`` kept so far,
  the recovered messages are handed over again (a message that does not deserialise is skipped),
  and the recovery is described on stderr and returned;
- a :class:`~.bagio.BagReadError` raised by ``take`` (the study's own judgement) passes through.

:func:`earliest_config` picks the ``/experiment/config`` text a run was recorded with.

May import the standard library, :mod:`.bagio` (its errors and type store), :mod:`.recover` and
the config's safe YAML loader.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from thymio_adapt.bags.bagio import CONFIG_TOPIC, BagReadError, typestore
from thymio_adapt.config.safe_yaml import YamlError, load_file

Deserialize = Callable[[bytes, str], Any]
Take = Callable[[str, str, int, bytes, Deserialize], None]


def _whole(path: Path, take: Take) -> None:
    from rosbags.highlevel import AnyReader

    with AnyReader([path], default_typestore=typestore()) as reader:
        for conn, t_ns, raw in reader.messages():
            take(conn.topic, conn.msgtype, t_ns, raw, reader.deserialize)


def _recover(path: Path, take: Take, restart: Callable[[], None], detail: str) -> str:
    from thymio_adapt.bags.recover import find_mcap, scan_mcap

    mcap = find_mcap(path)
    rec = None
    if mcap is not None:
        try:
            rec = scan_mcap(mcap)
        except OSError as e:
            detail += f"; cannot read {mcap}: {e.strerror or e}"
    if rec is None or not rec.messages:
        why = f"; recovery: {rec.problem}" if rec is not None and rec.problem else ""
        raise BagReadError(
            f"{path}: not a readable rosbag2/MCAP bag (truncated or broken?): {detail}{why}"
        ) from None
    restart()
    ts = typestore()

    def deserialize(raw: bytes, msgtype: str) -> Any:
        return ts.deserialize_cdr(raw, msgtype)

    for topic, msgtype, t_ns, raw in rec.messages:
        try:
            take(topic, msgtype, t_ns, raw, deserialize)
        except BagReadError:
            raise
        except Exception:  # a damaged message in a complete chunk: skip it
            continue
    described = rec.describe()
    print(f"bag: {described}", file=sys.stderr)
    return described


def scan_bag(path: str | Path, take: Take, restart: Callable[[], None]) -> str | None:
    """
    Hand every message of the bag at ``path`` to ``take``; return how it was recovered, or None.

    None: the bag was whole. Raises :class:`~.bagio.BagReadError` (the message starts with the
    path) when it is missing, not a bag, its metadata is hostile, or nothing can be recovered.
    """
    path = Path(path)
    if not path.exists():
        raise BagReadError(f"{path}: no such file or directory")
    unfinished = path.is_dir() and not (path / "metadata.yaml").is_file()
    if unfinished and not any(path.glob("*.mcap")):
        raise BagReadError(f"{path}: not a rosbag2 directory (no metadata.yaml)")
    if path.is_dir() and not unfinished:
        try:
            load_file(path / "metadata.yaml")
        except YamlError as exc:
            raise BagReadError(f"{path}: unreadable metadata.yaml: {exc}") from None
    try:
        if unfinished:
            raise OSError("no metadata.yaml (the writer did not finish)")
        _whole(path, take)
    except BagReadError:
        raise
    except Exception as exc:  # rosbags raises many kinds on broken files (ReaderError, struct...)
        return _recover(path, take, restart, str(exc) or type(exc).__name__)
    return None


def earliest_config(path: Path, configs: list[tuple[int, str]]) -> str:
    """Return the earliest ``/experiment/config`` text of ``configs`` ((t_ns, text) pairs)."""
    if not configs:
        raise BagReadError(
            f"{path}: no {CONFIG_TOPIC} message; this bag was not written by a thymio_adapt run"
        )
    return min(configs, key=lambda c: c[0])[1]
