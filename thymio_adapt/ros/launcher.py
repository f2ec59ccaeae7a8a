"""
``thymio-adapt swarm``: the ROS 2 graph of a simulated swarm, as separate processes.

Starts the arena, every robot's HAL, engine and social-learning nodes, and the supervisor (which
records the bag); shows progress; shuts everything down cleanly (also on Ctrl-C, SIGTERM and
SIGHUP -- a closed terminal --, supervisor first so the bag is closed with every finished
evaluation; a second Ctrl-C makes the stop faster, never a crash); then analyses the bag.

Robustness:

- DDS stays on this host (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``). Before starting, the ROS
  domain is reserved for this launcher (:mod:`.domain_lock`: swarms started at the same moment
  cannot race into one) and checked to hold no swarm (:func:`domain_nodes`); without
  ``--domain-id`` (or ``$ROS_DOMAIN_ID``) a free one is picked. Two swarms never share a domain.
- Every process of the run gets the run's id (a random token, parameter ``run_id``): start and
  stop commands without it are ignored.
- No orphans: children run under :mod:`.lifeline` (parent-death signal and a watchdog: they stop
  when the launcher dies, SIGKILL included) in one process group of their own, which is killed
  as a whole at the end.
- Failure is never silent: an arena or supervisor that exits before the run is over, a process
  that dies while the graph comes up, the supervisor's own verdict (``RESULT failed ...``), a
  deadline -- each ends the run with a non-zero exit code and its reason on stderr.
"""

from __future__ import annotations

import os
import random
import shlex
import shutil
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from thymio_adapt.adapt.roster import new_run_id
from thymio_adapt.config import ConfigError, ExperimentConfig
from thymio_adapt.names import robot_name
from thymio_adapt.provenance import COMMAND_ENV
from thymio_adapt.ros import domain_lock
from thymio_adapt.ros.exit_codes import EXIT_FAILED
from thymio_adapt.ros.lifeline import PARENT_ENV
from thymio_adapt.ros.params import write_params
from thymio_adapt.ros.protocol import parse_remarks

NODE_MODULES = {
    "arena": "thymio_adapt.ros.arena_node",
    "hal": "thymio_adapt.ros.hal_node",
    "engine": "thymio_adapt.ros.engine_node",
    "social": "thymio_adapt.ros.social_node",
    "robot": "thymio_adapt.ros.robot",
    "supervisor": "thymio_adapt.ros.supervisor_node",
}
PROBE_NODE = "thymio_adapt_domain_probe"
#: name prefix of the shared-memory lock-step folders (``<prefix><launcher pid>-<random>``)
LOCKSTEP_PREFIX = "thymio-lockstep-"
EXIT_DEADLINE = 124
EXIT_DOMAIN_BUSY = 2


class DomainBusy(ConfigError):
    """The ROS domain already holds nodes (another swarm, orphans, other tools)."""


def ros_env(domain_id: int | None = None) -> dict[str, str]:
    """Return the environment for the graph: loopback-only discovery and its own domain."""
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.pop("ROS_LOCALHOST_ONLY", None)
    if domain_id is None:
        domain_id = int(env.get("ROS_DOMAIN_ID") or random.SystemRandom().randrange(100, 200))
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env.setdefault("PYTHONUNBUFFERED", "1")
    env.setdefault("OMP_NUM_THREADS", "1")
    env[PARENT_ENV] = str(os.getpid())
    # the user's command, for the bag's provenance (the supervisor's own is not what was typed)
    if COMMAND_ENV not in env:
        env[COMMAND_ENV] = shlex.join([Path(sys.argv[0]).name, *sys.argv[1:]])
    return env


