"""The lock-step messages written and read as bytes (thymio_adapt.ros.topics) are rclpy's CDR."""

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from rclpy.serialization import deserialize_message, serialize_message
from thymio_adapt_msgs.msg import ArenaTick, SimWheels

from thymio_adapt.ros import topics

NAMES = [f"thymio_{i}" for i in range(6)]


def test_arena_tick_bytes_are_the_message_rclpy_reads():
    wire = topics.ArenaTickWire(NAMES, 7)
    readings = np.arange(42, dtype=np.float64) * 1.5 - 3.0
    msg = deserialize_message(wire.pack(12, 345, 2**40 + 7, readings, 2**35 + 3), ArenaTick)
    assert (msg.stamp.sec, msg.stamp.nanosec, msg.tick) == (12, 345, 2**40 + 7)
    assert msg.broadcasts == 2**35 + 3
    assert list(msg.robots) == NAMES
    assert list(msg.proximity) == readings.tolist()
    # the template is reused: the next tick carries its own values, not the first's
    msg = deserialize_message(wire.pack(13, 0, 8, readings[::-1].copy(), 4), ArenaTick)
    assert msg.tick == 8 and msg.broadcasts == 4
    assert list(msg.proximity) == readings[::-1].tolist()


def test_arena_tick_refuses_a_wrong_number_of_readings():
    wire = topics.ArenaTickWire(NAMES, 7)
    with pytest.raises(ValueError, match="41 readings"):
        wire.pack(0, 0, 0, np.zeros(41))


@pytest.mark.parametrize("robot", ["thymio_0", "thymio_3", "thymio_5"])
def test_reader_takes_its_own_row_of_rclpy_serialised_ticks(robot):
    readings = np.arange(42, dtype=float)
    raw = serialize_message(
        ArenaTick(
            robots=NAMES, proximity=readings.tolist(), tick=99, broadcasts=17, stamp=Time(sec=4)
        )
    )
    reader = topics.ArenaTickReader(robot, 7)
    assert reader.read(raw) is None  # layout unknown until learned
    assert list(reader.learn(raw).robots) == NAMES
    row = NAMES.index(robot)
    assert reader.read(raw) == (4, 0, 99, tuple(readings[7 * row:7 * row + 7]), 17)


def test_reader_asks_to_learn_again_when_the_layout_changes():
    reader = topics.ArenaTickReader("thymio_1", 7)
    reader.learn(serialize_message(ArenaTick(robots=NAMES, proximity=[0.0] * 42)))
    other = serialize_message(ArenaTick(robots=NAMES[::-1], proximity=[1.0] * 42))
    assert reader.read(other) is None  # same size, other names: not read by the old offsets
    fewer = serialize_message(ArenaTick(robots=NAMES[:2], proximity=[1.0] * 14))
    assert reader.read(fewer) is None
    reader.learn(other)
    assert reader.read(other)[3] == (1.0,) * 7


def test_reader_does_not_read_rows_of_another_sensor_count():
    reader = topics.ArenaTickReader("thymio_1", 5)
    raw = serialize_message(ArenaTick(robots=NAMES, proximity=[0.0] * 42))
    reader.learn(raw)
    assert reader.read(raw) is None


def test_reader_of_a_robot_not_in_the_arena_reads_nothing():
    reader = topics.ArenaTickReader("thymio_9", 7)
    raw = serialize_message(ArenaTick(robots=NAMES, proximity=[0.0] * 42))
    reader.learn(raw)
    assert reader.read(raw) is None


def test_wheels_bytes_round_trip_through_rclpy():
    raw = topics.pack_wheels(3, 500, 2**33, -123.5, 456.25, 2**34 + 1)
    assert raw == serialize_message(
        SimWheels(
            stamp=Time(sec=3, nanosec=500),
            tick=2**33,
            left=-123.5,
            right=456.25,
            broadcasts=2**34 + 1,
        )
    )
    assert topics.unpack_wheels(raw) == (2**33, -123.5, 456.25, 2**34 + 1)
    assert topics.unpack_wheels(raw[:-1]) is None
    assert topics.unpack_wheels(b"\x00\x00\x00\x00" + raw[4:]) is None  # not little-endian CDR
