"""
Holding a run still while a test acts on it, so that "mid-run" is a fact, not a guess.

A test that kills a process, sends a signal or injects a message "while the run is going" must
not rely on the run lasting long enough: on a quiet machine a run ends sooner than under load.
Here the processes that make a run advance are stopped (SIGSTOP) before the action and continued
(SIGCONT) after it, and the run is checked to be unfinished while it is held: with the pacer
stopped, nothing can finish it in between, however fast the machine.

- :func:`held` stops and continues given processes (a context manager); :func:`state`,
  :func:`alive`, :func:`pending_signals`, :func:`cmdline`, :func:`wait_until` look at them.
- :func:`graph_pacers`: the processes that pace a swarm run (the arena; else every robot process).
- :func:`run_held`: hold a graph run and check that it cannot end while held; :func:`when_progress`
  does that once the supervisor has counted ``n`` evaluations and acts (on a thread;
  :func:`acted` gives the outcome); :func:`swarm_held` holds a ``thymio-adapt swarm`` command.
- :func:`pids_in_cmdline` / :func:`descendants`: the processes of a command started by a test.

Holds are kept short (well under the arena's 5 s tick timeout and the supervisor's stall limit):
a held arena must not make a robot look lost.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import time
from pathlib import Path


def _signal(pid: int, sig: int) -> bool:
    try:
        os.kill(pid, sig)
        return True
    except ProcessLookupError:
        return False


@contextlib.contextmanager
def held(pids, timeout: float = 30.0):
    """
    Stop ``pids`` (SIGSTOP) for the body of the block, then continue them (SIGCONT).

    SIGSTOP is asynchronous (a process in a long system call stops when it returns): the block
    starts only once every one of them is stopped, or fails after ``timeout`` s. Processes that
    have ended are left out; the others are continued whatever happens in the block.
    """
    pids = list(pids)
    stopped = [p for p in pids if _signal(p, signal.SIGSTOP)]
    try:
        if not wait_until(lambda: all(state(p) in "TtXZ" for p in stopped), timeout):
            raise AssertionError(
                f"not all of {stopped} stopped in {timeout:g} s: {[state(p) for p in stopped]}"
            )
        yield stopped
    finally:
        for p in stopped:
            _signal(p, signal.SIGCONT)


def state(pid: int) -> str:
    """Return the process state letter of ``pid`` (R, S, T, Z, ...; "X": gone)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[-1].split()[0]
    except (OSError, IndexError):
        return "X"


def alive(pid: int) -> bool:
    """Tell whether ``pid`` runs (a zombie is dead for our purpose)."""
    return state(pid) not in "XZ"


def pending_signals(pid: int) -> set[int]:
    """Return the signals sent to ``pid`` not yet delivered (a stopped process keeps them)."""
    mask = 0
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith(("SigPnd:", "ShdPnd:")):
                mask |= int(line.split()[1], 16)
    except OSError:
        return set()
    return {n for n in range(1, 65) if mask >> (n - 1) & 1}


def wait_until(condition, timeout: float, every: float = 0.01) -> bool:
    """Poll ``condition`` until true (True) or ``timeout`` s have passed (False)."""
    end = time.monotonic() + timeout
    while True:
        if condition():
            return True
        if time.monotonic() >= end:
            return False
        time.sleep(every)


def graph_pacers(graph) -> list[int]:
    """Pids that pace a graph run: the arena when simulated, else every robot process."""
    if "arena" in graph.procs:
        return [graph.procs["arena"].pid]
    return [p.pid for k, p in graph.procs.items() if k != "supervisor"]


class RunEnded(AssertionError):
    """The run could end while held: the test's moment came too late (trigger it earlier)."""


def _settled(read, quiet: float = 0.1, timeout: float = 2.0) -> int:
    """``read()`` once it has not changed for ``quiet`` s (what was in flight is counted)."""
    value, since, end = read(), time.monotonic(), time.monotonic() + timeout
    while time.monotonic() < end:
        time.sleep(0.01)
        now = read()
        if now != value:
            value, since = now, time.monotonic()
        elif time.monotonic() - since >= quiet:
            break
    return value


