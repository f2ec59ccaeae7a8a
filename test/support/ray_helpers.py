"""
Test helpers for the Ray tests.

A real multi-node Ray cluster on this machine (``ray start`` subprocesses with their own temp dirs,
$HOME and token), a study driver subprocess, and a look at the sockets a process tree listens on
(from /proc).
"""

from __future__ import annotations

import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from support.holds import descendants  # noqa: F401 (a driver's processes, for the tests)

RAY = str(Path(sys.executable).with_name("ray"))
STUDY = ["seed000_learning_il", "seed000_learning_sl0"]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def pids_mentioning(marker: str) -> list[int]:
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit() and int(entry.name) != os.getpid():
            try:
                if marker.encode() in (entry / "cmdline").read_bytes():
                    out.append(int(entry.name))
            except OSError:
                pass
    return out


def kill_group(proc: subprocess.Popen, sig=signal.SIGKILL) -> None:
    try:
        os.killpg(proc.pid, sig)
    except (ProcessLookupError, PermissionError):
        pass


def ray_env(home: Path, token: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("RAY_")}
    env.update(
        HOME=str(home),
        RAY_AUTH_TOKEN_PATH=str(token),
        RAY_USAGE_STATS_ENABLED="0",
        MPLBACKEND="Agg",
        # notice a killed node within a few seconds
        RAY_health_check_initial_delay_ms="1000",
        RAY_health_check_period_ms="1000",
        RAY_health_check_timeout_ms="1000",
        RAY_health_check_failure_threshold="3",
    )
    return env


class Cluster:
    """
    A head and worker nodes on this machine, each a ``ray start --block`` in its own session.

    Every node with ``--node-ip-address 127.0.0.1`` and token authentication (their own token file,
    never $HOME/.ray).

    Ray 2.61's ``ray start`` refuses a worker node when RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0 (the
    variable that keeps a node on 127.0.0.1), so a cluster runs with Ray's cluster mode on: the
    tests start it only inside a loopback-only network namespace (:func:`run_in_private_netns`).
    """

    def __init__(self, tmp_path: Path) -> None:
        self.root = Path(tempfile.mkdtemp(prefix="h5c-", dir="/tmp"))  # short: Ray's socket paths
        self.home = tmp_path / "home"
        self.home.mkdir()
        self.token = self.root / "token"
        self.token.write_text(secrets.token_hex(32))
        self.env = ray_env(self.home, self.token)
        self.nodes: list[subprocess.Popen] = []
        self.address: str | None = None

    def _start(self, args: list[str], name: str) -> subprocess.Popen:
        log = open(self.root / f"{name}.log", "w")
        proc = subprocess.Popen(
            [
                RAY,
                "start",
                *args,
                "--temp-dir",
                str(self.root / name),
                "--disable-usage-stats",
                "--block",
            ],
            env=self.env,
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        self.nodes.append(proc)
        return proc

    def start_head(self, cpus: int = 1) -> subprocess.Popen:
        port = free_port()
        self.address = f"127.0.0.1:{port}"
        return self._start(
            [
                "--head",
                "--node-ip-address",
                "127.0.0.1",
                "--port",
                str(port),
                "--num-cpus",
                str(cpus),
                "--include-dashboard",
                "false",
            ],
            "head",
        )

    def add_node(self, cpus: int = 1) -> subprocess.Popen:
        return self._start(
            ["--address", self.address, "--node-ip-address", "127.0.0.1", "--num-cpus", str(cpus)],
            f"node{len(self.nodes)}",
        )

    def wait_started(self, proc: subprocess.Popen, timeout: float = 90.0) -> None:
        """
        Wait until ``ray start`` of ``proc`` reports its node started.

        A worker node must not be started before the head is up: it times out on a busy machine.
        """
        index = self.nodes.index(proc)
        log = self.root / ("head.log" if index == 0 else f"node{index}.log")
        deadline = time.monotonic() + timeout
        while "Ray runtime started" not in log.read_text():
            if proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"node {log.stem} did not start:\n{self.logs()}")
            time.sleep(0.1)

    def wait_nodes(self, n: int, timeout: float = 90.0) -> None:
        """Until the cluster counts ``n`` live nodes (fails at once when a node process ends)."""
        code = (
            "import ray, time, sys\n"
            f"ray.init(address={self.address!r}, logging_level='ERROR')\n"
            f"while sum(x['Alive'] for x in ray.nodes()) < {n}:\n"
            "    time.sleep(0.2)\n"
        )
        deadline = time.monotonic() + timeout
        while True:  # the head may still be starting: retry connecting
            probe = subprocess.Popen(
                [sys.executable, "-c", code],
                env=self.env,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE,
                text=True,
            )
            try:
                while probe.poll() is None:
                    if (
                        any(p.poll() is not None for p in self.nodes)
                        or time.monotonic() > deadline
                    ):
                        raise RuntimeError(
                            f"cluster did not come up with {n} nodes:\n{self.logs()}"
                        )
                    time.sleep(0.2)
            finally:
                if probe.poll() is None:
                    probe.kill()
                err = probe.communicate()[1]
            if probe.returncode == 0:
                return
            if time.monotonic() > deadline:
                raise RuntimeError(f"cluster did not come up: {err[-2000:]}\n{self.logs()}")
            time.sleep(1.0)

    def logs(self) -> str:
        return "\n".join(
            f"--- {p.name}\n{p.read_text()[-1500:]}" for p in sorted(self.root.glob("*.log"))
        )

    def kill_node(self, proc: subprocess.Popen) -> None:
        """
        SIGKILL a node.

        Its ``ray start``, raylet and workers (its process group, and anything else that names its
        temp dir).
        """
        kill_group(proc)
        index = self.nodes.index(proc)
        name = "head" if index == 0 else f"node{index}"
        for pid in pids_mentioning(str(self.root / name)):
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
        proc.wait(10)

    def stop(self) -> list[int]:
        """
        Stop everything (SIGTERM, then SIGKILL).

        Returns pids still alive afterwards (should be none). ``ray stop`` is not used: it stops
        every Ray process of the user on the machine.
        """
        for p in reversed(self.nodes):
            kill_group(p, signal.SIGTERM)
        deadline = (
            time.monotonic() + 3
        )  # Ray's raylets take ~10 s to stop gracefully: not needed here
        while time.monotonic() < deadline and (
            any(p.poll() is None for p in self.nodes) or pids_mentioning(str(self.root))
        ):
            time.sleep(0.2)
        for p in self.nodes:
            kill_group(p)
            try:
                p.wait(5)
            except subprocess.TimeoutExpired:
                pass
        # a SIGKILLed worker can take a moment to exit on a loaded machine, and a raylet killed
        # late can have forked one more worker: kill again until none is left (bounded)
        deadline = time.monotonic() + 15
        left = pids_mentioning(str(self.root))
        while left and time.monotonic() < deadline:
            for pid in left:
                try:
                    os.kill(pid, signal.SIGKILL)
                except OSError:
                    pass
            time.sleep(0.5)
            left = pids_mentioning(str(self.root))
        shutil.rmtree(self.root, ignore_errors=True)
        return left


