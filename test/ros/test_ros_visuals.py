"""
The swarm as RViz and Foxglove see it: TF per robot, namespaced Range frames, the URDF, markers.

An outside node subscribes while a real graph runs (separate processes over DDS, loopback only).
"""

import xml.dom.minidom
from pathlib import Path

import pytest
from conftest import OutsideNode, new_domain, small_config
from support.holds import run_held
from support.node_waits import wait_for

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("thymio_adapt_msgs.msg")
tf2 = pytest.importorskip("tf2_msgs.msg")

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import Range  # noqa: E402
from std_msgs.msg import String  # noqa: E402
from visualization_msgs.msg import MarkerArray  # noqa: E402

from thymio_adapt.robots import robot_model  # noqa: E402
from thymio_adapt.robots.urdf import robot_urdf  # noqa: E402
from thymio_adapt.ros.launcher import run_graph  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
LATCHED = QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def test_shipped_urdf_is_built_from_the_robot_model():
    text = (ROOT / "urdf" / "thymio.urdf").read_text()
    assert text == robot_urdf(robot_model("thymio"))
    links = {
        e.getAttribute("name")
        for e in xml.dom.minidom.parseString(text).getElementsByTagName("link")
    }
    assert {"base_link", "proximity_left_link", "proximity_rear_right_link"} <= links


class Watcher(OutsideNode):
    """What RViz would subscribe to, in a context of its own, spun in a thread."""

    def __init__(self, domain: int, robots: list[str]):
        self.got: dict[str, list] = {}
        self._robots = robots
        super().__init__(domain, "rviz_like")

    def setup(self, node):
        robots = self._robots
        topics = [
            (tf2.TFMessage, "/tf", 100),
            (tf2.TFMessage, "/tf_static", LATCHED),
            (MarkerArray, "/arena/walls", LATCHED),
            (MarkerArray, "/arena/robots", 10),
            (DiagnosticArray, "/diagnostics", 100),
            (Clock, "/clock", 100),
        ]
        for r in robots:
            topics += [
                (Range, f"/{r}/proximity/center", 100),
                (Odometry, f"/{r}/odom", 100),
                (String, f"/{r}/robot_description", LATCHED),
            ]
        self.subs = [
            node.create_subscription(
                t, name, lambda m, n=name: self.got.setdefault(n, []).append(m), q
            )
            for t, name, q in topics
        ]

    def hal_links(self) -> set[str]:
        """Return the robots whose HAL's link state came on /diagnostics."""
        return {
            s.hardware_id
            for m in self.got.get("/diagnostics", [])
            for s in m.status
            if s.name.endswith("hal: link")
        }


@pytest.mark.slow
@pytest.mark.moment
def test_a_subscriber_sees_tf_for_every_robot_and_range_frames_that_differ_per_robot(tmp_path):
    cfg = small_config(robots=2, evaluations=25)
    robots = ["thymio_0", "thymio_1"]
    domain = new_domain()
    watcher = Watcher(domain, robots)
    matched = []

    def once_matched(graph):
        matched.append(watcher.wait_matched())
        if not matched[-1]:
            return
        # not "the run lasts long enough": held (the arena stopped), the run cannot end while the
        # watcher waits for what comes once a second (each HAL's /diagnostics); once continued,
        # evaluations are left (run_held checks it) for the per-tick topics
        with run_held(graph):
            wait_for(lambda: watcher.hal_links() == set(robots), 2.5, "/diagnostics of each HAL")

    try:
        code, _ = run_graph(
            cfg,
            tmp_path,
            show_progress=False,
            domain_id=domain,
            timeout=180,
            on_start=once_matched,
        )
    finally:
        watcher.close()
    assert code == 0 and matched == [True]
    got = watcher.got
    # REP 105: <robot>/odom -> <robot>/base_link for every robot, ground truth of the arena
    moving = {
        (t.header.frame_id, t.child_frame_id) for m in got["/tf"] for t in m.transforms
        if t.child_frame_id.endswith("/base_link")
    }
    assert moving == {(f"{r}/odom", f"{r}/base_link") for r in robots}
    # world -> <robot>/odom (the identity) and <robot>/base_link -> the body and each
    # <robot>/proximity_<name>_link, latched
    static = {
        (t.header.frame_id, t.child_frame_id) for m in got["/tf_static"] for t in m.transforms
    }
    for r in robots:
        assert ("world", f"{r}/odom") in static
        assert (f"{r}/base_link", f"{r}/proximity_center_link") in static
        assert (f"{r}/base_link", f"{r}/body_link") in static
        assert len([s for s in static if s[0] == f"{r}/base_link"]) == 8  # body + 7 sensors
    # Range frames differ per robot and match the TF frames; the driver's limits
    for r in robots:
        frames = {m.header.frame_id for m in got[f"/{r}/proximity/center"]}
        assert frames == {f"{r}/proximity_center_link"}
        m = got[f"/{r}/proximity/center"][0]
        assert (m.min_range, m.max_range, m.field_of_view) == pytest.approx((0.0215, 0.14, 0.3))
        odom = got[f"/{r}/odom"]
        assert (odom[-1].header.frame_id, odom[-1].child_frame_id) == (f"{r}/odom",
                                                                       f"{r}/base_link")
        assert got[f"/{r}/robot_description"][0].data == robot_urdf(robot_model("thymio"))
    # the robots move: their poses are not all the same
    xs = {round(t.transform.translation.x, 4) for m in got["/tf"] for t in m.transforms}
    assert len(xs) > 10
    assert got["/arena/walls"][0].markers and got["/arena/robots"]
    assert watcher.hal_links() == set(robots)
    # /clock at every control tick: consecutive stamps 50 ms apart
    stamps = sorted({c.clock.sec * 10**9 + c.clock.nanosec for c in got["/clock"]})
    steps = {b - a for a, b in zip(stamps, stamps[1:])}
    assert min(steps) == 50_000_000
