"""
Argument checks of the command line.

Argparse ``type=`` functions that refuse bad values with a message naming the argument's allowed
range, and :func:`describe_error`, the one-line message of an error that reached the top (never a
traceback; ``THYMIO_ADAPT_DEBUG=1`` shows it).

May import the standard library only.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
from pathlib import Path


def _int(text: str) -> int:
    try:
        return int(text, 10)
    except (TypeError, ValueError):
        raise argparse.ArgumentTypeError(f"{text[:40]!r} is not a whole number") from None


def positive_int(text: str) -> int:
    """Parse a whole number >= 1 (``--jobs 0`` and ``--jobs -1`` are refused)."""
    v = _int(text)
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, not {v}")
    return v


def cpu_count() -> int:
    """Return the CPUs this process may run on (its affinity mask, else the machine's)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def jobs_int(text: str) -> int:
    """Parse ``--jobs``: a whole number >= 1, capped at the CPU count with a warning."""
    v = positive_int(text)
    cpus = cpu_count()
    if v > cpus:
        print(
            f"thymio-adapt: warning: --jobs {v} is more than the {cpus} CPU(s) this process may "
            f"use; using {cpus}",
            file=sys.stderr,
        )
        return cpus
    return v


def seed_int(text: str) -> int:
    v = _int(text)
    if not 0 <= v <= 2**32 - 1:
        raise argparse.ArgumentTypeError(f"must be in 0..{2**32 - 1}, not {v}")
    return v


def domain_int(text: str) -> int:
    v = _int(text)
    if not 0 <= v <= 232:
        raise argparse.ArgumentTypeError(f"must be a ROS domain id in 0..232, not {v}")
    return v


def positive_seconds(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text[:40]!r} is not a number of seconds") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"must be a positive number of seconds, not {text[:40]}")
    return v


def out_dir(text: str) -> Path:
    """
    Check an output directory: it exists and is writable, or can be created.

    Not a file, not read-only.
    """
    p = Path(text)
    probe = p
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        what = "is a file" if probe == p else f"lies under the file {probe}"
        raise argparse.ArgumentTypeError(f"{p} {what}, not a directory")
    if probe.exists():
        try:
            with tempfile.TemporaryFile(dir=probe):
                pass
        except OSError as exc:
            raise argparse.ArgumentTypeError(
                f"{p}: cannot write in {probe} ({exc.strerror or exc})"
            ) from None
    return p


def existing_path(text: str) -> Path:
    """Check a path that exists (a bag, a bag directory or a directory of bags)."""
    p = Path(text)
    if not p.exists():
        raise argparse.ArgumentTypeError(f"{p}: no such file or directory")
    return p


def describe_error(exc: BaseException) -> str:
    """One line (or a few) saying what went wrong, bounded in size."""
    if isinstance(exc, OSError) and exc.strerror:
        where = f" {exc.filename}" if exc.filename else ""
        text = f"{exc.strerror}{where}"
    else:
        text = str(exc) or type(exc).__name__
    if len(text) > 2000:
        text = text[:2000] + " ..."
    return text


def debug() -> bool:
    return os.environ.get("THYMIO_ADAPT_DEBUG", "") not in ("", "0")
