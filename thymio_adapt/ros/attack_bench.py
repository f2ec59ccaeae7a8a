"""Benchmark figures of the swarm's robustness (issue 9), printed, not timed tests.

``python -m thymio_adapt.ros.attack_bench [--quick]`` measures, on a 3-robot swarm over DDS:

- run time under a flood of junk memomes on ``/swarm/memome`` at 1, 5 and 10 kHz (requested;
  the achieved rate is printed) against an undisturbed run;
- time from SIGKILL of the HAL to motors at zero on the fake robot (the robot-side watchdog;
  goal <= 0.5 s);
- seconds of records a SIGKILLed supervisor loses (wall time between the last recovered
  record and the kill).

Every process it starts is stopped at the end.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path


def _intruder(domain: int):
    import rclpy

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    return ctx, rclpy.create_node("bench_flooder", context=ctx)


def flood_run(cfg, rate_hz: float, out: Path) -> tuple[float, float, int]:
    """(wall seconds of the run, achieved flood rate, exit code)."""
    import rclpy
    from thymio_adapt_msgs.msg import Memome

    from .launcher import choose_domain, run_graph

    domain = choose_domain(None)
    ctx, node = _intruder(domain) if rate_hz > 0 else (None, None)
    stop = threading.Event()
    sent = [0]
    if node is not None:
        pub = node.create_publisher(Memome, "/swarm/memome", 10)
        msgs = [Memome(sender="thymio_1", evaluation=1, active_sensors=[True] * 7, weights=[9.0] * 16, fitness=1.0),
                Memome(sender="junk", weights=[0.0] * 3)]

        def flood():
            period = 1.0 / rate_hz
            t_next = time.perf_counter()
            while not stop.is_set():
                n = 0
                while time.perf_counter() >= t_next and n < 200:
                    pub.publish(msgs[sent[0] % 2])
                    sent[0] += 1
                    t_next += period
                    n += 1
                time.sleep(max(0.0, min(0.001, t_next - time.perf_counter())))
        threading.Thread(target=flood, daemon=True).start()
    t0 = time.monotonic()
    try:
        code, _ = run_graph(cfg, out, show_progress=False, domain_id=domain, deadline=900, check_domain=True)
    finally:
        wall = time.monotonic() - t0
        stop.set()
        if node is not None:
            time.sleep(0.05)
            node.destroy_node()
            rclpy.shutdown(context=ctx)
    return wall, sent[0] / wall, code


def hal_kill_to_zero(tmp: Path) -> float:
    """Seconds from SIGKILL of a thymio-backend HAL to the fake robot's motors at zero."""
    import rclpy
    from thymio_adapt_msgs.msg import WheelTargets

    from ..hardware.fake_thymio import FakeThymio
    from . import topics
    from .launcher import choose_domain

    domain = choose_domain(None)
    with FakeThymio() as fake:
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
        with open(tmp / "hal.log", "w") as log:
            hal = subprocess.Popen([sys.executable, "-m", "thymio_adapt.ros.hal_node", "--ros-args", "-r",
                                    "__ns:=/bench", "-p", "backend:=thymio", "-p", "link:=thymiodirect-tcp",
                                    "-p", f"port:={fake.port}"], env=env, stdout=log, stderr=log)
        ctx, node = _intruder(domain)
        pub = node.create_publisher(WheelTargets, "/bench/" + topics.WHEEL_TARGETS, topics.CONTROL_QOS)
        try:
            end = time.monotonic() + 30
            while fake.motor_targets != (300, 242) and time.monotonic() < end:
                pub.publish(WheelTargets(left=300.0, right=242.0))
                time.sleep(0.05)
            for _ in range(20):
                pub.publish(WheelTargets(left=300.0, right=242.0))
                time.sleep(0.05)
            hal.send_signal(signal.SIGKILL)
            t = time.monotonic()
            ok = fake.wait_for(lambda f: f.motor_targets == (0, 0), timeout=20)
            return (time.monotonic() - t) if ok else float("inf")
        finally:
            node.destroy_node()
            rclpy.shutdown(context=ctx)
            if hal.poll() is None:
                hal.kill()
            hal.wait(5)


def supervisor_loss(cfg, out: Path) -> tuple[float, int, int]:
    """(wall seconds of records lost, records seen before the kill, records recovered)."""
    from ..bags.bagio import read_run
    from .launcher import run_graph

    seen: dict = {}
    times: list[tuple[float, int]] = []

    def on_start(graph):
        def worker():
            last = 0
            while graph.progress < cfg.robots * cfg.evaluations // 2:
                if graph.progress != last:
                    last = graph.progress
                    times.append((time.monotonic(), last))
                time.sleep(0.01)
            seen["progress"] = graph.progress
            seen["t"] = time.monotonic()
            graph.procs["supervisor"].send_signal(signal.SIGKILL)
        threading.Thread(target=worker, daemon=True).start()

    _, graph = run_graph(cfg, out, show_progress=False, deadline=600)
    n = len(read_run(graph.bag).fitness)
    # the wall time at which the last recovered record had been recorded
    t_last = next((t for t, p in times if p >= n), seen["t"])
    return seen["t"] - t_last, seen["progress"], n


def main(argv=None) -> int:
    from ..config import config_from_dict

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="fewer evaluations")
    args = p.parse_args(argv)
    evals = 4 if args.quick else 8
    cfg = config_from_dict(dict(name="bench", robots=3, evaluations=evals, seed=3,
                                social={"enabled": True, "threshold": 0.0}, evolution={"enabled": False}))
    rows = []
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        base, _, code = flood_run(cfg, 0, tmp / "base")
        rows.append(("no flood", f"{base:.1f} s", "", code))
        for hz in (1000, 5000, 10000):
            wall, rate, code = flood_run(cfg, hz, tmp / f"flood{hz}")
            rows.append((f"flood {hz // 1000} kHz (achieved {rate / 1000:.1f} kHz)", f"{wall:.1f} s",
                         f"x{wall / base:.2f}", code))
        z = hal_kill_to_zero(tmp)
        rows.append(("SIGKILL of the HAL -> motors at zero", f"{z:.3f} s", "goal <= 0.5 s", 0))
        lost, seen, got = supervisor_loss(cfg.model_copy(update={"evaluations": evals * 2}), tmp / "sup")
        rows.append(("SIGKILL of the supervisor: records lost", f"{lost:.2f} s", f"{seen} seen, {got} recovered", 0))
    width = max(len(r[0]) for r in rows)
    print(f"{'measurement':<{width}}  {'value':>10}  {'relative':<24} exit")
    for name, value, rel, code in rows:
        print(f"{name:<{width}}  {value:>10}  {rel:<24} {code}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
