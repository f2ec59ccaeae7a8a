"""
Run study commands on a two-node Ray cluster in a loopback-only network namespace.

Run study commands on a real two-node Ray cluster inside a private network namespace that has only
a loopback interface (started by :func:`run_in_private_netns`, i.e. ``unshare -n``), and report, as
JSON on stdout, what happened: each driver's exit code and stderr, every socket the Ray and driver
processes listened on, the namespace's interfaces, processes left running and what was written into
the cluster's $HOME.

Why a namespace: Ray's ``ray start`` refuses a second node when RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0
(the switch that keeps a single node on 127.0.0.1), so the two nodes run with Ray's cluster mode
on, both with ``--node-ip-address 127.0.0.1``, in a namespace where no other interface exists:
nothing they open can be reached from outside this machine, whatever address they bind.

``python ray_netns.py SPEC.json`` (inside the namespace); SPEC: ``{"root": dir, "nodes": 2,
"drivers": [{"argv": [...], "watch": study dir, "kill_worker_after_rows": n or null}, ...]}``;
``--ray ADDRESS`` is appended to every driver's argv; the last node is killed (SIGKILL, all its
processes) once ``kill_worker_after_rows`` runs are in the results table and it is executing one,
with every Ray worker held (SIGSTOP) and runs still to do (:func:`kill_mid_study`). Test helper;
imports :mod:`ray_helpers` and :mod:`study_holds`.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # test/, for support.*

from support.holds import RunEnded  # noqa: E402
from support.ray_helpers import (  # noqa: E402
    Cluster,
    descendants,
    listening_sockets,
    pids_mentioning,
    table_rows,
)
from support.study_holds import ray_workers, study_held, unplaced_runs  # noqa: E402


def interfaces() -> list[str]:
    """
    Return the interfaces of this process's network namespace.

    /sys may still show the host's.
    """
    lines = Path("/proc/self/net/dev").read_text().splitlines()[2:]
    return sorted(line.split(":", 1)[0].strip() for line in lines)


def kill_mid_study(cluster: Cluster, watch: Path, idle_too: bool) -> dict | None:
    """
    SIGKILL the last node with every Ray worker of the cluster held and runs still to do.

    While held no run can finish (:func:`study_holds.unplaced_runs` is read then), so the kill
    provably lands mid-study, while the node executes a run (unless ``idle_too``: then also on an
    idle node). None (and no kill) when the node was idle; RunEnded when nothing was left to do.
    The workers of the other nodes continue afterwards.
    """
    node = cluster.nodes[-1]

    def workers():
        return {p for n in cluster.nodes for p in ray_workers(n.pid)}

    with study_held(workers, lambda: unplaced_runs(watch)) as (_, left):
        busy = ray_workers(node.pid, busy=True)
        if not busy and not idle_too:
            return None
        rows = table_rows(watch)
        cluster.kill_node(node)
    return {"rows_at_kill": rows, "runs_left_at_kill": left, "busy_at_kill": len(busy)}


def run_driver(
    cluster: Cluster, spec: dict, pids: dict[int, str | None], seen: dict[str, int]
) -> dict:
    env = {**cluster.env, "MPLCONFIGDIR": str(cluster.root / "mpl")}
    proc = subprocess.Popen(
        [*spec["argv"], "--ray", cluster.address],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    kill_after = spec.get("kill_worker_after_rows")
    watch = Path(spec["watch"]) if spec.get("watch") else None
    kill: dict = {"rows_at_kill": None}
    deadline = time.monotonic() + spec.get("timeout", 300)
    try:
        while proc.poll() is None:
            tree = descendants(proc.pid) | {proc.pid} | set(pids_mentioning(str(cluster.root)))
            for node in cluster.nodes:
                tree |= descendants(node.pid) | {node.pid}
            for p in tree:
                pids.setdefault(p, _start_time(p))
            seen.update(listening_sockets(tree))
            done = (
                table_rows(watch)
                if (kill_after is not None and kill["rows_at_kill"] is None and watch)
                else None
            )
            # kill the worker node while it runs a run, all workers held (so: mid-study); should
            # the polling never catch it busy (a loaded machine), kill it anyway two runs later
            if (
                done is not None
                and done >= kill_after
                and (ray_workers(cluster.nodes[-1].pid, busy=True) or done >= kill_after + 2)
                and kill.get("kill_error") is None
            ):
                try:
                    kill = kill_mid_study(cluster, watch, done >= kill_after + 2) or kill
                except RunEnded as exc:
                    kill["kill_error"] = str(exc)
            if time.monotonic() > deadline:
                proc.kill()
                break
            time.sleep(0.1)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    return {
        "returncode": proc.returncode,
        "stdout": out,
        "stderr": err,
        **kill,
    }


def main(spec_path: str) -> int:
    spec = json.loads(Path(spec_path).read_text())
    root = Path(spec["root"])
    root.mkdir(parents=True, exist_ok=True)
    report: dict = {
        "interfaces": interfaces(),
        "drivers": [],
        "sockets": {},
        "left": [],
        "home": [],
    }
    if report["interfaces"] != ["lo"]:
        report["error"] = (
            f"not in a loopback-only network namespace: interfaces {report['interfaces']}"
        )
        print(json.dumps(report))
        return 3
    cluster = Cluster(root)
    report["cluster_root"] = str(cluster.root)
    (root / "cluster_root").write_text(
        str(cluster.root)
    )  # for the caller's clean-up if this process dies
    pids: dict[int, str | None] = {}  # pid -> its start time
    seen: dict[str, int] = {}
    t0 = time.monotonic()
    try:
        cluster.wait_started(cluster.start_head(cpus=1))
        for _ in range(spec.get("nodes", 2) - 1):
            cluster.wait_started(cluster.add_node(cpus=1))
        cluster.wait_nodes(spec.get("nodes", 2))
        report["cluster_up_seconds"] = round(time.monotonic() - t0, 1)
        for d in spec["drivers"]:
            t = time.monotonic()
            report["drivers"].append(run_driver(cluster, d, pids, seen))
            report["drivers"][-1]["seconds"] = round(time.monotonic() - t, 1)
    except Exception as exc:
        report["error"] = f"{type(exc).__name__}: {exc}\n{cluster.logs()}"
    finally:
        t = time.monotonic()
        report["left"] = cluster.stop()
        report["stop_seconds"] = round(time.monotonic() - t, 1)
        # the driver's processes (recorded with their start times, so a reused pid is not taken
        # for one) must exit on their own; a loaded machine gets a few seconds for it
        wait_until = time.monotonic() + 10
        alive = [p for p, born in pids.items() if _alive(p, born)]
        while alive and time.monotonic() < wait_until:
            time.sleep(0.5)
            alive = [p for p in alive if _alive(p, pids[p])]
        report["left"] += alive
        report["left_what"] = {p: _cmdline(p) for p in report["left"]}
        report["home"] = [str(p.relative_to(cluster.home)) for p in cluster.home.rglob("*")]
        shutil.rmtree(cluster.home, ignore_errors=True)
    report["sockets"] = seen
    print(json.dumps(report))
    return 0


def _cmdline(pid: int) -> str:
    try:
        return (
            Path(f"/proc/{pid}/cmdline")
            .read_bytes()
            .replace(b"\0", b" ")
            .decode(errors="replace")[:300]
        )
    except OSError:
        return "(gone)"


def _start_time(pid: int) -> str | None:
    """
    Field 22 of /proc/PID/stat (the start time in clock ticks).

    Tells a pid's processes apart.
    """
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[19]
    except (OSError, IndexError):
        return None


def _alive(pid: int, started: str | None = None) -> bool:
    try:
        if started is not None and _start_time(pid) != started:
            return False
        return "zombie" not in Path(f"/proc/{pid}/status").read_text().lower()
    except OSError:
        return False


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1]))
