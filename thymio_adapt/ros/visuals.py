"""
What RViz and Foxglove need to show the swarm: TF, odometry, the URDF, markers, diagnostics.

Frames (REP 105 names, one set per robot, prefixed with the robot's namespace):

- ``world``: the arena frame (origin at the centre of the free floor, x east, y north);
- ``<robot>/odom``: the robot's odometry frame (REP 105: continuous, the parent of
  ``base_link``); in simulation the arena publishes it, latched on ``/tf_static``, as ``world``
  itself (``world → <robot>/odom`` the identity: ground truth has no drift);
- ``<robot>/base_link``: the robot, on the floor at the midpoint of its wheel axis; the arena
  publishes ``<robot>/odom → <robot>/base_link`` (ground truth) on ``/tf`` and
  ``/<robot>/odom`` (``nav_msgs/Odometry`` in ``<robot>/odom``); a real robot's HAL publishes
  the same two integrated from its wheel speeds;
- ``<robot>/proximity_<name>_link``: each horizontal proximity sensor, a static transform from
  ``base_link`` (``/tf_static``) at the pose of the robot model; the HAL's Range messages name
  these frames.

The HAL also publishes its robot's URDF, latched, on ``<robot>/robot_description`` (RViz:
RobotModel display with "TF prefix" = the robot), and its link state on ``/diagnostics``. The
arena publishes its walls, latched, as a ``visualization_msgs/MarkerArray`` on ``/arena/walls``
and the robot bodies on ``/arena/robots``. Per-tick messages are built only while somebody
subscribes, so a graph nobody watches runs as fast as before.

``tf2_msgs`` is not among the PyPI ROS wheels: the venv builds it (tools/ros_deps/tf2_msgs); a
ROS install has it. Without it, TF is skipped with one warning and everything else works.
"""

from __future__ import annotations

import math
import time

from geometry_msgs.msg import Point, TransformStamped
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA, String
from visualization_msgs.msg import Marker, MarkerArray

from thymio_adapt.robots.urdf import BODY_Z, joints, robot_urdf

WORLD_FRAME = "world"
TF = "/tf"
TF_STATIC = "/tf_static"
ODOM = "odom"
ROBOT_DESCRIPTION = "robot_description"
JOINT_STATES = "joint_states"
WALLS = "/arena/walls"
ROBOTS = "/arena/robots"

#: tf2_ros's QoS of /tf and /tf_static (DynamicBroadcasterQoS, StaticBroadcasterQoS)
TF_QOS = QoSProfile(
    depth=100, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST
)
STATIC_QOS = QoSProfile(
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
    history=HistoryPolicy.KEEP_LAST,
)
#: robot_state_publisher's QoS of robot_description (late RViz displays still get it)
LATCHED = STATIC_QOS
ODOM_QOS = QoSProfile(
    depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST
)


def tf_message_type():
    """``tf2_msgs/msg/TFMessage``, or None when tf2_msgs is not installed."""
    try:
        from tf2_msgs.msg import TFMessage
    except ImportError:
        return None
    return TFMessage


def frame_prefix(namespace: str) -> str:
    """``thymio_0/`` for the namespace ``/thymio_0``; empty at the root."""
    ns = namespace.strip("/")
    return f"{ns}/" if ns else ""


def _yaw_quaternion(q, yaw: float) -> None:
    q.x = q.y = 0.0
    q.z = math.sin(0.5 * yaw)
    q.w = math.cos(0.5 * yaw)


