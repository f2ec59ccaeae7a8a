"""
Recover the complete part of an MCAP bag whose writer died (SIGKILL, full disk, power loss).

:meth:`~thymio_adapt.bags.bagio.BagRecorder.flush` writes a closed MCAP chunk (the supervisor
flushes every second and after every round of fitness records); a killed writer leaves a file
without summary, footer and ``metadata.yaml``, which the normal readers refuse. :func:`scan_mcap`
walks the file record by record from the start (``opcode u8, length u64, body``; rosbags puts
schema and channel records inside the chunks) and keeps every message of every *complete* chunk
(and complete loose message records); it stops at the first record that runs past the end of the
file or does not parse.

May import the standard library only (zstd lazily, for compressed chunks).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path

MAGIC = b"\x89MCAP0\r\n"
OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK, OP_FOOTER, OP_DATA_END = (
    0x03,
    0x04,
    0x05,
    0x06,
    0x02,
    0x0F,
)


@dataclass
class Recovered:
    """What :func:`scan_mcap` found: ``messages`` as (topic, msgtype, t_ns, cdr bytes)."""

    path: Path
    messages: list = field(default_factory=list)
    chunks: int = 0
    complete: bool = False  # the footer was reached: nothing was lost
    size: int = 0  # bytes in the file
    used: int = 0  # bytes up to the end of the last complete record
    problem: str = ""

    def describe(self) -> str:
        if self.complete:
            return f"{self.path}: complete ({len(self.messages)} messages)"
        tail = (
            f"; {self.size - self.used} bytes of an incomplete tail skipped"
            if self.used < self.size
            else ""
        )
        return (
            f"{self.path}: the writer did not finish the bag; recovered {len(self.messages)} "
            "messages "
            f"from {self.chunks} complete chunk(s) ({self.used} of {self.size} bytes{tail})"
        )


def _string(b: memoryview, o: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", b, o)
    o += 4
    if o + n > len(b):
        raise ValueError("string past the end of its record")
    return bytes(b[o:o + n]).decode("utf-8", "replace"), o + n


def _records(b: memoryview, o: int, end: int):
    """(opcode, body) of the complete records in b[o:end], then the offset where it stopped."""
    while o + 9 <= end:
        op = b[o]
        (n,) = struct.unpack_from("<Q", b, o + 1)
        if o + 9 + n > end:
            break
        yield op, b[o + 9:o + 9 + n], o + 9 + n
        o += 9 + n


def _decompress(data: bytes, compression: str, size: int) -> bytes:
    if not compression:
        return data
    if compression == "zstd":
        try:
            from compression import zstd  # type: ignore[import-not-found]
        except ImportError:
            try:
                from backports import zstd  # type: ignore[no-redef]
            except ImportError:
                import zstandard as zstd  # type: ignore[no-redef]
        return zstd.decompress(data)
    raise ValueError(f"unsupported chunk compression {compression!r}")


def scan_mcap(path: str | Path) -> Recovered:
    """Every message of the complete records of an MCAP file (see the module doc)."""
    path = Path(path)
    data = path.read_bytes()
    out = Recovered(path, size=len(data))
    if not data.startswith(MAGIC):
        out.problem = "no MCAP magic at the start"
        return out
    b = memoryview(data)
    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, str]] = {}

    def take(op: int, body: memoryview) -> bool:
        if op == OP_SCHEMA:
            (sid,) = struct.unpack_from("<H", body, 0)
            schemas[sid], _ = _string(body, 2)
        elif op == OP_CHANNEL:
            cid, sid = struct.unpack_from("<HH", body, 0)
            topic, _ = _string(body, 4)
            channels[cid] = (topic, schemas.get(sid, ""))
        elif op == OP_MESSAGE:
            cid, _seq, t_ns, _pub = struct.unpack_from("<HIQQ", body, 0)
            if cid in channels:
                topic, msgtype = channels[cid]
                out.messages.append((topic, msgtype, t_ns, bytes(body[22:])))
        return True

    o = len(MAGIC)
    try:
        for op, body, o_next in _records(b, o, len(b)):
            if op == OP_CHUNK:
                _start, _end, usize, _crc = struct.unpack_from("<QQQI", body, 0)
                compression, p = _string(body, 28)
                (csize,) = struct.unpack_from("<Q", body, p)
                p += 8
                if p + csize > len(body):
                    raise ValueError("chunk body past its record")
                inner = memoryview(_decompress(bytes(body[p:p + csize]), compression, usize))
                before = len(out.messages)
                try:
                    for iop, ibody, _ in _records(inner, 0, len(inner)):
                        take(iop, ibody)
                except (struct.error, ValueError):
                    del out.messages[before:]
                    raise
                out.chunks += 1
            elif op in (OP_FOOTER, OP_DATA_END):
                out.used = o_next
                if op == OP_FOOTER:
                    out.complete = True
                    break
                continue
            else:
                take(op, body)
            out.used = o_next
    except (struct.error, ValueError, OSError) as exc:
        out.problem = str(exc)
    return out


def find_mcap(path: Path) -> Path | None:
    """Return the .mcap file of a bag directory (or the file itself)."""
    if path.is_file():
        return path
    files = sorted(path.glob("*.mcap"))
    return files[0] if files else None
