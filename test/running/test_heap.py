"""The heap freeze around a run: on for the run, off after, a process's own freeze kept."""

import gc

from thymio_adapt.running.heap import frozen_heap


def test_the_heap_is_frozen_for_the_block_only():
    assert gc.get_freeze_count() == 0
    before = [object() for _ in range(10)]
    with frozen_heap():
        assert gc.get_freeze_count() >= len(before)
    assert gc.get_freeze_count() == 0


def test_a_process_that_froze_its_heap_keeps_its_freeze():
    gc.freeze()
    try:
        held = gc.get_freeze_count()
        with frozen_heap():
            pass
        assert gc.get_freeze_count() == held
    finally:
        gc.unfreeze()


def test_the_heap_thaws_when_the_run_fails():
    try:
        with frozen_heap():
            raise RuntimeError("a run that fails")
    except RuntimeError:
        pass
    assert gc.get_freeze_count() == 0