@contextlib.contextmanager
def run_held(graph, per_tick: int | None = None):
    """
    Hold a :class:`~thymio_adapt.ros.launcher.Graph` run; yields the progress it is held at.

    The pacer is stopped, the supervisor's count let settle, then the run must be short of its end
    by more than ``per_tick`` evaluations (default: one per robot, what the tick in flight may
    still finish), else :class:`RunEnded`: while held, nothing can finish the run.
    """
    total = graph.plan.total_evaluations(graph.cfg)
    slack = graph.cfg.robots if per_tick is None else per_tick
    with held(graph_pacers(graph)):
        progress = _settled(lambda: graph.progress)
        if progress + slack >= total or graph.result:
            raise RunEnded(
                f"held at {progress} of {total} evaluations ({graph.result or 'running'}): "
                "the run could end while held"
            )
        yield progress


def when_progress(
    graph, n: int, action, outcome: dict, timeout: float = 120, per_tick: int | None = None
) -> dict:
    """
    Once ``graph.progress >= n``, call ``action()`` with the run held (:func:`run_held`).

    On a thread, which fills ``outcome`` (returned): ``progress`` (the progress held at), or
    ``error`` (why the action did not run). :func:`acted` waits for it and fails with the reason.
    """

    def worker():
        end = time.monotonic() + timeout
        while graph.progress < n and time.monotonic() < end and not graph.result:
            time.sleep(0.005)
        if graph.progress < n:
            outcome["error"] = f"progress {graph.progress} < {n} after {timeout} s"
            return
        try:
            with run_held(graph, per_tick) as progress:
                outcome["progress"] = progress
                action()
        except Exception as exc:  # the test thread asserts it (acted)
            outcome["error"] = f"{type(exc).__name__}: {exc}"

    outcome["thread"] = threading.Thread(target=worker, daemon=True)
    outcome["thread"].start()
    return outcome


@contextlib.contextmanager
def swarm_held(out: Path, timeout: float = 180.0):
    """
    Hold a ``thymio-adapt swarm ... --out OUT`` run started by a test, once it has started.

    Waits for the supervisor's "start" in ``OUT/logs/supervisor.log``, stops the arena (found by
    its command line), checks the supervisor has not logged the end, yields, continues the arena.
    """
    log = out / "logs" / "supervisor.log"
    end = time.monotonic() + timeout
    while time.monotonic() < end and not _started(log):
        time.sleep(0.02)
    if not _started(log):
        tail = log.read_text()[-1500:] if log.is_file() else "(no log file)"
        raise AssertionError(f"no start of the run in {out} within {timeout} s; log:\n{tail}")
    arena = pids_in_cmdline(str(out), "thymio_adapt.ros.arena_node")
    assert arena, f"no arena process of {out} after the start"
    with held(arena):
        _settled(lambda: log.stat().st_size)
        if "experiment over" in log.read_text():
            raise RunEnded(f"the run in {out} ended before it was held")
        yield arena


def _started(log: Path) -> bool:
    """Whether a swarm supervisor's log says every robot is present and the run started."""
    return log.is_file() and "robots present: start" in log.read_text()


def acted(outcome: dict, timeout: float = 5.0) -> int:
    """Return the progress a :func:`when_progress` action ran at; fail with its reason if not."""
    outcome["thread"].join(timeout)
    assert "error" not in outcome, outcome["error"]
    assert "progress" in outcome, "the action never ran"
    return outcome["progress"]


def cmdline(pid: int) -> bytes:
    """Return the raw command line of ``pid`` (NUL-separated; empty when it is gone)."""
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return b""


def pids_in_cmdline(*markers: str) -> list[int]:
    """Live pids whose command line contains every one of ``markers`` (not this process)."""
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit() and int(d.name) != os.getpid():
            cmd = cmdline(int(d.name)).replace(b"\0", b" ").decode(errors="replace")
            if cmd and all(m in cmd for m in markers) and alive(int(d.name)):
                out.append(int(d.name))
    return out


def descendants(pid: int) -> set[int]:
    """Every live descendant of ``pid`` (children, grandchildren, ...)."""
    children: dict[int, list[int]] = {}
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            ppid = int((d / "stat").read_text().rsplit(")", 1)[-1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        children.setdefault(ppid, []).append(int(d.name))
    out: set[int] = set()
    todo = [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            if c not in out:
                out.add(c)
                todo.append(c)
    return out
