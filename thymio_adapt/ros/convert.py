"""Conversions between the ROS-free records and the rclpy messages of thymio_adapt_msgs."""

from __future__ import annotations

from builtin_interfaces.msg import Time
from thymio_adapt_msgs.msg import FitnessRecord as FitnessMsg
from thymio_adapt_msgs.msg import Genome as GenomeMsg
from thymio_adapt_msgs.msg import Memome as MemomeMsg

from thymio_adapt.bags.convert import message_fields, record_from_message
from thymio_adapt.records import FitnessRecord, GenomeBroadcast, MemomeBroadcast

_MSG = {GenomeBroadcast: GenomeMsg, MemomeBroadcast: MemomeMsg, FitnessRecord: FitnessMsg}


def to_time(seconds: float) -> Time:
    ns = int(round(seconds * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def from_time(t: Time) -> float:
    return t.sec + t.nanosec * 1e-9


def to_ros(rec):
    """Return the rclpy message of a GenomeBroadcast, MemomeBroadcast or FitnessRecord."""
    return _MSG[type(rec)](stamp=to_time(rec.stamp), **message_fields(rec))


def genome_from_ros(msg: GenomeMsg) -> GenomeBroadcast:
    return record_from_message(GenomeBroadcast, msg, from_time(msg.stamp))


def memome_from_ros(msg: MemomeMsg) -> MemomeBroadcast:
    return record_from_message(MemomeBroadcast, msg, from_time(msg.stamp))
