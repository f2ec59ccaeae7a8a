"""
Run the tests that act on running processes at a moment, on an idle machine and under load.

A test that kills a process, sends a signal or injects a message mid-run must pass at any speed
of the machine (it holds the run still, :mod:`holds`, or waits on an observable condition). This
runs the tests marked ``moment`` (or, with ``--suite``, the whole suite) ``--rounds`` times on the
machine as it is and ``--rounds`` times with ``--hogs`` busy-loop processes running, and prints
each run's outcome, counts and wall time; exit code 1 if any run failed. Not collected by pytest
(a benchmark of the suite, not a test); run it from the repository root::

    .venv/bin/python test/support/timing_check.py                # -m moment, 3 rounds each way
    .venv/bin/python test/support/timing_check.py --suite        # the whole suite (tools/test)
    .venv/bin/python test/support/timing_check.py -- -k attacks  # extra pytest arguments

"Idle" means nothing else of yours runs: before an idle run it waits (``--settle`` s at most) for
the 1-minute load average to fall below 1, prints the load at the start of each run, and warns
when an idle run starts above 1.
"""

from __future__ import annotations

import argparse
import os
import random
import re
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HOG = "while True: pass"


def start_hogs(n: int) -> list[subprocess.Popen]:
    """``n`` busy-loop processes (one core each)."""
    return [subprocess.Popen([sys.executable, "-c", HOG]) for _ in range(n)]


def stop(procs: list[subprocess.Popen]) -> None:
    for p in procs:
        p.kill()
    for p in procs:
        p.wait()


def summary_line(out: str) -> str:
    """Pytest's last line: "N passed, M failed ... in T s"."""
    lines = [s for s in out.strip().splitlines() if re.search(r"\b(passed|failed|error)", s)]
    return lines[-1].strip("= ") if lines else "(no pytest summary)"


def run_once(args, label: str, log_dir: Path) -> tuple[bool, str, float]:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", MPLBACKEND="Agg")
    env["ROS_DOMAIN_ID"] = str(100 + random.SystemRandom().randrange(100))
    if args.suite:
        cmd = ["bash", "tools/test", *args.pytest_args]
    else:
        cmd = [str(ROOT / ".venv" / "bin" / "python"), "-m", "pytest", "-q", "-m", "moment",
               "-p", "no:cacheprovider", *args.pytest_args]
    if label.startswith("idle"):  # the 1-min load average lags: let a hogged run's decay out
        end = time.monotonic() + args.settle
        while os.getloadavg()[0] > 1.0 and time.monotonic() < end:
            time.sleep(5)
    load = os.getloadavg()[0]
    if label.startswith("idle") and load > 1.0:
        print(f"  warning: load average {load:.2f} at the start of an idle run", flush=True)
    t0 = time.monotonic()
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    wall = time.monotonic() - t0
    log = log_dir / f"{label}.log"
    log.write_text(proc.stdout + proc.stderr)
    return proc.returncode == 0, f"{summary_line(proc.stdout)} (load {load:.2f} at start)", wall


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=3, help="runs each way (default 3)")
    ap.add_argument("--hogs", type=int, default=2, help="busy-loop processes under load (2)")
    ap.add_argument("--suite", action="store_true", help="the whole suite, not -m moment")
    ap.add_argument("--settle", type=float, default=120.0,
                    help="s to wait at most for a load average below 1 before an idle run (120)")
    ap.add_argument("--logs", type=Path, default=Path("/tmp/thymio_adapt-timing-check"),
                    help="where each run's output goes")
    ap.add_argument("pytest_args", nargs="*", help="more pytest arguments (after --)")
    args = ap.parse_args(argv)
    if not 1 <= args.rounds <= 100 or not 0 <= args.hogs <= 64:
        ap.error("--rounds must be in 1..100 and --hogs in 0..64")
    args.logs.mkdir(parents=True, exist_ok=True)
    results = []
    for i in range(args.rounds):
        for mode in ("idle", "load"):
            label = f"{mode}{i + 1}"
            hogs = start_hogs(args.hogs) if mode == "load" else []
            try:
                ok, line, wall = run_once(args, label, args.logs)
            finally:
                stop(hogs)
            results.append((label, ok, line, wall))
            print(f"{label:<6} {'ok  ' if ok else 'FAIL'} {wall:7.0f} s  {line}", flush=True)
    failed = [r[0] for r in results if not r[1]]
    print(f"{len(results) - len(failed)} of {len(results)} runs passed"
          + (f"; failed: {', '.join(failed)} (logs in {args.logs})" if failed else ""))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
