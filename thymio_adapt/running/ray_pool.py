"""
Where the runs of a study execute: a local process pool (the default) or Ray.

The unit of work is one run (:class:`~.manifest.StudyRun`, plain data). :func:`execute_task` wraps
the study's run function (``run_fn(run, bag_path) -> {"measures": {...}, "sim_seconds": s}``, a
picklable module-level function) so that every executor returns the same plain dict: measures,
simulated and wall seconds, host. A run writes its bag into ``<study>/.staging/`` and moves it into
place only when it finished, so a killed worker never leaves a half-written bag at the final path.
When a worker does not see the study directory (a cluster node without the shared file system) it
writes to its own temp directory and returns the bag as a tar archive, which the driver unpacks.

Executors (context managers; ``run_unordered(run_fn, tasks)`` yields ``(task, result)`` as runs
finish):

- :class:`LocalPool` — ``jobs`` spawned processes (``jobs=1``: in this process), today's behaviour;
  a pool broken by a dying worker is rebuilt and its unfinished runs resubmitted.
- :class:`RayExecutor` — ``address=None``: a private local Ray instance (every listener on
  127.0.0.1, no dashboard, no usage reporting, its session files and its authentication token in
  a private temp directory that is deleted at the end, nothing under ``$HOME``);
  ``address="host:port"`` (or ``"auto"``): join an existing cluster, which is left running. Tasks
  are retried by Ray when their worker process or node dies (``max_retries``), and on transient
  OS errors.

Results never depend on the executor: a run's outcome depends on its configuration (seed) only.
Imports Ray lazily (only :class:`RayExecutor` needs it); from the package only :mod:`.manifest`
and :mod:`thymio_adapt.provenance`.
"""

from __future__ import annotations

import io
import os
import secrets
import signal
import socket
import tarfile
import tempfile
import time
import uuid
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

from thymio_adapt.provenance import COMMAND_ENV, user_command
from thymio_adapt.running.manifest import STAGING, StudyRun, remove_path

RunFn = Callable[[StudyRun, "Path | None"], dict[str, Any]]

#: Application errors Ray retries as transient (worker/node death is retried anyway).
RETRY_EXCEPTIONS: tuple[type[BaseException], ...] = (
    ConnectionError,
    TimeoutError,
    InterruptedError,
)


class RunFailed(RuntimeError):
    """A run raised (or could not be completed after its retries); names the run."""


@dataclass(frozen=True)
class Task:
    """One run plus where its study lives (plain data, shipped to the worker)."""

    run: StudyRun
    study_dir: str
    study_hash: str
    #: the user's command in the driver, recorded as the bag's provenance by the worker
    command: str = field(default_factory=user_command)


def study_marker(study_dir: Path, study_hash: str) -> Path:
    """Return a file a worker finds when it shares the driver's study directory."""
    return Path(study_dir) / f".study-{study_hash}"


def _safe(run_id: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in run_id)


def pack_bag(path: Path) -> bytes:
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w") as tar:
        tar.add(path, arcname=path.name)
    return buf.getvalue()


def unpack_bag(archive: bytes, dest_dir: Path) -> None:
    with tarfile.open(fileobj=io.BytesIO(archive), mode="r") as tar:
        tar.extractall(dest_dir, filter="data")


def place(staged: Path, final: Path) -> None:
    """Move a finished bag to its final path (replacing an older copy: a run is deterministic)."""
    final.parent.mkdir(parents=True, exist_ok=True)
    remove_path(final)
    os.replace(staged, final)


def execute_task(run_fn: RunFn, task: Task) -> dict[str, Any]:
    """Run one task in this process and return plain data (see the module docstring)."""
    saved = os.environ.get(COMMAND_ENV)
    if task.command:  # the bag records the user's command, not the worker's (Ray's)
        os.environ[COMMAND_ENV] = task.command
    try:
        return _execute_task(run_fn, task)
    finally:
        if saved is None:
            os.environ.pop(COMMAND_ENV, None)
        else:
            os.environ[COMMAND_ENV] = saved


