"""
A pybullet client connected without its build-time banner.

pybullet's ``connect`` prints ``pybullet build time: ...`` into C's standard output, which reached
every run's output (``--quiet`` included) and every worker's at exit. :func:`connect` sends file
descriptor 1 to /dev/null while it connects and flushes C's buffer before putting it back.

May import the standard library (ctypes, for C's ``fflush``).
"""

from __future__ import annotations

import os
import sys


def _flush_c_stdio() -> None:
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):  # no C library to ask: nothing buffered we can reach
        pass


def connect(pb, mode: int, **kwargs) -> int:
    """Connect pybullet module ``pb`` in ``mode`` and return the client id, without the banner."""
    sys.stdout.flush()
    _flush_c_stdio()  # what others printed before goes out first
    saved = os.dup(1)
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        return pb.connect(mode, **kwargs)
    finally:
        _flush_c_stdio()
        os.dup2(saved, 1)
        os.close(saved)
        os.close(null)
