"""
The cyclic garbage collector during a long run: what is built before the run is frozen.

A seed-001 run makes about a million short-lived genes, and every collection they trigger also
walked everything built before the run (modules, configs, the world): about 5 % of a run's time.
Frozen (``gc.freeze``), those objects are skipped; the run's own garbage is collected as usual.

May import the standard library only.
"""

from __future__ import annotations

from contextlib import contextmanager
import gc


@contextmanager
def frozen_heap():
    """
    Freeze the heap for the ``with`` block, and thaw it after.

    Nothing happens when the process has frozen its heap already (a ROS node process,
    :func:`thymio_adapt.ros.executors.freeze_startup_heap`): its freeze is left as it is.
    """
    if gc.get_freeze_count():
        yield
        return
    gc.collect()
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()


__all__ = ["frozen_heap"]