def _execute_task(run_fn: RunFn, task: Task) -> dict[str, Any]:
    start = time.perf_counter()
    run = task.run
    study_dir = Path(task.study_dir)
    archive = None
    if run.bag is None:
        out = run_fn(run, None)
    elif study_marker(study_dir, task.study_hash).is_file():
        final = study_dir / run.bag
        stage = study_dir / STAGING / f"{_safe(run.run_id)}-{uuid.uuid4().hex[:12]}"
        stage.mkdir(parents=True)
        try:
            out = run_fn(run, stage / final.name)
            place(stage / final.name, final)
        finally:
            remove_path(stage)
    else:  # this node does not see the study directory: ship the bag back
        with tempfile.TemporaryDirectory(prefix="thymio-run-") as tmp:
            bag = Path(tmp) / Path(run.bag).name
            out = run_fn(run, bag)
            archive = pack_bag(bag)
    if not isinstance(out, dict) or not isinstance(out.get("measures", {}), dict):
        raise TypeError(
            f"run function must return a dict with a 'measures' dict, got {type(out).__name__}"
        )
    return {
        "run_id": run.run_id,
        "measures": out.get("measures", {}),
        "sim_seconds": out.get("sim_seconds"),
        "wall_seconds": float(out.get("wall_seconds", time.perf_counter() - start)),
        "host": socket.gethostname(),
        "node": _node_id(),
        "pid": os.getpid(),
        "bag_archive": archive,
    }


def _node_id() -> str:
    """Return the Ray node id when running in a Ray worker, else the host name."""
    import sys

    ray = sys.modules.get("ray")
    if ray is not None and ray.is_initialized():
        return ray.get_runtime_context().get_node_id()
    return socket.gethostname()


# -- executors ---------------------------------------------------------------------------------
class Executor:
    """Runs tasks somewhere; ``with executor: for task, result in executor.run_unordered(...)``."""

    name = "executor"
    slots = 1

    def __enter__(self) -> "Executor":
        self.start()
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        self.close(aborted=exc_type is not None)
        return False

    def start(self) -> None:
        pass

    def close(self, aborted: bool = False) -> None:
        pass

    def run_unordered(
        self, run_fn: RunFn, tasks: list[Task]
    ) -> Iterator[tuple[Task, dict[str, Any]]]:
        raise NotImplementedError

    def describe(self) -> str:
        return self.name


class LocalPool(Executor):
    """``jobs`` spawned worker processes on this machine (``jobs <= 1``: runs in this process)."""

    name = "local"

    def __init__(self, jobs: int = 1, max_retries: int = 3) -> None:
        if jobs < 1:
            raise ValueError(f"jobs: must be at least 1, got {jobs}")
        self.jobs = jobs
        self.slots = jobs
        self.max_retries = max_retries
        self._pool: ProcessPoolExecutor | None = None

    def describe(self) -> str:
        return f"local process pool ({self.jobs} job{'s' if self.jobs > 1 else ''})"

    def _new_pool(self, n: int) -> ProcessPoolExecutor:
        import multiprocessing as mp

        self._pool = ProcessPoolExecutor(n, mp_context=mp.get_context("spawn"))
        return self._pool

    def run_unordered(self, run_fn, tasks):
        if self.jobs <= 1 or len(tasks) <= 1:
            for t in tasks:
                yield t, execute_task(run_fn, t)
            return
        todo = list(tasks)
        restarts = 0
        while todo:
            pool = self._new_pool(min(self.jobs, len(todo)))
            futures = {pool.submit(execute_task, run_fn, t): t for t in todo}
            broken = False
            pending = set(futures)
            while pending:
                done, pending = wait(pending, timeout=1.0, return_when=FIRST_COMPLETED)
                for f in done:
                    try:
                        result = f.result()
                    except BrokenProcessPool:
                        broken = True
                        continue
                    except Exception as exc:
                        raise RunFailed(
                            f"run {futures[f].run.run_id} failed: {type(exc).__name__}: {exc}"
                        ) from exc
                    restarts = 0
                    todo.remove(futures[f])
                    yield futures[f], result
            pool.shutdown(wait=True)
            self._pool = None
            if broken:
                restarts += 1
                if restarts > self.max_retries:
                    raise RunFailed(
                        f"worker processes kept dying ({restarts} times without a finished run); "
                        f"{len(todo)} run(s) left"
                    )

    def close(self, aborted: bool = False) -> None:
        pool, self._pool = self._pool, None
        if pool is None:
            return
        if aborted:  # interrupted: stop the workers now, their runs are redone on resume
            procs = list(getattr(pool, "_processes", {}).values())
            pool.shutdown(wait=False, cancel_futures=True)
            for p in procs:
                if p.is_alive():
                    p.terminate()
            for p in procs:
                p.join(5)
        else:
            pool.shutdown(wait=True, cancel_futures=True)


