"""
pybullet, imported without its build-time banner.

Importing pybullet prints ``pybullet build time: ...`` on standard error, into every run's output
(``--quiet`` included) and every worker's. :func:`import_pybullet` sends file descriptor 2 to
/dev/null for the import (an import error still raises, and its traceback prints after).

May import the standard library (ctypes, for C's ``fflush``) and pybullet.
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


def import_pybullet():
    """Return the pybullet module, imported once, without its banner."""
    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
    sys.stderr.flush()
    saved = os.dup(2)
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 2)
        import pybullet
    finally:
        _flush_c_stdio()
        os.dup2(saved, 2)
        os.close(saved)
        os.close(null)
    return pybullet
