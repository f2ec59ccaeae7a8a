"""
A private local Ray instance (``--ray`` alone).

Loopback only, nothing left behind, and a study interrupted with SIGINT resumes without redoing
finished runs.
"""

import os
import time

import pytest
from support.ray_helpers import (
    descendants,
    driver,
    finished_bag_mtimes,
    is_loopback,
    listening_sockets,
    table_rows,
)
from support.study_holds import (
    alive,
    interrupt_held,
    ray_workers,
    terminated,
    unplaced_runs,
    wait_until,
)

from thymio_adapt.studies.seed000.plugin import summary_results

pytestmark = pytest.mark.slow


def private_env(tmp_path):
    home = tmp_path / "home"
    home.mkdir()
    env = {k: v for k, v in os.environ.items() if not k.startswith("RAY_")}
    return home, {**env, "HOME": str(home), "MPLBACKEND": "Agg"}


def start_time(pid: int) -> str | None:
    """Field 22 of /proc/PID/stat: tells a pid's processes apart."""
    try:
        return open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[19]
    except (OSError, IndexError):
        return None


def test_local_ray_listens_on_loopback_only_and_leaves_nothing(tmp_path):
    home, env = private_env(tmp_path)
    proc = driver(tmp_path / "s", "--ray", "--jobs", "2", env=env, reps=3, evaluations=6)
    seen: dict[str, int] = {}
    pids: dict[int, str | None] = {}  # pid -> its start time (a reused pid is not one of them)
    while proc.poll() is None:
        tree = descendants(proc.pid) | {proc.pid}
        for p in tree:
            pids.setdefault(p, start_time(p))
        seen.update(listening_sockets(tree))
        time.sleep(0.2)
    _, err = proc.communicate()
    assert proc.returncode == 0, err
    assert len(seen) >= 4, seen  # gcs, raylet, workers... were looked at
    outside = {a: p for a, p in seen.items() if not is_loopback(a)}
    assert not outside, f"bound outside loopback: {outside}"
    assert not any(home.iterdir()), list(home.rglob("*"))  # no ~/.ray token, no session files

    def left():
        return [p for p, born in pids.items() if alive(p) and start_time(p) == born]

    # they end on their own, soon after the driver (a loaded machine gets a few seconds for it)
    wait_until(lambda: not left(), 10.0, every=0.1)
    assert not left(), f"processes left running: {left()}"
    assert (tmp_path / "s" / "summary.json").is_file()


# Ray 2.61's core worker can abort on SIGINT with an internal check failure ('Tried to complete
# task that was not pending', task_manager.cc) -- a Ray race, not ours: one rerun.
@pytest.mark.moment
@pytest.mark.flaky(reruns=1, reruns_delay=2)
def test_sigint_then_resume_on_local_ray(tmp_path):
    _, env = private_env(tmp_path)
    ref = driver(tmp_path / "ref", env=env, reps=3, evaluations=10)
    assert ref.wait(300) == 0, ref.communicate()
    out = tmp_path / "s"
    proc = driver(out, "--ray", "--jobs", "2", env=env, reps=3, evaluations=10)
    deadline = time.monotonic() + 120
    while table_rows(out) < 2:
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.05)
    # mid-study by construction: SIGINT with the ray:: workers held and runs still to do; they
    # continue once the driver's shutdown has terminated them
    interrupt_held(proc, ray_workers, lambda: unplaced_runs(out), terminated)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    done = table_rows(out)
    assert 2 <= done < 6
    stamps = finished_bag_mtimes(out)
    again = driver(out, "--ray", "--jobs", "2", env=env, reps=3, evaluations=10)
    _, err = again.communicate(timeout=300)
    assert again.returncode == 0, err
    assert f"{6 - done} run(s) done" in err and f"{done} already finished" in err
    after = finished_bag_mtimes(out)
    assert len(after) == 6 and all(
        after[b] == t for b, t in stamps.items()
    )  # finished bags untouched
    assert summary_results(out) == summary_results(tmp_path / "ref")  # all but its provenance