def domain_nodes(domain_id: int, wait: float = 1.5, enough=None) -> list[str]:
    """
    Return the nodes another process runs in ROS domain ``domain_id`` (on this host).

    After waiting up to ``wait`` s for discovery; early once ``enough(found)`` holds (default: any
    node).

    Discovery is gradual: an observer can show up well before a swarm's nodes, so a caller that
    looks for swarm nodes passes ``enough`` and waits the whole time otherwise.
    """
    enough = enough or bool
    import rclpy

    old = os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE")
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    context = rclpy.Context()
    try:
        rclpy.init(context=context, domain_id=int(domain_id))
        node = rclpy.create_node(
            PROBE_NODE, context=context, enable_rosout=False, start_parameter_services=False
        )
        found: list[str] = []
        end = time.monotonic() + wait
        while time.monotonic() < end:
            found = sorted(
                f"{ns.rstrip('/')}/{name}"
                for name, ns in node.get_node_names_and_namespaces()
                if name != PROBE_NODE
            )
            if enough(found):
                time.sleep(0.2)  # let a few more show up, for the message
                found = sorted(
                    f"{ns.rstrip('/')}/{name}"
                    for name, ns in node.get_node_names_and_namespaces()
                    if name != PROBE_NODE
                )
                break
            time.sleep(0.05)
        node.destroy_node()
        return found
    finally:
        rclpy.try_shutdown(context=context)
        if old is None:
            os.environ.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)
        else:
            os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = old


def _swarm_node(name: str) -> bool:
    """
    Tell whether ``name`` is a node of a swarm run.

    ``/supervisor``, ``/arena``, ``/<robot>/engine|social|hal``.
    """
    parts = name.strip("/").split("/")
    return parts in (["supervisor"], ["arena"]) or (
        len(parts) == 2 and parts[1] in ("engine", "social", "hal", "r2r")
    )


class GraphPlan:
    """
    What a study's ROS graph is made of, and what is done with its bag.

    This default is the swarm of the three-tier engine (seed 000): an arena, each robot's hal,
    engine and social nodes, and the supervisor that records. A study with a graph of its own
    passes a subclass to :func:`run_graph` / :func:`swarm` (from its ``graph_plan``).
    """

    def total_evaluations(self, cfg: ExperimentConfig) -> int:
        """Return the evaluations the run records, all robots together."""
        return cfg.robots * cfg.evaluations

    def spawn(self, graph: "Graph", supervisor_args: list[str]) -> subprocess.Popen:
        """Start every process of the graph through ``graph._spawn``; return the supervisor."""
        return graph.spawn_swarm(supervisor_args)

    def analyze(self, bags: list[Path], out: Path) -> None:
        """Write the figures and summary.json of the graph's bag."""
        from thymio_adapt.analysis import analyze

        analyze(bags, out)


SWARM = GraphPlan()


def choose_domain(domain_id: int | None, *, wait: float = 1.5, tries: int = 8) -> int:
    """
    Return the ROS domain to run in, reserved for this process (:mod:`.domain_lock`).

    ``domain_id`` (or ``$ROS_DOMAIN_ID``) unless another launcher holds it or another swarm runs
    there (DomainBusy; other nodes are reported and allowed); without either an empty domain
    from 100..199. The caller gives the reservation back with ``domain_lock.release``.
    """
    given = (
        domain_id
        if domain_id is not None
        else (
            int(os.environ["ROS_DOMAIN_ID"])
            if os.environ.get("ROS_DOMAIN_ID", "").strip()
            else None
        )
    )
    if given is not None:
        if not 0 <= given <= 232:
            raise ConfigError(f"--domain-id: {given} is not a ROS domain id (0..232)")
        if not domain_lock.reserve(given):
            owner = domain_lock.holder(given)
            raise DomainBusy(
                f"ROS domain {given} is reserved by another thymio-adapt launcher on this host"
                f"{f' (pid {owner})' if owner else ''}; pick another with --domain-id, or leave "
                "it out (and unset ROS_DOMAIN_ID) to get a free one"
            )
        present = domain_nodes(given, wait, enough=lambda found: any(map(_swarm_node, found)))
        busy = [n for n in present if _swarm_node(n)]
        if busy:
            domain_lock.release(given)
            shown = ", ".join(busy[:8]) + (f" and {len(busy) - 8} more" if len(busy) > 8 else "")
            raise DomainBusy(
                f"ROS domain {given} is in use by another swarm ({shown}: another run or its "
                "leftover processes); pick another with --domain-id, or leave it out (and unset "
                "ROS_DOMAIN_ID) to get a free one"
            )
        if present:  # observers (a listener, rviz, ros2 bag) are welcome
            print(
                f"swarm: ROS domain {given} also holds {', '.join(present[:5])}"
                f"{' ...' if len(present) > 5 else ''}",
                file=sys.stderr,
            )
        return given
    rng = random.SystemRandom()
    for d in rng.sample(range(100, 200), tries):
        if not domain_lock.reserve(d):
            continue
        if not domain_nodes(d, wait):
            return d
        domain_lock.release(d)
    raise DomainBusy(f"no free ROS domain found in {tries} tries; pass --domain-id")


