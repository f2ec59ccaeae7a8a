"""
Reserve a ROS domain on this host for one launcher, so two swarms cannot race into the same one.

Looking at the graph alone cannot settle it: swarms started at once all find the domain empty
before any of their nodes is discovered. A lock file per domain in the system's temporary
folder (``thymio-adapt-ros-domain-<id>.lock``, ``flock``), held by the launcher for its whole
life, makes the choice atomic; the kernel drops it when the process ends, SIGKILL included, so a
crashed launcher never leaves a domain reserved. The file holds the owner's pid, for the message.

Reservations are counted per process: the process that holds a domain may reserve it again (a
test picks a domain, then runs a graph on it).
"""

from __future__ import annotations

import fcntl
import os
import tempfile
import threading
from pathlib import Path

_held: dict[int, tuple[int, int]] = {}  # domain -> (fd, count)
_guard = threading.Lock()


def lock_path(domain_id: int) -> Path:
    """Return the lock file of ``domain_id``."""
    return Path(tempfile.gettempdir()) / f"thymio-adapt-ros-domain-{int(domain_id)}.lock"


def _open(path: Path) -> tuple[int, bool]:
    """Open the lock file without following a planted link; (fd, writable)."""
    flags = os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC
    try:
        return os.open(path, flags | os.O_RDWR, 0o644), True
    except PermissionError:  # another user's lock file: flock needs only a readable descriptor
        return os.open(path, flags | os.O_RDONLY), False


def holder(domain_id: int) -> str:
    """Return the pid written by the domain's current owner ("" when unknown)."""
    try:
        return lock_path(domain_id).read_text(errors="replace").strip()[:20]
    except OSError:
        return ""


def reserve(domain_id: int) -> bool:
    """Reserve ``domain_id`` for this process; False when another process holds it."""
    domain_id = int(domain_id)
    with _guard:
        if domain_id in _held:
            fd, count = _held[domain_id]
            _held[domain_id] = (fd, count + 1)
            return True
        try:
            fd, writable = _open(lock_path(domain_id))
        except OSError:  # not a regular file we may open (a planted link): treat it as taken
            return False
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            return False
        if writable:
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())
        _held[domain_id] = (fd, 1)
        return True


def release(domain_id: int) -> None:
    """Give back one reservation of ``domain_id`` (the lock goes with the last one)."""
    with _guard:
        entry = _held.get(int(domain_id))
        if entry is None:
            return
        fd, count = entry
        if count > 1:
            _held[int(domain_id)] = (fd, count - 1)
            return
        del _held[int(domain_id)]
        os.close(fd)  # closing the descriptor releases the flock


def reserved_here() -> set[int]:
    """Return the domains this process holds."""
    with _guard:
        return set(_held)