def rpy_quaternion(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of the URDF rotation rpy (fixed axes: roll about x, then pitch, then yaw)."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    )


def _multiply(a, b) -> tuple[float, float, float, float]:
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def joint_transform(stamp, prefix: str, joint, angle: float = 0.0) -> TransformStamped:
    """
    ``<prefix><parent> → <prefix><child>`` of a URDF joint.

    At ``angle`` [rad] about its axis (a continuous or revolute joint; 0 for a fixed one).
    """
    t = TransformStamped()
    t.header.stamp = stamp
    t.header.frame_id = prefix + joint.parent
    t.child_frame_id = prefix + joint.child
    tr = t.transform.translation
    tr.x, tr.y, tr.z = joint.xyz
    q = rpy_quaternion(*joint.rpy)
    if angle:
        ax, ay, az = joint.axis
        s = math.sin(0.5 * angle)
        q = _multiply(q, (ax * s, ay * s, az * s, math.cos(0.5 * angle)))
    r = t.transform.rotation
    r.x, r.y, r.z, r.w = q
    return t


def transform(
    stamp, parent: str, child: str, x: float, y: float, z: float, yaw: float
) -> TransformStamped:
    t = TransformStamped()
    t.header.stamp = stamp
    t.header.frame_id = parent
    t.child_frame_id = child
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = x, y, z
    _yaw_quaternion(t.transform.rotation, yaw)
    return t


def odometry(
    stamp, parent: str, child: str, x: float, y: float, yaw: float, linear: float, angular: float
) -> Odometry:
    m = Odometry()
    m.header.stamp = stamp
    m.header.frame_id = parent
    m.child_frame_id = child
    m.pose.pose.position.x, m.pose.pose.position.y = x, y
    _yaw_quaternion(m.pose.pose.orientation, yaw)
    m.twist.twist.linear.x = linear
    m.twist.twist.angular.z = angular
    return m


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


# -- one robot (the HAL) ----------------------------------------------------------------------
class RobotFrames:
    """
    A robot's URDF and a transform for every link it names, as robot_state_publisher gives them.

    ``<robot>/robot_description`` (latched); every fixed joint (the body, the sensors) on
    ``/tf_static``; the wheels' continuous joints from the wheel speeds, on ``joint_states``
    (``sensor_msgs/JointState``) and ``/tf`` (:meth:`wheels_turned`, :meth:`publish_wheels`; only
    while somebody listens).
    """

    def __init__(self, node, model, prefix: str):
        self.prefix = prefix
        self.model = model
        urdf = robot_urdf(model)
        self.description_pub = node.create_publisher(String, ROBOT_DESCRIPTION, LATCHED)
        self.description_pub.publish(String(data=urdf))
        all_joints = joints(urdf)
        #: the moving joints: the wheels (left first), their angles [rad]
        self.wheels = [j for j in all_joints if j.kind in ("continuous", "revolute")]
        self.angles = [0.0] * len(self.wheels)
        self._listeners_until = -math.inf
        self._heard = (False, False)
        self.joint_pub = node.create_publisher(JointState, JOINT_STATES, TF_QOS)
        TFMessage = tf_message_type()
        self.TFMessage = TFMessage
        self.static_pub = self.tf_pub = None
        if TFMessage is None:
            node.get_logger().warning(
                "tf2_msgs is not installed: no TF (see thymio_adapt.ros.visuals)"
            )
            return
        stamp = node.get_clock().now().to_msg()
        transforms = [joint_transform(stamp, prefix, j) for j in all_joints if j.kind == "fixed"]
        self.static_pub = node.create_publisher(TFMessage, TF_STATIC, STATIC_QOS)
        self.static_pub.publish(TFMessage(transforms=transforms))
        self.tf_pub = node.create_publisher(TFMessage, TF, TF_QOS)

    def wheels_turned(self, left: float, right: float, dt: float) -> None:
        """Turn the wheels for ``dt`` seconds at (left, right) [speed units]."""
        m = self.model
        for k, j in enumerate(self.wheels):
            speed = left if "left" in j.name else right
            self.angles[k] += speed / m.speed_units_per_mps / m.wheel_radius * dt

    def publish_wheels(self, stamp) -> None:
        """Publish the wheel joints' state and transforms (nothing while nobody listens)."""
        now = time.monotonic()
        if now >= self._listeners_until:  # asking DDS costs more than a tick: once a second
            self._listeners_until = now + 1.0
            self._heard = (
                self.joint_pub.get_subscription_count() > 0,
                self.tf_pub is not None and self.tf_pub.get_subscription_count() > 0,
            )
        joint_heard, tf_heard = self._heard
        if joint_heard:
            msg = JointState(name=[j.name for j in self.wheels], position=list(self.angles))
            msg.header.stamp = stamp
            self.joint_pub.publish(msg)
        if tf_heard:
            self.tf_pub.publish(
                self.TFMessage(
                    transforms=[
                        joint_transform(stamp, self.prefix, j, a)
                        for j, a in zip(self.wheels, self.angles)
                    ]
                )
            )


class WheelOdometry:
    """Dead reckoning from wheel speeds (a real robot): ``odom → base_link`` and ``odom``."""

    def __init__(self, node, model, prefix: str):
        self.model = model
        self.parent, self.child = f"{prefix}odom", f"{prefix}base_link"
        self.x = self.y = self.yaw = 0.0
        self.odom_pub = node.create_publisher(Odometry, ODOM, ODOM_QOS)
        TFMessage = tf_message_type()
        self.TFMessage = TFMessage
        self.tf_pub = (
            node.create_publisher(TFMessage, TF, TF_QOS) if TFMessage is not None else None
        )

    def update(self, left: float, right: float, dt: float) -> None:
        """Integrate ``dt`` seconds at wheel speeds (left, right) [speed units] (midpoint rule)."""
        v, w = self.model.wheels_to_twist(left, right)
        self.v, self.w = v, w
        mid = self.yaw + 0.5 * w * dt
        self.x += v * dt * math.cos(mid)
        self.y += v * dt * math.sin(mid)
        self.yaw = _wrap(self.yaw + w * dt)

    def publish(self, stamp) -> None:
        if self.odom_pub.get_subscription_count():
            self.odom_pub.publish(
                odometry(
                    stamp,
                    self.parent,
                    self.child,
                    self.x,
                    self.y,
                    self.yaw,
                    getattr(self, "v", 0.0),
                    getattr(self, "w", 0.0),
                )
            )
        if self.tf_pub is not None and self.tf_pub.get_subscription_count():
            self.tf_pub.publish(
                self.TFMessage(
                    transforms=[
                        transform(stamp, self.parent, self.child, self.x, self.y, 0.0, self.yaw)
                    ]
                )
            )


# -- the whole arena (simulation) -------------------------------------------------------------
def _color(r: float, g: float, b: float, a: float = 1.0) -> ColorRGBA:
    return ColorRGBA(r=r, g=g, b=b, a=a)


def wall_markers(arena, stamp) -> MarkerArray:
    """Return the arena's walls as CUBE markers in ``world`` (one per wall)."""
    out = MarkerArray()
    for i, w in enumerate(getattr(arena, "walls", ()) or ()):
        cx, cy, half_length, half_thickness, yaw = w.box()
        m = Marker()
        m.header.stamp = stamp
        m.header.frame_id = WORLD_FRAME
        m.ns, m.id, m.type, m.action = "walls", i, Marker.CUBE, Marker.ADD
        m.pose.position.x, m.pose.position.y, m.pose.position.z = cx, cy, 0.5 * w.height
        _yaw_quaternion(m.pose.orientation, yaw)
        m.scale.x, m.scale.y, m.scale.z = 2 * half_length, 2 * half_thickness, w.height
        m.color = _color(0.55, 0.35, 0.2)
        m.frame_locked = True
        out.markers.append(m)
    return out


class ArenaVisuals:
    """Per-tick ground truth of the simulated world, built only while somebody subscribes."""

    def __init__(self, node, world, robots: list[str], model, control_period: float):
        from thymio_adapt.ros import topics

        self.world, self.robots, self.model = world, list(robots), model
        self.period = control_period
        self.TFMessage = tf_message_type()
        self.tf_pub = (
            node.create_publisher(self.TFMessage, TF, TF_QOS)
            if self.TFMessage is not None
            else None
        )
        self.odom_pubs = [
            node.create_publisher(Odometry, topics.robot_topic(r, ODOM), ODOM_QOS)
            for r in self.robots
        ]
        self.robots_pub = node.create_publisher(MarkerArray, ROBOTS, ODOM_QOS)
        if self.TFMessage is not None:  # world -> <robot>/odom: the identity, latched
            self.static_pub = node.create_publisher(self.TFMessage, TF_STATIC, STATIC_QOS)
            now = node.get_clock().now().to_msg()
            self.static_pub.publish(self.TFMessage(transforms=[
                transform(now, WORLD_FRAME, f"{r}/{ODOM}", 0.0, 0.0, 0.0, 0.0)
                for r in self.robots
            ]))
        self.walls_pub = node.create_publisher(MarkerArray, WALLS, LATCHED)
        self.walls_pub.publish(
            wall_markers(getattr(world, "arena", None), node.get_clock().now().to_msg())
        )
        self._last = None  # poses of the previous tick, for the odometry's twist

    def wanted(self) -> bool:
        """Whether anybody listens to a per-tick topic (a few C calls)."""
        return bool(
            (self.tf_pub is not None and self.tf_pub.get_subscription_count())
            or self.robots_pub.get_subscription_count()
            or any(p.get_subscription_count() for p in self.odom_pubs)
        )

    def publish(self, stamp) -> None:
        if not self.wanted():
            self._last = None
            return
        poses = self.world.poses()
        if self.tf_pub is not None and self.tf_pub.get_subscription_count():
            self.tf_pub.publish(
                self.TFMessage(
                    transforms=[
                        transform(
                            stamp,
                            f"{r}/{ODOM}",
                            f"{r}/base_link",
                            float(p[0]),
                            float(p[1]),
                            0.0,
                            float(p[2]),
                        )
                        for r, p in zip(self.robots, poses)
                    ]
                )
            )
        last = self._last
        for i, (r, pub) in enumerate(zip(self.robots, self.odom_pubs)):
            if not pub.get_subscription_count():
                continue
            x, y, yaw = (float(v) for v in poses[i])
            linear = angular = 0.0
            if last is not None:
                dx, dy = x - last[i][0], y - last[i][1]
                linear = (dx * math.cos(yaw) + dy * math.sin(yaw)) / self.period
                angular = _wrap(yaw - last[i][2]) / self.period
            frame = f"{r}/{ODOM}"
            pub.publish(odometry(stamp, frame, f"{r}/base_link", x, y, yaw, linear, angular))
        if self.robots_pub.get_subscription_count():
            self.robots_pub.publish(self._robot_markers(stamp, poses))
        self._last = [tuple(float(v) for v in p) for p in poses]

    def _robot_markers(self, stamp, poses) -> MarkerArray:
        out = MarkerArray()
        m_ = self.model
        for i, (r, p) in enumerate(zip(self.robots, poses)):
            x, y, yaw = (float(v) for v in p)
            body = Marker()
            body.header.stamp = stamp
            body.header.frame_id = WORLD_FRAME
            body.ns, body.id, body.type = "bodies", i, Marker.CYLINDER
            body.pose.position.x = x + m_.body_offset * math.cos(yaw)
            body.pose.position.y = y + m_.body_offset * math.sin(yaw)
            body.pose.position.z = BODY_Z
            _yaw_quaternion(body.pose.orientation, yaw)
            body.scale.x = body.scale.y = 2 * m_.body_radius
            body.scale.z = m_.body_height
            body.color = _color(0.9, 0.9, 0.9)
            heading = Marker()
            heading.header = body.header
            heading.ns, heading.id, heading.type = "heading", i, Marker.ARROW
            heading.points = [
                Point(x=x, y=y, z=2 * BODY_Z),
                Point(x=x + 0.1 * math.cos(yaw), y=y + 0.1 * math.sin(yaw), z=2 * BODY_Z),
            ]
            heading.scale.x, heading.scale.y, heading.scale.z = 0.01, 0.02, 0.02
            heading.color = _color(0.1, 0.4, 0.9)
            label = Marker()
            label.header = body.header
            label.ns, label.id, label.type = "names", i, Marker.TEXT_VIEW_FACING
            label.pose.position.x, label.pose.position.y, label.pose.position.z = x, y, 0.1
            label.scale.z = 0.05
            label.color = _color(0.1, 0.1, 0.1)
            label.text = r
            out.markers += [body, heading, label]
        return out
