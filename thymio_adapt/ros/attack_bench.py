"""
Benchmark figures of the swarm's robustness, printed, not timed tests.

``python -m thymio_adapt.ros.attack_bench [--quick] [--rates 1000,5000,10000] [--deadline 900]
[--floods-only]`` measures, on a 3-robot swarm over DDS:

- run time under a flood of junk memomes on ``/swarm/memome`` at 1, 5 and 10 kHz (requested;
  the achieved rate and the evaluations recorded are printed) against an undisturbed run, and
  against a control run with the same flooder on a topic no node hears (the flooder shares the
  2 cores: flood/control is what the swarm's own handling of the junk costs); a run that
  reaches ``--deadline`` wall seconds is stopped (exit 124);
- time from SIGKILL of the HAL to motors at zero on the fake robot (the robot-side watchdog;
  goal <= 0.5 s), over the Aseba link (thymiodirect) and over the TDM link (tdmclient);
- seconds of records a SIGKILLed supervisor loses (wall time between the last recovered
  record and the kill).

The load average (1 min) is printed before and after: on shared cores the figures depend on it.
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


def flood_run(
    cfg, rate_hz: float, out: Path, deadline: float = 900.0, topic: str = "/swarm/memome"
) -> tuple[float, float, int, int]:
    """
    (wall seconds of the run, achieved flood rate, exit code, fitness records in its bag).

    ``topic``: where the junk goes; a topic nobody subscribes to gives the control run, in which
    the flooder costs the shared cores the same work but no node of the swarm hears it.
    """
    import rclpy
    from thymio_adapt_msgs.msg import Memome

    from thymio_adapt.ros.launcher import choose_domain, run_graph

    domain = choose_domain(None)
    ctx, node = _intruder(domain) if rate_hz > 0 else (None, None)
    stop = threading.Event()
    sent = [0]
    if node is not None:
        pub = node.create_publisher(Memome, topic, 10)
        msgs = [
            Memome(
                sender="thymio_1",
                evaluation=1,
                active_sensors=[True] * 7,
                weights=[9.0] * 16,
                fitness=1.0,
            ),
            Memome(sender="junk", weights=[0.0] * 3),
        ]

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
        code, graph = run_graph(
            cfg, out, show_progress=False, domain_id=domain, deadline=deadline, check_domain=True
        )
    finally:
        wall = time.monotonic() - t0
        stop.set()
        if node is not None:
            time.sleep(0.05)
            node.destroy_node()
            rclpy.shutdown(context=ctx)
    return wall, sent[0] / wall, code, _records(graph.bag)


def _records(bag) -> int:
    """Fitness records in a bag (-1: unreadable)."""
    from thymio_adapt.bags.bagio import BagReadError, read_run

    try:
        return len(read_run(bag).fitness)
    except (BagReadError, OSError, TypeError):
        return -1


def hal_kill_to_zero(tmp: Path, protocol: str = "aseba") -> float:
    """
    Return the seconds from SIGKILL of a thymio-backend HAL to the fake robot's motors at zero.

    ``protocol``: the fake's, ``aseba`` for the thymiodirect link, ``tdm`` for the TDM one.
    """
    import rclpy
    from thymio_adapt_msgs.msg import WheelTargets

    from thymio_adapt.hardware.fake_thymio import FakeThymio
    from thymio_adapt.ros import topics
    from thymio_adapt.ros.launcher import choose_domain

    domain = choose_domain(None)
    link = "thymiodirect-tcp" if protocol == "aseba" else "tdm"
    with FakeThymio(protocol=protocol) as fake:
        env = dict(
            os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST"
        )
        with open(tmp / f"hal_{protocol}.log", "w") as log:
            hal = subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "thymio_adapt.ros.hal_node",
                    "--ros-args",
                    "-r",
                    "__ns:=/bench",
                    "-p",
                    "backend:=thymio",
                    "-p",
                    f"link:={link}",
                    "-p",
                    f"port:={fake.port}",
                ],
                env=env,
                stdout=log,
                stderr=log,
            )
        ctx, node = _intruder(domain)
        pub = node.create_publisher(
            WheelTargets, "/bench/" + topics.WHEEL_TARGETS, topics.CONTROL_QOS
        )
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
    from thymio_adapt.ros.launcher import run_graph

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

    code, graph = run_graph(cfg, out, show_progress=False, deadline=600, on_start=on_start)
    n = _records(graph.bag)
    if "t" not in seen:  # the run ended before half of it (a failure): nothing was killed
        print(f"supervisor run ended before the kill (exit {code}): {graph.reason}", flush=True)
        return float("nan"), graph.progress, n
    # the wall time at which the last recovered record had been recorded
    t_last = next((t for t, p in times if p >= n), seen["t"])
    return seen["t"] - t_last, seen["progress"], n


def main(argv=None) -> int:
    from thymio_adapt.config import config_from_dict

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="fewer evaluations")
    p.add_argument("--rates", default="1000,5000,10000", help="flood rates in Hz, comma-separated")
    p.add_argument(
        "--deadline", type=float, default=900.0, help="wall seconds after which a run is stopped"
    )
    p.add_argument("--floods-only", action="store_true", help="only the flood rows")
    args = p.parse_args(argv)
    try:
        rates = [int(r) for r in args.rates.split(",") if r.strip()]
    except ValueError:
        p.error(f"--rates: {args.rates!r} is not a comma-separated list of integers")
    if any(r <= 0 for r in rates) or not args.deadline > 0:
        p.error("--rates and --deadline must be positive")
    evals = 4 if args.quick else 8
    cfg = config_from_dict(
        {
            "name": "bench",
            "robots": 3,
            "evaluations": evals,
            "seed": 3,
            "social": {"enabled": True, "threshold": 0.0},
            "evolution": {"enabled": False},
        }
    )
    total = cfg.robots * cfg.evaluations
    width = 52

    def row(name: str, value: str, rel: str, code) -> None:  # as soon as it is measured
        print(f"{name:<{width}}  {value:>10}  {rel:<30} {code}", flush=True)

    print(
        f"load average (1 min) at start: {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs",
        flush=True,
    )
    print(f"{'measurement':<{width}}  {'value':>10}  {'relative':<30} exit", flush=True)
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        base, _, code, n = flood_run(cfg, 0, tmp / "base", args.deadline)
        row("no flood", f"{base:.1f} s", f"{n}/{total} evaluations", code)
        for hz in rates:
            wall, rate, code, n = flood_run(cfg, hz, tmp / f"flood{hz}", args.deadline)
            row(
                f"flood {hz / 1000:g} kHz (achieved {rate / 1000:.1f} kHz)",
                f"{wall:.1f} s",
                f"x{wall / base:.2f}, {n}/{total} evaluations",
                code,
            )
            # the same flooder on a topic no node hears: what sharing the cores alone costs
            ctl, rate, code, n = flood_run(
                cfg, hz, tmp / f"control{hz}", args.deadline, topic="/bench/unheard_memome"
            )
            row(
                f"  control: {hz / 1000:g} kHz to an unheard topic",
                f"{ctl:.1f} s",
                f"x{ctl / base:.2f}; flood/control x{wall / ctl:.2f}",
                code,
            )
        if not args.floods_only:
            for protocol, label in (("aseba", "Aseba link"), ("tdm", "TDM link")):
                z = hal_kill_to_zero(tmp, protocol)
                row(
                    f"SIGKILL of the HAL ({label}) -> motors at zero",
                    f"{z:.3f} s",
                    "goal <= 0.5 s",
                    0,
                )
            lost, seen, got = supervisor_loss(
                cfg.model_copy(update={"evaluations": evals * 2}), tmp / "sup"
            )
            row(
                "SIGKILL of the supervisor: records lost",
                f"{lost:.2f} s",
                f"{seen} seen, {got} recovered",
                0,
            )
    print(f"load average (1 min) at the end: {os.getloadavg()[0]:.2f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