def _short_temp_root() -> str:
    """Ray's Unix socket paths must stay below ~107 characters: a short temp root."""
    root = tempfile.gettempdir()
    return root if len(root) <= 20 else "/tmp"


class RayExecutor(Executor):
    """Ray: a private local instance (``address=None``) or an existing cluster (``address``)."""

    name = "ray"

    def __init__(
        self,
        address: str | None = None,
        num_cpus: int | None = None,
        max_retries: int = 3,
        object_store_mb: int = 256,
    ) -> None:
        self.address = None if address in (None, "", "local") else address
        self.num_cpus = num_cpus
        self.max_retries = max_retries
        self.object_store_mb = object_store_mb
        self.tmp: Path | None = None
        self._saved_env: dict[str, str | None] = {}
        self._pending: dict[Any, Task] = {}
        self._started = False
        self.slots = num_cpus or 1

    def describe(self) -> str:
        if self.address is None:
            return f"private local Ray instance ({self.slots} CPU(s), 127.0.0.1 only)"
        return f"Ray cluster at {self.address} ({self.slots} CPU(s))"

    def _setenv(self, **values: str) -> None:
        for k, v in values.items():
            self._saved_env.setdefault(k, os.environ.get(k))
            os.environ[k] = v

    def _restore_env(self) -> None:
        for k, v in self._saved_env.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        self._saved_env = {}

    def start(self) -> None:
        import logging

        if self.address is None:
            # Ray reads this when it is imported: set it first (and see _loopback_only below).
            self._setenv(RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER="0")
        import ray

        if ray.is_initialized():
            raise RuntimeError("Ray is already initialised in this process")
        _reset_token_cache()
        common = {
            "include_dashboard": False,
            "log_to_driver": False,
            "logging_level": logging.WARNING,
        }
        if self.address is None:
            self.tmp = Path(tempfile.mkdtemp(prefix="tar-", dir=_short_temp_root()))
            token = self.tmp / "auth_token"
            fd = os.open(token, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
            with os.fdopen(fd, "w") as f:
                f.write(secrets.token_hex(32))
            # Every listener on 127.0.0.1 (Ray reads this on Linux too); the token stays here
            # instead of $HOME/.ray; no usage statistics.
            self._setenv(
                RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER="0",
                RAY_AUTH_TOKEN_PATH=str(token),
                RAY_USAGE_STATS_ENABLED="0",
            )
            try:
                with _loopback_only():
                    ray.init(
                        address="local",
                        num_cpus=self.num_cpus or os.cpu_count() or 1,
                        object_store_memory=self.object_store_mb * 1024 * 1024,
                        _temp_dir=str(self.tmp / "r"),
                        **common,
                    )
                ips = {n.get("NodeManagerAddress") for n in ray.nodes()}
                if ips != {"127.0.0.1"}:
                    raise RuntimeError(
                        f"the local Ray instance is not on 127.0.0.1 only (nodes at {sorted(ips)})"
                    )
            except BaseException:
                self.close(aborted=True)
                raise
        else:
            self._setenv(RAY_USAGE_STATS_ENABLED="0")
            ray.init(
                address=self.address,
                **{k: v for k, v in common.items() if k != "include_dashboard"},
            )
        self._started = True
        self.slots = max(1, int(ray.cluster_resources().get("CPU", 1)))

    def run_unordered(self, run_fn, tasks):
        import ray
        from ray.exceptions import RayError, RayTaskError

        remote = ray.remote(
            num_cpus=1, max_retries=self.max_retries, retry_exceptions=list(RETRY_EXCEPTIONS)
        )(execute_task)
        fn_ref = ray.put(run_fn)
        self._pending = {remote.remote(fn_ref, t): t for t in tasks}
        while self._pending:
            ready, _ = ray.wait(list(self._pending), num_returns=1, timeout=1.0)
            for ref in ready:
                task = self._pending.pop(ref)
                try:
                    result = ray.get(ref)
                except RayTaskError as exc:
                    cause = (
                        exc.as_instanceof_cause() if hasattr(exc, "as_instanceof_cause") else exc
                    )
                    raise RunFailed(f"run {task.run.run_id} failed: {cause}") from exc
                except RayError as exc:  # worker or node lost more often than max_retries
                    raise RunFailed(
                        f"run {task.run.run_id} could not be completed after "
                        f"{self.max_retries} retries: {type(exc).__name__}: {exc}"
                    ) from exc
                yield task, result

    def close(self, aborted: bool = False) -> None:
        try:
            import ray

            # no ray.cancel of the pending runs: a cancel racing a run's reply aborts the driver's
            # core worker ("Tried to complete task that was not pending", a RAY_CHECK; Ray PR
            # 54798 fixed its retry twin), so Ctrl-C ended with a crash instead of exit 130.
            # ray.shutdown() ends them anyway: Ray kills the workers of a task whose owner (this
            # driver) is gone, and a private instance is torn down below.
            self._pending = {}
            if ray.is_initialized():
                ray.shutdown()
        finally:
            if self.tmp is not None:
                _kill_leftovers(str(self.tmp))
                remove_path(self.tmp)
                self.tmp = None
            self._restore_env()
            self._started = False


def _reset_token_cache() -> None:
    """
    Ray caches the authentication token per process.

    Drop it, so a second instance started (or joined) by the same process reads its own token.
    """
    try:
        from ray._raylet import AuthenticationTokenLoader

        AuthenticationTokenLoader.instance().reset_cache()
    except Exception:
        pass


class _loopback_only:
    """
    Let Ray nodes use loopback addresses only.

    Ray decides at import time whether a node may use a non-loopback address
    (``ray._private.ray_constants.ENABLE_RAY_CLUSTER``, from RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER);
    when Ray was imported before the variable was set, turn it off for the start of the instance.
    """

    def __enter__(self):
        import ray._private.ray_constants as rc

        self._rc, self._old = rc, getattr(rc, "ENABLE_RAY_CLUSTER", None)
        if self._old is not None:
            rc.ENABLE_RAY_CLUSTER = False
        return self

    def __exit__(self, *exc):
        if self._old is not None:
            self._rc.ENABLE_RAY_CLUSTER = self._old
        return False


def _kill_leftovers(marker: str, timeout: float = 10.0) -> None:
    """
    SIGKILL what is left of our private Ray session.

    SIGKILL any process whose command line mentions ``marker`` (our private Ray session dir) once
    ``ray.shutdown`` had ``timeout`` seconds to stop them.
    """
    deadline = time.monotonic() + timeout
    while True:
        pids = _pids_mentioning(marker)
        if not pids:
            return
        if time.monotonic() > deadline:
            for pid in pids:
                try:
                    os.kill(pid, signal.SIGKILL)
                except OSError:
                    pass
            return
        time.sleep(0.1)


def _pids_mentioning(marker: str) -> list[int]:
    me = os.getpid()
    out = []
    for entry in Path("/proc").iterdir() if Path("/proc").is_dir() else []:
        if not entry.name.isdigit() or int(entry.name) == me:
            continue
        try:
            cmd = (entry / "cmdline").read_bytes()
        except OSError:
            continue
        if marker.encode() in cmd:
            out.append(int(entry.name))
    return out


def make_executor(jobs: int = 1, ray: str | None = None, max_retries: int = 3) -> Executor:
    """
    Return the CLI's choice: no ``--ray`` -> :class:`LocalPool` (``jobs``).

    ``--ray`` alone (``"local"``) -> a private local Ray instance with ``jobs`` CPUs; ``--ray
    ADDRESS`` -> join that cluster.
    """
    if ray is None:
        return LocalPool(jobs, max_retries=max_retries)
    if ray in ("", "local"):
        return RayExecutor(None, num_cpus=jobs, max_retries=max_retries)
    return RayExecutor(ray, max_retries=max_retries)


__all__ = [
    "Executor",
    "LocalPool",
    "RETRY_EXCEPTIONS",
    "RayExecutor",
    "RunFailed",
    "Task",
    "execute_task",
    "make_executor",
    "pack_bag",
    "place",
    "study_marker",
    "unpack_bag",
]