def driver(
    out: Path,
    *extra: str,
    env: dict | None = None,
    reps: int = 3,
    evaluations: int = 4,
    robots: int = 3,
) -> subprocess.Popen:
    """Run the study command in a subprocess (its own session, output captured)."""
    args = [
        sys.executable,
        "-m",
        "thymio_adapt.studies.seed000.plugin",
        *STUDY,
        "--reps",
        str(reps),
        "--evaluations",
        str(evaluations),
        "--set",
        f"robots={robots}",
        "--out",
        str(out),
        "--quiet",
        *extra,
    ]
    return subprocess.Popen(
        args,
        env=env or {**os.environ, "MPLBACKEND": "Agg"},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def table_rows(out: Path) -> int:
    import sqlite3

    path = out / "results.sqlite"
    if not path.is_file():
        return 0
    try:
        with sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=5) as db:
            return db.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
    except sqlite3.OperationalError:
        return 0


def _hex_addr(text: str) -> str:
    addr, port = text.split(":")
    raw = bytes.fromhex(addr)
    if len(raw) == 4:
        return f"{socket.inet_ntop(socket.AF_INET, raw[::-1])}:{int(port, 16)}"
    words = b"".join(raw[i:i + 4][::-1] for i in range(0, 16, 4))
    return f"[{socket.inet_ntop(socket.AF_INET6, words)}]:{int(port, 16)}"


