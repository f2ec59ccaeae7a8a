"""
Callbacks that cannot take a node down: :class:`Guarded` counts and logs what they raise.

A ROS executor re-raises an exception from a callback and ends the spin; a node that keeps
receiving junk from the graph must instead stay up and say what went wrong.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any


class Guarded:
    """
    Mixin for a ``rclpy`` node: :meth:`_guard` calls a callback and keeps its errors in.

    The node counts them in ``self.errors`` (set to 0 in its ``__init__``).
    """

    errors: int

    if TYPE_CHECKING:  # the node's own (rclpy.node.Node), for the type checker only

        def get_logger(self) -> Any: ...

    def _guard(self, fn, *args) -> None:
        try:
            fn(*args)
        except Exception as exc:  # counted and logged, never raised through the executor
            self.errors += 1
            self.get_logger().error(
                f"unexpected error #{self.errors} in {fn.__name__}: {type(exc).__name__}: "
                f"{str(exc)[:300]}",
                throttle_duration_sec=2.0,
            )
