"""
Make numba's on-disk cache usable when the package is installed read-only.

numba writes its ``cache=True`` files next to the source; in a wheel or colcon install that folder
is read-only and the decorators fail at import (see the team's library facts). Call
:func:`ensure_cache_dir` before any ``@njit(cache=True)`` function is defined: when
``NUMBA_CACHE_DIR`` is unset and the package folder is not writable, numba's cache goes to
``$XDG_CACHE_HOME/thymio_adapt/numba`` (or ``~/.cache/...``, or the temp folder).

May import os, tempfile and numba only.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


def ensure_cache_dir() -> None:
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    here = Path(__file__).resolve().parent
    if os.access(here, os.W_OK) and os.access(here.parent, os.W_OK):
        return
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    target = Path(base) / "thymio_adapt" / "numba"
    try:
        target.mkdir(parents=True, exist_ok=True)
    except OSError:
        target = Path(tempfile.gettempdir()) / "thymio_adapt_numba"
        target.mkdir(parents=True, exist_ok=True)
    os.environ["NUMBA_CACHE_DIR"] = str(target)
    from numba.core import config

    config.CACHE_DIR = str(target)