def listening_sockets(pids: set[int]) -> dict[str, int]:
    """{address:port: pid} of TCP sockets in LISTEN state and bound UDP sockets of ``pids``."""
    inodes: dict[str, int] = {}
    for pid in pids:
        fd_dir = Path(f"/proc/{pid}/fd")
        try:
            for fd in fd_dir.iterdir():
                try:
                    target = os.readlink(fd)
                except OSError:
                    continue
                if target.startswith("socket:["):
                    inodes[target[8:-1]] = pid
        except OSError:
            continue
    found: dict[str, int] = {}
    for table, listen_only in (("tcp", True), ("tcp6", True), ("udp", False), ("udp6", False)):
        try:
            lines = Path(f"/proc/net/{table}").read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            parts = line.split()
            local, state, inode = parts[1], parts[3], parts[9]
            if inode in inodes and (state == "0A" or not listen_only):
                found[_hex_addr(local)] = inodes[inode]
    return found


def is_loopback(addr: str) -> bool:
    host = addr.rsplit(":", 1)[0].strip("[]")
    return host.startswith("127.") or host == "::1" or host.startswith("::ffff:127.")


def finished_bag_mtimes(out: Path) -> dict[str, int]:
    """{run id: mtime_ns of its MCAP file} of every run the results table holds."""
    import sqlite3

    with sqlite3.connect(f"file:{out / 'results.sqlite'}?mode=ro", uri=True, timeout=5) as db:
        bags = [r[0] for r in db.execute("SELECT bag FROM runs")]
    return {b: next((out / b).glob("*.mcap")).stat().st_mtime_ns for b in bags}


# -- a loopback-only network namespace ---------------------------------------------------------
NETNS_SCRIPT = Path(__file__).with_name("ray_netns.py")


def private_netns_problem() -> str | None:
    """
    Tell why no private network namespace can be made here (None: it can).

    None when ``unshare -n`` can make a private network namespace here (root, or user namespaces
    allowed), else why not (the reason a test skips with).
    """
    unshare = shutil.which("unshare")
    if unshare is None:
        return "unshare (util-linux) is not installed"
    try:
        r = subprocess.run(
            [
                unshare,
                "-n",
                "sh",
                "-c",
                "ip link set lo up && tail -n +3 /proc/self/net/dev | cut -d: -f1",
            ],
            capture_output=True,
            text=True,
            timeout=20,
        )
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"unshare -n failed: {exc}"
    if r.returncode != 0:
        return f"unshare -n is not permitted here (needs root): {r.stderr.strip()[:200]}"
    if r.stdout.split() != ["lo"]:
        return f"the private namespace is not loopback-only: {r.stdout.split()}"
    return None


def run_in_private_netns(spec: dict, tmp_path: Path, timeout: float = 600) -> dict:
    """
    Run :mod:`ray_netns` with ``spec`` in a new network namespace holding only ``lo`` (up).

    Returns its JSON report. The namespace ends with its last process: nothing can outlive it
    unnoticed (the report lists processes left and the test checks /proc too).
    """
    import json

    path = tmp_path / "netns_spec.json"
    path.write_text(json.dumps(spec))
    env = {**os.environ, "MPLBACKEND": "Agg"}
    try:
        r = subprocess.run(
            [
                shutil.which("unshare"),
                "-n",
                "sh",
                "-c",
                'ip link set lo up && exec "$0" "$@"',
                sys.executable,
                str(NETNS_SCRIPT),
                str(path),
            ],
            capture_output=True,
            text=True,
            timeout=timeout,
            env=env,
            start_new_session=True,
        )
    finally:  # the script stops its cluster itself; this catches a script killed on timeout
        marker = Path(spec["root"]) / "cluster_root"
        if marker.is_file():
            for pid in pids_mentioning(marker.read_text()):
                try:
                    os.kill(pid, signal.SIGKILL)
                except OSError:
                    pass
            shutil.rmtree(marker.read_text(), ignore_errors=True)
    lines = r.stdout.strip().splitlines()
    if not lines:
        raise RuntimeError(
            f"ray_netns.py printed nothing (exit {r.returncode}): {r.stderr[-3000:]}"
        )
    return json.loads(lines[-1])


def study_cli(
    out: Path, *extra: str, reps: int = 3, evaluations: int = 4, robots: int = 3
) -> list[str]:
    """Return the argv of ``thymio-adapt run`` on the small seed-000 study."""
    return [
        sys.executable,
        "-m",
        "thymio_adapt.cli",
        "run",
        *STUDY,
        "--reps",
        str(reps),
        "--evaluations",
        str(evaluations),
        "--set",
        f"robots={robots}",
        "--out",
        str(out),
        "--quiet",
        *extra,
    ]
