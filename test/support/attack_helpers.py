"""
Helpers of the attack suite (test/ros/test_attacks.py) and its benchmark.

An intruder on the graph's DDS domain, flooders, process checks.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

import thymio_adapt_msgs.msg as msgs
from support.holds import alive  # noqa: F401 (the suite's process checks)
from support.holds import pids_in_cmdline as processes_with  # noqa: F401 (a run's processes)
from std_msgs.msg import String

LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)


class Intruder:
    """An rclpy node of an attacker in its own context on ``domain``."""

    def __init__(self, domain: int, name: str = "intruder"):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node(name, context=self.context)
        self.pubs: dict[str, object] = {}
        self._stop = threading.Event()
        self.sent = 0
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def pub(self, topic: str, cls, qos=100):
        key = topic
        if key not in self.pubs:
            self.pubs[key] = self.node.create_publisher(cls, topic, qos)
        return self.pubs[key]

    def wait_for_subscribers(self, topic: str, cls, n: int, timeout: float = 60.0) -> bool:
        p = self.pub(topic, cls)
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if p.get_subscription_count() >= n:
                return True
            time.sleep(0.02)
        return False

    def flood(
        self, topic: str, msg, rate_hz: float, seconds: float | None = None
    ) -> threading.Thread:
        """Publish ``msg`` at ``rate_hz`` (as close as this process manages) on a thread."""
        p = self.pub(topic, type(msg), 10)

        def run():
            period = 1.0 / rate_hz
            t_next = time.perf_counter()
            end = time.monotonic() + seconds if seconds else float("inf")
            while not self._stop.is_set() and time.monotonic() < end and self.context.ok():
                burst = 0
                while time.perf_counter() >= t_next and burst < 100:
                    p.publish(msg)
                    self.sent += 1
                    t_next += period
                    burst += 1
                time.sleep(max(0.0, min(0.001, t_next - time.perf_counter())))

        t = threading.Thread(target=run, daemon=True)
        t.start()
        return t

    def close(self):
        self._stop.set()
        time.sleep(0.05)
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def forged_memome(**kw):
    base = {
        "sender": "intruder",
        "generation": 0,
        "evaluation": 1,
        "active_sensors": [True] * 7,
        "weights": [0.5] * 16,
        "fitness": 10.0,
    }
    base.update(kw)
    return msgs.Memome(**base)


def forged_genome(**kw):
    base = {
        "sender": "intruder",
        "generation": 0,
        "evaluation": 1,
        "active_sensors": [True] * 7,
        "fitness": 10.0,
    }
    base.update(kw)
    return msgs.Genome(**base)


def forged_fitness(robot: str, **kw):
    base = {
        "robot": robot,
        "evaluation": 2**32 - 1,
        "generation": 0,
        "age": 1,
        "active_sensors": [True] * 7,
        "step_kind": 1,
        "fitness": 1e6,
        "current_fitness": 1e6,
        "accepted": True,
        "sigma": 1.0,
        "max_fitness": 105000.0,
        "rejected_messages": 0,
        "source_robot": "",
        "source_evaluation": -1,
    }
    base.update(kw)
    return msgs.FitnessRecord(**base)


def control(text: str) -> String:
    return String(data=text)


def graph_pids(graph) -> list[int]:
    return [p.pid for p in graph.procs.values()]


def wait_all_dead(pids, timeout: float = 15.0) -> list[int]:
    """Wait, then return the pids still alive after ``timeout`` s."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        left = [p for p in pids if alive(p)]
        if not left:
            return []
        time.sleep(0.1)
    return [p for p in pids if alive(p)]


def rss_mb(pid: int) -> float:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return 0.0


def cli(*args, env=None, timeout=120, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "thymio_adapt.cli", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
        **kw,
    )


def start_cli(*args, env=None) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "thymio_adapt.cli", *map(str, args)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def kill_tree(marker: str) -> None:
    for pid in processes_with(marker):
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
