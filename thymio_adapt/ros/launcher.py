"""``thymio-adapt swarm``: the ROS 2 graph of a simulated swarm, as separate processes.

Starts the arena, every robot's HAL, engine and social-learning nodes, and the supervisor (which
records the bag); shows progress; shuts everything down cleanly (also on Ctrl-C, supervisor
first so the bag is closed with every finished evaluation); then analyses the bag.
DDS stays on this host: ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a ROS domain of its own.
"""

from __future__ import annotations

import os
import random
import shutil
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..config import ExperimentConfig
from ..runner import robot_name
from .params import write_params

NODE_MODULES = {
    "arena": "thymio_adapt.ros.arena_node",
    "hal": "thymio_adapt.ros.hal_node",
    "engine": "thymio_adapt.ros.engine_node",
    "social": "thymio_adapt.ros.social_node",
    "robot": "thymio_adapt.ros.robot",
    "supervisor": "thymio_adapt.ros.supervisor_node",
}


def ros_env(domain_id: int | None = None) -> dict[str, str]:
    """The environment for the graph: loopback-only discovery and its own domain."""
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.pop("ROS_LOCALHOST_ONLY", None)
    if domain_id is None:
        domain_id = int(env.get("ROS_DOMAIN_ID") or random.SystemRandom().randrange(100, 200))
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env.setdefault("PYTHONUNBUFFERED", "1")
    env.setdefault("OMP_NUM_THREADS", "1")
    return env


@dataclass
class Graph:
    """The processes of one swarm run."""

    cfg: ExperimentConfig
    out: Path
    env: dict[str, str]
    per_robot_process: bool = True
    procs: dict[str, subprocess.Popen] = field(default_factory=dict)
    progress: int = 0   # evaluations recorded by the supervisor so far

    @property
    def bag(self) -> Path:
        return self.out / self.cfg.name / f"rep00_seed{self.cfg.seed}"

    @property
    def params(self) -> Path:
        return self.out / "params.yaml"

    def _spawn(self, key: str, module: str, ros_args: list[str], stdout=None) -> subprocess.Popen:
        logs = self.out / "logs"
        logs.mkdir(parents=True, exist_ok=True)
        log = open(logs / f"{key.replace('/', '_')}.log", "w")
        cmd = [sys.executable, "-m", module, "--ros-args", "--params-file", str(self.params),
               "-p", "use_sim_time:=true", *ros_args]
        proc = subprocess.Popen(cmd, env=self.env, stdout=stdout or log, stderr=log,
                                stdin=subprocess.DEVNULL, start_new_session=True, text=True)
        self.procs[key] = proc
        return proc

    def start(self) -> subprocess.Popen:
        if self.bag.exists():
            shutil.rmtree(self.bag)
        self.bag.parent.mkdir(parents=True, exist_ok=True)
        write_params(self.cfg, self.params)
        self._spawn("arena", NODE_MODULES["arena"], [])
        for i in range(self.cfg.robots):
            # the arena ticks only after the start command: each tick is the robot's go
            ns = ["-r", f"__ns:=/{robot_name(i)}", "-p", f"robot_index:={i}", "-p", "wait_for_start:=false"]
            kinds = ["robot"] if self.per_robot_process else ["hal", "engine", "social"]
            for kind in kinds:
                self._spawn(f"{robot_name(i)}/{kind}", NODE_MODULES[kind], ns)
        return self._spawn("supervisor", NODE_MODULES["supervisor"], ["-p", f"bag:={self.bag}"],
                           stdout=subprocess.PIPE)

    def failed_before_start(self) -> str | None:
        """The name of a process that died while the graph was still coming up (or the arena)."""
        for key, p in self.procs.items():
            if p.poll() not in (None, 0) and (self.progress == 0 or key == "arena") and key != "supervisor":
                return key
        return None

    def robot_processes(self, index: int) -> list[subprocess.Popen]:
        return [p for k, p in self.procs.items() if k.startswith(f"{robot_name(index)}/")]

    def stop(self, timeout: float = 10.0) -> None:
        """SIGINT to every process still running (supervisor first), then SIGKILL stragglers."""
        order = ["supervisor"] + [k for k in self.procs if k != "supervisor"]
        for key in order:
            p = self.procs.get(key)
            if p is not None and p.poll() is None:
                p.send_signal(signal.SIGINT)
                if key == "supervisor":
                    _wait(p, timeout)
        deadline = time.monotonic() + timeout
        for p in self.procs.values():
            _wait(p, max(0.1, deadline - time.monotonic()))


