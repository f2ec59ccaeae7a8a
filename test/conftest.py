"""
Shared test fixtures: small configurations, the ROS environment, the world backends under test.

The ROS environment is set here, before any test module imports rclpy: DDS discovery stays on
this host (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``), ROS logs go to a temporary folder (not
``~/.ros/log``), and the session runs in a ROS domain of its own (``tools/test`` picks one;
otherwise a random one here). Tests that start graphs take a fresh domain each from
:func:`ros_domain`.
"""

from __future__ import annotations

import atexit
import os
import random
import shutil
import signal
import tempfile

# rcl writes every node's log file under ROS_LOG_DIR, by default ~/.ros/log, and the ros2 tools
# keep state under ROS_HOME (~/.ros): a test run writes nothing into the home directory
for _var, _prefix in (("ROS_LOG_DIR", "thymio_test_ros_log_"), ("ROS_HOME", "thymio_test_ros_")):
    if _var not in os.environ:
        os.environ[_var] = tempfile.mkdtemp(prefix=_prefix)
        atexit.register(shutil.rmtree, os.environ[_var], True)

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_LOCALHOST_ONLY", None)  # deprecated in Jazzy, conflicts with the above
os.environ.pop("ROS_STATIC_PEERS", None)
os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randrange(100, 200)))
os.environ.setdefault("MPLBACKEND", "Agg")

# A suite started in the background of a non-interactive shell (``cmd &``, nohup) inherits SIGINT
# ignored, and so would every study command the interrupt tests start and then stop with SIGINT:
# give the children the default disposition (a handler here is reset to it at exec).
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

import pytest  # noqa: E402

from thymio_adapt.config import config_from_dict  # noqa: E402

#: world backends the world-interface tests run on: (backend name, extra world-section fields).
#: A new backend joins with one line: ``WORLD_BACKENDS.append(("planar", {}))``.
WORLD_BACKENDS: list[tuple[str, dict]] = [
    ("pybullet", {}),
    ("pybullet", {"sensing": "raytest", "body_shape": "cylinder"}),
    ("planar", {}),
]

_domains = [
    d
    for d in random.Random(os.getpid()).sample(range(100, 200), 60)
    if str(d) != os.environ.get("ROS_DOMAIN_ID")
]


def small_config(**kw):
    """Return a small, fast swarm with social learning and evolution on (override anything)."""
    base = {
        "name": "graph_test",
        "robots": 3,
        "evaluations": 6,
        "seed": 11,
        "social": {"enabled": True, "threshold": 0.0},
        "evolution": {"enabled": True, "lifetime": 3},
    }
    base.update(kw)
    return config_from_dict(base)


def new_domain() -> int:
    """Return a ROS domain id no other graph of this session uses."""
    return _domains.pop()


@pytest.fixture
def ros_domain() -> int:
    return new_domain()


@pytest.fixture
def ros_context():
    """Yield an rclpy context of its own on the session's domain (shut down afterwards)."""
    import rclpy

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ["ROS_DOMAIN_ID"]))
    try:
        yield context
    finally:
        rclpy.shutdown(context=context)


def world_id(param) -> str:
    name, extra = param
    return name + "".join(f"-{v}" for v in extra.values())


@pytest.fixture(params=WORLD_BACKENDS, ids=world_id)
def world_backend(request):
    """
    ``make(n, seed=0, start_poses=None, **fields)``.

    A world of this backend, built through ``make_world`` from its validated config section only;
    closed at teardown.
    """
    import numpy as np

    from thymio_adapt.world import make_world

    name, extra = request.param
    made = []

    def make(n, seed=0, start_poses=None, **fields):
        cfg = config_from_dict({"robots": n, "world": {"backend": name, **extra, **fields}})
        kw = {} if start_poses is None else {"start_poses": np.asarray(start_poses, dtype=float)}
        w = make_world(
            cfg.world,
            n,
            cfg.timing.control_period,
            np.random.default_rng(seed),
            cfg.robot_model(),
            **kw,
        )
        made.append(w)
        return w

    yield make
    for w in made:
        w.close()


class OutsideNode:
    """
    An outside tool's rclpy node (``name``) in a context of its own, spun in a thread.

    Subclasses add their subscriptions or clients in ``setup(node)``.
    """

    spin_period = 0.05

    def __init__(self, domain: int, name: str):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self._rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node(name, context=self.context)
        self.subs = []
        self.setup(self.node)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._stop = False
        import threading

        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def setup(self, node) -> None:
        """Create subscriptions (into ``self.subs``) or clients on ``node``."""

    def _spin(self):
        while not self._stop and self.context.ok():
            self.executor.spin_once(timeout_sec=self.spin_period)

    def wait_matched(self, timeout=60.0) -> bool:
        """Wait until every subscription has a publisher (True once it has)."""
        import time

        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if all(s.get_publisher_count() > 0 for s in self.subs):
                return True
            time.sleep(0.02)
        return False

    def close(self):
        self._stop = True
        self.thread.join(timeout=5)
        self.node.destroy_node()
        self._rclpy.shutdown(context=self.context)
