"""
RunControl: start/stop commands are taken only with the run's id, whatever order they come in.

A node started without a ``run_id`` (by hand) adopts the id of the supervisor's latched
roster, unless the roster carries none (a launcher's run, whose nodes all get the id as a
parameter); the start command is latched too, so a late node may get it before the roster. It must
be judged once the roster is in, not rejected for want of an id (the launch then hung forever).
Real rclpy nodes in a context of their own.
"""

from __future__ import annotations

import time

import pytest

rclpy = pytest.importorskip("rclpy")

from std_msgs.msg import String  # noqa: E402

from thymio_adapt.adapt.roster import ROSTER_TOPIC, Roster, control_message  # noqa: E402
from thymio_adapt.ros import topics  # noqa: E402
from thymio_adapt.ros.control import EARLY_KEPT, RunControl  # noqa: E402

RUN_ID = "0123456789abcdef0123456789abcdef"


class Pair:
    """A node with a RunControl (no run_id) and a supervisor-like node with latched publishers."""

    def __init__(self, context):
        self.node = rclpy.create_node("arena", context=context)
        self.sup = rclpy.create_node("supervisor", context=context)
        self.starts, self.stops = [], []
        on_start, on_stop = self.starts.append, self.stops.append
        self.control = RunControl(self.node, on_start=on_start, on_stop=on_stop)
        self.pubs = {
            t: self.sup.create_publisher(String, t, topics.LATCHED_QOS)
            for t in (topics.START, topics.STOP, ROSTER_TOPIC)
        }
        self.executor = rclpy.executors.SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.executor.add_node(self.sup)

    def publish(self, topic: str, text: str) -> None:
        """Publish ``text`` and spin until the node's subscription has taken it."""
        sub = next(s for s in self.node.subscriptions if s.topic_name == topic)
        end = time.monotonic() + 20
        while self.pubs[topic].get_subscription_count() < 1 and time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)
        taken = []
        handler = sub.callback
        sub.callback = lambda m: (handler(m), taken.append(m))
        self.pubs[topic].publish(String(data=text))
        while not taken and time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)
        sub.callback = handler
        assert taken, f"{topic} not delivered"

    def roster(self, run_id: str = RUN_ID) -> str:
        return Roster(("thymio_0",), 10, 1.0, run_id).to_json()

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.sup.destroy_node()


@pytest.fixture
def pair(ros_context):
    p = Pair(ros_context)
    yield p
    p.close()


def test_a_start_before_the_roster_is_taken_once_the_roster_is_in(pair):
    pair.publish(topics.START, control_message("start", RUN_ID, "graph_test seed 0"))
    assert pair.starts == [] and pair.control.rejected == 0  # not judged yet
    pair.publish(ROSTER_TOPIC, pair.roster())
    assert pair.starts == ["graph_test seed 0"] and pair.control.rejected == 0
    assert pair.control.run_id == RUN_ID


def test_commands_before_the_roster_without_its_id_are_rejected_then(pair):
    pair.publish(topics.STOP, control_message("stop", "f" * 32))
    pair.publish(topics.START, "start")
    pair.publish(ROSTER_TOPIC, pair.roster())
    assert pair.starts == [] and pair.stops == [] and pair.control.rejected == 2
    pair.publish(topics.STOP, control_message("stop", RUN_ID))  # after the roster: at once
    assert pair.stops == [""] and pair.control.rejected == 2


def test_a_flood_before_the_roster_keeps_only_the_newest_commands(pair):
    for i in range(EARLY_KEPT + 5):
        pair.publish(topics.STOP, control_message("stop", f"{i:032x}"))
    pair.publish(ROSTER_TOPIC, pair.roster())
    assert pair.control.rejected == EARLY_KEPT and pair.stops == []


def test_a_roster_after_the_first_is_not_adopted(pair):
    pair.publish(ROSTER_TOPIC, pair.roster())
    pair.publish(ROSTER_TOPIC, pair.roster("e" * 32))
    pair.publish(topics.START, control_message("start", "e" * 32))
    assert pair.starts == [] and pair.control.run_id == RUN_ID and pair.control.rejected == 1


def test_a_roster_without_an_id_is_not_adopted_and_the_commands_wait(pair):
    pair.publish(topics.START, control_message("start", RUN_ID))
    pair.publish(ROSTER_TOPIC, pair.roster(""))  # a launcher's supervisor keeps the id off
    assert pair.starts == [] and pair.control.run_id == "" and pair.control.rejected == 0
    pair.publish(ROSTER_TOPIC, pair.roster())  # a roster with one is still taken (by hand)
    assert pair.starts == [""] and pair.control.run_id == RUN_ID


def test_the_published_roster_keeps_a_given_id_off_the_graph():
    from thymio_adapt.adapt.roster import public_roster

    roster = Roster(("thymio_0",), 10, 1.0, RUN_ID)
    assert Roster.from_json(public_roster(roster, given=True)).run_id == ""
    assert Roster.from_json(public_roster(roster, given=False)).run_id == RUN_ID
    assert Roster.from_json(public_roster(roster, given=True)).robots == ("thymio_0",)
