"""
What a supervisor and the arena tell the ``thymio-adapt swarm`` launcher, or the log otherwise.

The launcher reads a supervisor's stdout for ``PROGRESS <done> <total>`` lines (its progress
bar) and a final ``RESULT ok|failed <reason>`` (its verdict, then any remarks: ``| tainted:
<why>`` when a writer the run does not entitle was seen, ``| not reproducible: <why>`` when
broadcasts were lost), and the arena's stderr for a
``TICKSTATS`` line (the graph bench). Under ``ros2 launch`` nobody reads them, and a line per
evaluation would fill the console: there the same facts go to the node's logger, progress at most
once per :data:`PROGRESS_PERIOD` seconds and at the end. The launcher marks its children with
:data:`~thymio_adapt.ros.lifeline.PARENT_ENV`.

May import the standard library and :mod:`thymio_adapt.ros.lifeline`.
"""

from __future__ import annotations

import os
import sys
import time

from thymio_adapt.ros.lifeline import PARENT_ENV

#: seconds between two progress log lines outside the launcher
PROGRESS_PERIOD = 10.0


def for_launcher() -> bool:
    """Whether this process is a child of the swarm launcher, which reads the protocol lines."""
    return bool(os.environ.get(PARENT_ENV))


class ProgressReport:
    """Report evaluations done: a ``PROGRESS`` line each, or a throttled log line."""

    def __init__(self, logger, total: int, period: float = PROGRESS_PERIOD) -> None:
        self.logger = logger
        self.total = int(total)
        self.period = float(period)
        self._logged: float | None = None
        self._launcher = for_launcher()

    def __call__(self, done: int) -> None:
        if self._launcher:
            print(f"PROGRESS {done} {self.total}", flush=True)
            return
        now = time.monotonic()
        if done >= self.total or self._logged is None or now - self._logged >= self.period:
            self._logged = now
            self.logger.info(f"progress: {done}/{self.total} evaluations")


#: the remarks a ``RESULT`` line may carry after its verdict, each as `` | <name>: <text>``
REMARKS = ("tainted", "not reproducible")


def report_result(logger, failure: str | None, **remarks: str) -> None:
    """
    Report how the run ended: the ``RESULT`` line, or a log line (None: before a node).

    ``remarks`` (:data:`REMARKS`, spaces as underscores): ``tainted``, why its messages may not
    all be genuine; ``not_reproducible``, why the same seed may give another run.
    """
    flag = "".join(
        f" | {name}: {' '.join(text.split()).replace(' | ', '; ')[:600]}"
        for name, text in ((k.replace("_", " "), v) for k, v in remarks.items())
        if text
    )
    if for_launcher():
        verdict = "failed " + " ".join(failure.split()).replace(" | ", "; ") if failure else "ok"
        print(f"RESULT {verdict}{flag}", flush=True)
    elif logger is not None:
        if failure:
            logger.error(f"run failed: {failure}{flag}")
        else:
            logger.info(f"run finished: ok{flag}")


def parse_remarks(result: str) -> tuple[str, dict[str, str]]:
    """Split a ``RESULT`` line's text into its verdict and its remarks (name -> text)."""
    verdict, *rest = result.split(" | ")
    remarks = {}
    for part in rest:
        name, _, text = part.partition(": ")
        if name in REMARKS:
            remarks[name] = text
    return verdict.strip(), remarks


def report_tick_stats(logger, line: str) -> None:
    """Report the arena's ``TICKSTATS`` line: on stderr for the launcher, else to the log."""
    if not for_launcher():
        try:
            logger.info(line)
            return
        except Exception:  # the node's context already gone: stderr, as for the launcher
            pass
    print(line, file=sys.stderr, flush=True)
