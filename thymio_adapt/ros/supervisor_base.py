"""
What every study's supervisor node shares: the end of a run and the process around the node.

:class:`SupervisorBase` ends a run (:meth:`~SupervisorBase.fail`,
:meth:`~SupervisorBase.finish`): the stop command with the run's id, the bag closed, a summary
logged and the verdict (:func:`.protocol.report_result`: the ``RESULT ok|failed <reason>`` line
the launcher reads, or a log line). :func:`run_supervisor`
runs such a node until its run is over and returns the process's exit code.
"""

from __future__ import annotations

import signal
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import String

from thymio_adapt.adapt.roster import control_message
from thymio_adapt.bags.bagio import BagError, BagRecorder
from thymio_adapt.config import ConfigError
from thymio_adapt.ros.executors import (
    freeze_startup_heap,
    ignore_signals,
    make_executor,
    stop_on_signals,
)
from thymio_adapt.ros.exit_codes import EXIT_FAILED
from thymio_adapt.ros.guarded import Guarded
from thymio_adapt.ros.lifeline import exit_deadline, hold_lifeline
from thymio_adapt.ros.protocol import report_result
from thymio_adapt.ros.writer_audit import WriterAudit, node_writers


class SupervisorBase(Guarded, Node):
    """
    A supervisor node's end of the run; the study's node records and decides when it is over.

    The subclass sets ``run_id``, ``stop_pub`` (the latched stop topic), ``failure = None``,
    ``finished = False`` and ``errors = 0`` in its ``__init__``, and closes its own bag
    (:meth:`_close_bag`) and words the final summary (:meth:`_summary`). With ``audit`` set
    and :meth:`_audit_writers` called from its timer, a writer the run does not entitle taints
    the run: logged, in the ``RESULT`` line and in the bag's provenance (``tainted``);
    :meth:`_not_reproducible` goes the same ways (``not_reproducible``).
    """

    run_id: str
    stop_pub: Publisher
    failure: str | None
    finished: bool
    #: the run's entitled writers (:meth:`_audit_writers` compares the graph with them)
    audit: WriterAudit | None = None
    _audited_at = 0.0

    def _audit_writers(self, period: float = 1.0) -> None:
        """Compare the writers of the run's topics with the entitled ones (every ``period`` s)."""
        now = time.monotonic()
        if self.audit is None or self.finished or now - self._audited_at < period:
            return
        self._audited_at = now
        for why in self.audit.check(node_writers(self)):
            self.get_logger().error(f"run tainted: {why}")

    def fail(self, reason: str) -> None:
        if self.finished:
            return
        self.failure = reason
        self.get_logger().error(f"run failed: {reason}")
        self.finish()

    def finish(self) -> None:
        if self.finished:
            return
        self.finished = True
        try:
            stop = control_message("stop", self.run_id, self.failure or "done")
            self.stop_pub.publish(String(data=stop))
        except Exception as exc:  # context already shut down
            self.get_logger().debug(f"stop command not sent: {exc}")
        tainted = self.audit.summary() if self.audit is not None else ""
        unsure = self._not_reproducible()
        if tainted or unsure:
            recorder = self._bag_recorder()
            recorder.tainted, recorder.not_reproducible = tainted, unsure
        self._close_bag()
        self.get_logger().info(self._summary())
        report_result(self.get_logger(), self.failure, tainted=tainted, not_reproducible=unsure)

    def _not_reproducible(self) -> str:
        """Return why the same seed may give another run ("" when nothing says so)."""
        return ""

    def _bag_recorder(self) -> BagRecorder:
        """Return the run's bag recorder."""
        raise NotImplementedError

    def _close_bag(self) -> None:
        """Close the bag; on a write error abort it and, if the run had not failed, fail it."""
        raise NotImplementedError

    def _summary(self) -> str:
        """Return the line logged once the run is over and its bag closed."""
        raise NotImplementedError


def run_supervisor(make_node, args=None) -> int:
    """
    Run a supervisor node made by ``make_node()`` until its experiment is over.

    SIGINT, SIGTERM and SIGHUP close the bag (exit 0, as a ROS node stopped by Ctrl-C; the
    launcher tells an interrupted run by the signal it got), a configuration or bag error exits
    2, a failed run ``EXIT_FAILED``.
    """
    hold_lifeline()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = make_node()
    except (ConfigError, BagError) as exc:
        print(f"supervisor: {exc}", file=sys.stderr)
        report_result(None, str(exc).splitlines()[0][:300])
        rclpy.try_shutdown()
        return 2
    interrupted = stop_on_signals(signal.SIGHUP)
    if hasattr(
        signal, "SIGXFSZ"
    ):  # a file size limit: the write fails (EFBIG) instead of killing us
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    executor = make_executor(node)
    freeze_startup_heap()
    try:
        while not node.finished and not interrupted:
            executor.spin_once(timeout_sec=0.1)
        if interrupted:
            node.get_logger().info("interrupted: closing the bag")
        # let the stop command reach the others before leaving
        end = time.monotonic() + 0.5
        while time.monotonic() < end and len(interrupted) < 2:
            executor.spin_once(timeout_sec=0.05)
    except ExternalShutdownException:
        pass
    finally:
        ignore_signals()
        node.finish()
        exit_deadline(code=EXIT_FAILED if node.failure else 0)  # teardown can deadlock
        node.destroy_node()
        rclpy.try_shutdown()
        ignore_signals()
    return EXIT_FAILED if node.failure else 0