@dataclass
class Graph:
    """The processes of one swarm run."""

    cfg: ExperimentConfig
    out: Path
    env: dict[str, str]
    per_robot_process: bool = True
    procs: dict[str, subprocess.Popen] = field(default_factory=dict)
    progress: int = 0  # evaluations recorded by the supervisor so far
    run_id: str = field(default_factory=new_run_id)
    supervisor_params: dict = field(default_factory=dict)
    #: parameters of the arena node beyond the configuration's (e.g. clock_every)
    arena_params: dict = field(default_factory=dict)
    result: str | None = None  # the supervisor's RESULT line (without the prefix)
    pgid: int | None = None
    fast: bool = False  # a second Ctrl-C: stop quickly
    reason: str = ""  # why the run failed (empty: it did not)
    #: writers the run did not entitle, seen on its topics (:mod:`.writer_audit`; empty: none)
    tainted: str = ""
    #: broadcasts the robots' delivery barriers took as lost (empty: none)
    not_reproducible: str = ""
    #: the arena's lock-step: "shm" (shared memory and pipes, :mod:`.lockstep_shm`; robots in
    #: processes of their own) or "dds" (/arena/tick and sim/wheels)
    lockstep: str = "shm"
    lockstep_dir: Path | None = None
    #: the study's processes and analysis (default: seed 000's swarm)
    plan: GraphPlan = SWARM

    @property
    def bag(self) -> Path:
        return self.out / self.cfg.name / f"rep00_seed{self.cfg.seed}"

    @property
    def params(self) -> Path:
        return self.out / "params.yaml"

    @property
    def logs(self) -> Path:
        return self.out / "logs"

    def _spawn(self, key: str, module: str, ros_args: list[str], stdout=None) -> subprocess.Popen:
        self.logs.mkdir(parents=True, exist_ok=True)
        log = open(self.logs / f"{key.replace('/', '_')}.log", "w")
        cmd = [
            sys.executable,
            "-m",
            "thymio_adapt.ros.lifeline",
            module,
            "--ros-args",
            "--params-file",
            str(self.params),
            "-p",
            "use_sim_time:=true",
            *ros_args,
        ]
        try:
            proc = subprocess.Popen(
                cmd,
                env=self.env,
                stdout=stdout or log,
                stderr=log,
                stdin=subprocess.DEVNULL,
                text=True,
                process_group=0 if self.pgid is None else self.pgid,
            )
        finally:
            log.close()
        if self.pgid is None:
            self.pgid = proc.pid
        self.procs[key] = proc
        return proc

    def start(self) -> subprocess.Popen:
        try:
            if self.bag.exists():
                shutil.rmtree(self.bag)
            self.bag.parent.mkdir(parents=True, exist_ok=True)
            write_params(self.cfg, self.params, {"run_id": self.run_id})
        except OSError as exc:
            raise ConfigError(
                f"--out {self.out}: cannot write there ({exc.strerror or exc})"
            ) from None
        return self.plan.spawn(self, _ros_params(self.supervisor_params))

    def spawn_swarm(self, extra: list[str]) -> subprocess.Popen:
        """Start the arena, every robot's nodes and the supervisor (seed 000's swarm)."""
        shm = []
        if self.lockstep == "shm" and self.per_robot_process:
            shm = ["-p", f"lockstep_dir:={self._make_lockstep_dir()}"]
        self._spawn("arena", NODE_MODULES["arena"], shm + _ros_params(self.arena_params))
        for i in range(self.cfg.robots):
            # the arena ticks only after the start command: each tick is the robot's go
            ns = [
                "-r",
                f"__ns:=/{robot_name(i)}",
                "-p",
                f"robot_index:={i}",
                "-p",
                "wait_for_start:=false",
            ]
            kinds = ["robot"] if self.per_robot_process else ["hal", "engine", "social"]
            for kind in kinds:
                # a HAL of its own process must not count its engine lost while the engine waits
                # up to delivery_timeout (2 s) for the swarm's broadcasts (the delivery barrier)
                slow = ["-p", "controller_timeout:=4.0"] if kind == "hal" else []
                self._spawn(f"{robot_name(i)}/{kind}", NODE_MODULES[kind], ns + shm + slow)
        return self._spawn(
            "supervisor",
            NODE_MODULES["supervisor"],
            ["-p", f"bag:={self.bag}", *extra],
            stdout=subprocess.PIPE,
        )

    def _make_lockstep_dir(self) -> Path:
        """
        Make the shared-memory lock-step's block and pipes (in RAM where there is /dev/shm).

        The folder's name holds this launcher's pid; folders of launchers no longer alive (killed
        before they could clean up) are removed first.
        """
        import tempfile

        from thymio_adapt.ros.lockstep_shm import create

        ram = Path("/dev/shm")
        base = ram if ram.is_dir() and os.access(ram, os.W_OK) else Path(tempfile.gettempdir())
        for old in base.glob(f"{LOCKSTEP_PREFIX}*-*"):
            try:
                pid = int(old.name[len(LOCKSTEP_PREFIX):].split("-", 1)[0])
                os.kill(pid, 0)
            except ProcessLookupError:
                shutil.rmtree(old, ignore_errors=True)
            except (ValueError, PermissionError, OSError):
                pass  # not ours to judge
        self.lockstep_dir = Path(
            tempfile.mkdtemp(prefix=f"{LOCKSTEP_PREFIX}{os.getpid()}-", dir=base)
        )
        n_sensors = self.cfg.robot_model().n_sensors
        return create(self.lockstep_dir, self.cfg.robots, n_sensors)

    def remove_lockstep_dir(self) -> None:
        if self.lockstep_dir is not None:
            shutil.rmtree(self.lockstep_dir, ignore_errors=True)
            self.lockstep_dir = None

    def last_log_line(self, key: str) -> str:
        try:
            lines = [
                ln
                for ln in (self.logs / f"{key.replace('/', '_')}.log")
                .read_text(errors="replace")
                .splitlines()
                if ln.strip()
            ]
        except OSError:
            return ""
        return lines[-1][:300] if lines else ""

    def failed_before_start(self) -> str | None:
        """Return the name of a process that died while the graph was still coming up."""
        for key, p in self.procs.items():
            if (
                p.poll() not in (None, 0)
                and self.progress == 0
                and key not in ("supervisor", "arena")
            ):
                return key
        return None

    def robot_processes(self, index: int) -> list[subprocess.Popen]:
        return [p for k, p in self.procs.items() if k.startswith(f"{robot_name(index)}/")]

    def _wait(self, p: subprocess.Popen, timeout: float) -> None:
        end = time.monotonic() + timeout
        while p.poll() is None and time.monotonic() < end:
            if self.fast:
                end = min(end, time.monotonic() + 1.0)
            time.sleep(0.05)

    def stop(self, timeout: float = 10.0) -> None:
        """
        SIGTERM to every process still running (supervisor first), SIGKILL to stragglers.

        Then the whole process group (nothing of the run outlives this). SIGTERM, not SIGINT:
        every node stops on either the same way (the supervisor closes its bag, the HAL zeroes
        the motors), but a process still starting (its interpreter or its imports, before it
        handles signals) ends on SIGTERM silently, where a SIGINT would print a traceback or
        abort the interpreter ("Fatal Python error: init_import_site").
        """
        order = ["supervisor"] + [k for k in self.procs if k != "supervisor"]
        for key in order:
            p = self.procs.get(key)
            if p is not None and p.poll() is None:
                _signal(p, signal.SIGTERM)
                if key == "supervisor":
                    self._wait(p, 2.0 if self.fast else timeout)
        end = time.monotonic() + (2.0 if self.fast else timeout)
        for p in self.procs.values():
            self._wait(p, max(0.1, end - time.monotonic()))
        for p in self.procs.values():
            if p.poll() is None:
                _signal(p, signal.SIGKILL)
        self.kill_group()
        for p in self.procs.values():
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                pass
        self.remove_lockstep_dir()

    def kill_group(self) -> None:
        if self.pgid is not None:
            try:
                os.killpg(self.pgid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass


def _signal(p: subprocess.Popen, sig: int) -> None:
    try:
        p.send_signal(sig)
    except (ProcessLookupError, OSError):
        pass


class _Stop(Exception):
    """A signal asked the launcher to stop (SIGINT, SIGTERM, SIGHUP)."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def follow_progress(
    graph: "Graph", proc: subprocess.Popen, total: int, show: bool
) -> threading.Thread:
    """
    Drive a progress bar from the supervisor's ``PROGRESS done total`` lines.

    Also ``graph.progress``; its ``RESULT`` line goes to ``graph.result``.
    """
    from tqdm import tqdm

    def run():
        with tqdm(
            total=total, unit="eval", disable=not show, dynamic_ncols=True, desc="swarm"
        ) as bar:
            for line in proc.stdout:
                if line.startswith("PROGRESS "):
                    try:
                        graph.progress = int(line.split()[1])
                    except (IndexError, ValueError):
                        continue
                    bar.update(max(0, graph.progress - bar.n))
                elif line.startswith("RESULT "):
                    graph.result = line[len("RESULT "):].strip()

    t = threading.Thread(target=run, daemon=True)
    t.start()
    return t


def _ros_params(params: dict) -> list[str]:
    """``-p name:=value`` arguments of a node for ``params``."""
    return [a for k, v in params.items() for a in ("-p", f"{k}:={v}")]


def run_graph(
    cfg: ExperimentConfig,
    out: Path,
    *,
    show_progress: bool = True,
    per_robot_process: bool = True,
    domain_id: int | None = None,
    timeout: float | None = None,
    deadline: float | None = None,
    on_start=None,
    supervisor_params: dict | None = None,
    check_domain: bool = True,
    arena_grace: float = 5.0,
    lockstep: str = "shm",
    arena_params: dict | None = None,
    plan: GraphPlan = SWARM,
) -> tuple[int, Graph]:
    """
    Run the graph to the end (or a signal / deadline). Returns (exit code, graph).

    ``deadline`` (alias ``timeout``): wall seconds after which the run is stopped cleanly (exit
    124). ``check_domain``: refuse a ROS domain that another launcher reserved or that holds a
    swarm (:func:`choose_domain`), or pick a free one when ``domain_id`` is None and
    ``$ROS_DOMAIN_ID`` unset; the domain stays reserved until the run is over.
    ``on_start(graph)`` is called once the processes are up (tests use it to meddle).
    ``lockstep``: "shm" (the arena and the robot processes share memory, :mod:`.lockstep_shm`;
    with ``per_robot_process`` only) or "dds". ``arena_params``: more ``-p name:=value`` of the
    arena node (e.g. ``clock_every``).
    ``plan``: the study's processes and analysis (default: seed 000's swarm).
    """
    if lockstep not in ("shm", "dds"):
        raise ValueError(f"lockstep must be 'shm' or 'dds', not {lockstep!r}")
    deadline = deadline if deadline is not None else timeout
    if check_domain:
        domain_id = choose_domain(domain_id)
    graph = Graph(
        cfg,
        out,
        ros_env(domain_id),
        per_robot_process,
        supervisor_params=dict(supervisor_params or {}),
        arena_params=dict(arena_params or {}),
        lockstep=lockstep,
        plan=plan,
    )
    code = 0
    reason = ""
    main_thread = threading.current_thread() is threading.main_thread()
    previous = {}

    def on_signal(signum, _frame):
        if stopping:
            graph.fast = True  # a second signal: a faster stop, not a crash
            return
        raise _Stop(signum)

    stopping = False
    progress = None
    if main_thread:
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            previous[sig] = signal.signal(sig, on_signal)
    try:
        supervisor = graph.start()
        progress = follow_progress(graph, supervisor, plan.total_evaluations(cfg), show_progress)
        if on_start is not None:
            on_start(graph)
        start = time.monotonic()
        arena_gone_at = None
        while supervisor.poll() is None:
            time.sleep(0.1)
            if deadline is not None and time.monotonic() - start > deadline:
                code, reason = (
                    EXIT_DEADLINE,
                    f"deadline of {deadline:g} s reached at {graph.progress} evaluations",
                )
                break
            failed = graph.failed_before_start()
            if failed:
                code = 1
                reason = (
                    f"{failed} exited (code {graph.procs[failed].returncode}) before the "
                    f"experiment started: {graph.last_log_line(failed)}"
                )
                break
            arena = graph.procs.get("arena")  # seed 001 has none
            if arena is not None and arena.poll() is not None and graph.result is None:
                arena_gone_at = arena_gone_at or time.monotonic()
                if time.monotonic() - arena_gone_at > arena_grace:  # not the normal end of a run
                    when = (
                        "before the experiment started"
                        if graph.progress == 0
                        else f"at {graph.progress} of {plan.total_evaluations(cfg)} evaluations"
                    )
                    code = 1
                    reason = (
                        f"the arena exited (code {arena.returncode}) {when}: "
                        f"{graph.last_log_line('arena')}"
                    )
                    break
    except _Stop as stop:
        code = 130 if stop.signum == signal.SIGINT else 128 + stop.signum
        reason = f"{stop} received: stopping, closing the bag"
        print(f"swarm: {reason}", file=sys.stderr)
        reason = ""
    finally:
        stopping = True
        try:
            graph.stop(timeout=10.0)
        finally:
            if main_thread:
                for sig, handler in previous.items():
                    signal.signal(sig, handler)
            if check_domain and domain_id is not None:
                domain_lock.release(domain_id)
        if progress is not None:
            progress.join(timeout=2)
    sup = graph.procs.get("supervisor")
    if sup is None:  # interrupted while starting
        graph.reason = reason
        return code or 130, graph
    if code == 0:
        verdict = parse_remarks(graph.result)[0] if graph.result else ""
        if verdict.startswith("failed"):
            code, reason = EXIT_FAILED, f"run failed: {verdict[len('failed'):].strip()}"
        elif sup.returncode not in (0, None) or graph.result is None:
            code = EXIT_FAILED
            reason = (
                f"the supervisor exited (code {sup.returncode}) before the run was over: "
                f"{graph.last_log_line('supervisor')}; the bag holds what it flushed"
            )
    if reason:
        print(f"swarm: {reason} (logs in {graph.logs})", file=sys.stderr)
    remarks = parse_remarks(graph.result)[1] if graph.result else {}
    graph.tainted = remarks.get("tainted", "")
    graph.not_reproducible = remarks.get("not reproducible", "")
    if graph.tainted:
        print(
            f"swarm: warning: the run is tainted, its messages may not all be genuine (the bag "
            f"says so): {graph.tainted}",
            file=sys.stderr,
        )
    if graph.not_reproducible:
        print(
            "swarm: warning: the run is not reproducible, the same seed may give another (the "
            f"bag says so): {graph.not_reproducible}",
            file=sys.stderr,
        )
    graph.reason = reason
    return code, graph


def swarm(
    cfg: ExperimentConfig,
    out: Path | None,
    *,
    quiet: bool = False,
    process_per_node: bool = False,
    domain_id: int | None = None,
    deadline: float | None = None,
    record_all: bool = False,
    lockstep: str = "shm",
    plan: GraphPlan = SWARM,
) -> int:
    """
    ``thymio-adapt swarm``: run the graph, then analyse its bag; returns the exit code.

    ``record_all``: the bag also holds /tf, /clock and the proximity topics (slower). ``plan``:
    the study's processes and analysis (default: seed 000's swarm).
    """
    out = out or Path("runs") / "swarm" / cfg.name
    print(
        f"swarm: {cfg.robots} robots x {cfg.evaluations} evaluations of {cfg.name}, seed "
        f"{cfg.seed} -> {out}",
        file=sys.stderr,
    )
    t0 = time.monotonic()
    code, graph = run_graph(
        cfg,
        out,
        show_progress=not quiet,
        per_robot_process=not process_per_node,
        domain_id=domain_id,
        deadline=deadline,
        supervisor_params={"record_all": "true"} if record_all else None,
        lockstep=lockstep,
        plan=plan,
    )
    wall = time.monotonic() - t0
    sim = cfg.evaluations * cfg.evaluation_seconds
    print(
        f"swarm: {wall:.1f} s wall for at most {sim:.0f} simulated s (logs in {out / 'logs'})",
        file=sys.stderr,
    )
    if not graph.bag.exists():  # stopped before the supervisor opened it
        print(f"swarm: no bag: the run was stopped before it recorded anything (exit {code})",
              file=sys.stderr)
        return code or 1
    try:
        plan.analyze([graph.bag], out)
        print(f"bag: {graph.bag}\nfigures and summary.json: {out}")
    except Exception as exc:  # a bag without any evaluation cannot be analysed
        print(f"swarm: bag {graph.bag} could not be analysed: {str(exc)[:500]}", file=sys.stderr)
        return code or 1
    return code