def _wait(p: subprocess.Popen, timeout: float) -> None:
    try:
        p.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        p.kill()
        p.wait()


def _raise_interrupt(*_):
    raise KeyboardInterrupt


def follow_progress(graph: "Graph", proc: subprocess.Popen, total: int, show: bool) -> threading.Thread:
    """Progress bar (and ``graph.progress``) driven by the supervisor's ``PROGRESS done total`` lines."""
    from tqdm import tqdm

    def run():
        with tqdm(total=total, unit="eval", disable=not show, dynamic_ncols=True, desc="swarm") as bar:
            for line in proc.stdout:
                if line.startswith("PROGRESS "):
                    graph.progress = int(line.split()[1])
                    bar.update(graph.progress - bar.n)

    t = threading.Thread(target=run, daemon=True)
    t.start()
    return t


def run_graph(cfg: ExperimentConfig, out: Path, *, show_progress: bool = True, per_robot_process: bool = True,
              domain_id: int | None = None, timeout: float | None = None,
              on_start=None) -> tuple[int, Graph]:
    """Run the graph to the end (or Ctrl-C / timeout). Returns (exit code, graph).

    ``on_start(graph)`` is called once the processes are up (tests use it to meddle)."""
    graph = Graph(cfg, out, ros_env(domain_id), per_robot_process)
    supervisor = graph.start()
    progress = follow_progress(graph, supervisor, cfg.robots * cfg.evaluations, show_progress)
    if on_start is not None:
        on_start(graph)
    code = 0
    start = time.monotonic()
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _raise_interrupt)   # a terminated launcher still cleans up
    try:
        while supervisor.poll() is None:
            time.sleep(0.1)
            if timeout is not None and time.monotonic() - start > timeout:
                print("swarm: timeout, stopping", file=sys.stderr)
                code = 124
                break
            failed = graph.failed_before_start()
            if failed:
                print(f"swarm: {failed} exited before the experiment started; see {graph.out / 'logs'}",
                      file=sys.stderr)
                code = 1
                break
    except KeyboardInterrupt:
        print("swarm: interrupted, closing the bag", file=sys.stderr)
        code = 130
    finally:
        graph.stop()
        progress.join(timeout=2)
    if code == 0 and supervisor.returncode not in (0, None):
        code = supervisor.returncode
    return code, graph


def swarm(cfg: ExperimentConfig, out: Path | None, *, quiet: bool = False, process_per_node: bool = False,
          domain_id: int | None = None) -> int:
    """``thymio-adapt swarm``: run the graph, then analyse its bag; returns the exit code."""
    from ..analysis import analyze

    out = out or Path("runs") / "swarm" / cfg.name
    print(f"swarm: {cfg.robots} robots x {cfg.evaluations} evaluations of {cfg.name}, seed {cfg.seed} -> {out}",
          file=sys.stderr)
    t0 = time.monotonic()
    code, graph = run_graph(cfg, out, show_progress=not quiet, per_robot_process=not process_per_node,
                            domain_id=domain_id)
    wall = time.monotonic() - t0
    sim = cfg.evaluations * cfg.evaluation_seconds
    print(f"swarm: {wall:.1f} s wall for at most {sim:.0f} simulated s (logs in {out / 'logs'})", file=sys.stderr)
    try:
        analyze([graph.bag], out)
        print(f"bag: {graph.bag}\nfigures and summary.json: {out}")
    except Exception as exc:  # a bag without any evaluation cannot be analysed
        print(f"swarm: bag {graph.bag} could not be analysed: {exc}", file=sys.stderr)
        return code or 1
    return code
