"""
The generated ROS 2 interface package ``thymio_adapt_msgs`` (built from msg_defs/).

Checks that the three messages import and construct, that their constants are right, that
rclpy's CDR serialisation round-trips, that a Genome really travels over DDS inside one
process, and that rclpy's CDR bytes and rosbags' agree (rosbags reads and writes the bags).

Skipped as a whole only when thymio_adapt_msgs is not installed (``pip install ./msg_defs``).
"""

# DDS traffic stays on the loopback interface, on a domain of its own: conftest.py sets that up
# before rclpy is imported.
import dataclasses  # noqa: E402
import os  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

msg_mod = pytest.importorskip(
    "thymio_adapt_msgs.msg",
    reason="thymio_adapt_msgs is not installed (pip install ./msg_defs)",
)

import rclpy  # noqa: E402
from builtin_interfaces.msg import Time  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

Genome = msg_mod.Genome
Memome = msg_mod.Memome
FitnessRecord = msg_mod.FitnessRecord

MSG_DIR = Path(__file__).resolve().parents[2] / "msg_defs" / "msg"
MSG_NAMES = ("Genome", "Memome", "FitnessRecord")


# --------------------------------------------------------------------------- samples


def make_genome() -> Genome:
    return Genome(
        stamp=Time(sec=1_700_000_123, nanosec=456_789),
        sender="thymio_3",
        generation=7,
        evaluation=42,
        active_sensors=[True, False, True, True, False, False, True],
        fitness=0.123456789,
    )


def make_memome() -> Memome:
    return Memome(
        stamp=Time(sec=12, nanosec=999_999_999),
        sender="thymio_11",
        generation=3,
        evaluation=17,
        active_sensors=[True] * 5 + [False] * 2,
        weights=[(i - 8) / 3.0 for i in range(16)],
        fitness=-2.5,
    )


def make_fitness_record() -> FitnessRecord:
    return FitnessRecord(
        stamp=Time(sec=5, nanosec=6),
        robot="thymio_0",
        evaluation=100,
        generation=4,
        age=2,
        active_sensors=[False, True, False, True, False, True, False],
        step_kind=FitnessRecord.SOCIAL,
        fitness=12.75,
        current_fitness=11.0,
        accepted=True,
        sigma=0.3,
        max_fitness=math.pi,
        rejected_messages=9,
        source_robot="thymio_5",
        source_evaluation=31,
    )


SAMPLES = {"Genome": make_genome, "Memome": make_memome, "FitnessRecord": make_fitness_record}


def as_plain(value):
    """Field values of an rclpy or rosbags message as plain Python data, for comparison."""
    if hasattr(value, "get_fields_and_field_types"):  # rclpy message
        return {
            name: as_plain(getattr(value, name)) for name in value.get_fields_and_field_types()
        }
    if dataclasses.is_dataclass(value):  # rosbags message (constants are ClassVars)
        return {
            field.name: as_plain(getattr(value, field.name))
            for field in dataclasses.fields(value)
            # skip __msgtype__ and the constants (upper case; ROS field names are lower case)
            if not field.name.startswith("__") and not field.name.isupper()
        }
    if isinstance(value, (str, bytes, bool, int, float)):
        return value
    if hasattr(value, "tolist"):  # numpy array (rosbags) or array.array (rclpy)
        return [as_plain(v) for v in value.tolist()]
    if isinstance(value, (list, tuple)):
        return [as_plain(v) for v in value]
    if hasattr(value, "item"):  # numpy scalar
        return value.item()
    raise TypeError(f"unexpected field value {value!r}")


# --------------------------------------------------------------------------- construction


def test_messages_construct_with_defaults():
    g, m, r = Genome(), Memome(), FitnessRecord()
    assert g.sender == "" and g.generation == 0 and g.evaluation == 0
    assert list(g.active_sensors) == [] and g.fitness == 0.0
    assert (g.stamp.sec, g.stamp.nanosec) == (0, 0)
    assert list(m.weights) == [] and list(m.active_sensors) == []
    assert r.robot == "" and r.accepted is False and r.step_kind == 0


def test_field_types():
    assert Genome.get_fields_and_field_types() == {
        "stamp": "builtin_interfaces/Time",
        "sender": "string",
        "generation": "uint32",
        "evaluation": "uint32",
        "active_sensors": "sequence<boolean>",
        "fitness": "double",
    }
    assert Memome.get_fields_and_field_types() == {
        "stamp": "builtin_interfaces/Time",
        "sender": "string",
        "generation": "uint32",
        "evaluation": "uint32",
        "active_sensors": "sequence<boolean>",
        "weights": "sequence<double>",
        "fitness": "double",
    }
    assert list(FitnessRecord.get_fields_and_field_types()) == [
        "stamp",
        "robot",
        "evaluation",
        "generation",
        "age",
        "active_sensors",
        "step_kind",
        "fitness",
        "current_fitness",
        "accepted",
        "sigma",
        "max_fitness",
        "rejected_messages",
        "source_robot",
        "source_evaluation",  # who a SOCIAL step learned from (issue 7)
    ]
    types = FitnessRecord.get_fields_and_field_types()
    assert (types["source_robot"], types["source_evaluation"]) == ("string", "int32")


def test_fitness_record_constants():
    assert FitnessRecord.INITIAL == 0
    assert FitnessRecord.INDIVIDUAL == 1
    assert FitnessRecord.SOCIAL == 2
    assert FitnessRecord.REEVALUATION == 3
    record = FitnessRecord(step_kind=FitnessRecord.REEVALUATION)
    assert record.step_kind == 3


def test_field_values_are_checked_on_request():
    # Jazzy checks field values only with check_fields=True (or ROS_PYTHON_CHECK_FIELDS=1).
    with pytest.raises(AssertionError):
        Genome(check_fields=True, generation=-1)  # uint32
    with pytest.raises(AssertionError):
        FitnessRecord(check_fields=True, step_kind=256)  # uint8
    with pytest.raises((AssertionError, TypeError)):
        Memome(check_fields=True, weights=["not a float"])
    Genome(check_fields=True, generation=2**32 - 1, active_sensors=[True] * 7)


@pytest.mark.parametrize("name", MSG_NAMES)
def test_sample_fields(name):
    msg = SAMPLES[name]()
    plain = as_plain(msg)
    assert len(plain["active_sensors"]) == 7
    if name == "Memome":
        assert len(plain["weights"]) == 16


# --------------------------------------------------------------------------- CDR


@pytest.mark.parametrize("name", MSG_NAMES)
def test_serialization_round_trip(name):
    msg = SAMPLES[name]()
    data = serialize_message(msg)
    assert isinstance(data, bytes) and len(data) > 4
    assert data[:2] == b"\x00\x01"  # CDR little endian encapsulation header
    back = deserialize_message(data, type(msg))
    assert back == msg
    assert as_plain(back) == as_plain(msg)


@pytest.fixture(scope="module")
def typestore():
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for name in MSG_NAMES:
        text = (MSG_DIR / f"{name}.msg").read_text()
        types.update(get_types_from_msg(text, f"thymio_adapt_msgs/msg/{name}"))
    store.register(types)
    return store


@pytest.mark.parametrize("name", MSG_NAMES)
def test_rclpy_cdr_reads_in_rosbags(typestore, name):
    msg = SAMPLES[name]()
    decoded = typestore.deserialize_cdr(serialize_message(msg), f"thymio_adapt_msgs/msg/{name}")
    assert as_plain(decoded) == as_plain(msg)


@pytest.mark.parametrize("name", MSG_NAMES)
def test_rosbags_cdr_reads_in_rclpy(typestore, name):
    msg = SAMPLES[name]()
    decoded = typestore.deserialize_cdr(serialize_message(msg), f"thymio_adapt_msgs/msg/{name}")
    data = typestore.serialize_cdr(decoded, f"thymio_adapt_msgs/msg/{name}")
    assert deserialize_message(bytes(data), type(msg)) == msg


def test_rosbags_constants(typestore):
    record_type = typestore.types["thymio_adapt_msgs/msg/FitnessRecord"]
    assert record_type.SOCIAL == FitnessRecord.SOCIAL == 2
    assert record_type.INITIAL == 0 and record_type.INDIVIDUAL == 1
    assert record_type.REEVALUATION == 3


def _installed_share_dir() -> Path | None:
    if os.environ.get("AMENT_PREFIX_PATH"):
        try:
            from ament_index_python.packages import get_package_share_directory

            return Path(get_package_share_directory("thymio_adapt_msgs"))
        except Exception:  # noqa: BLE001 - fall back to the pip layout below
            pass
    share = Path(sys.prefix) / "share" / "thymio_adapt_msgs"
    return share if share.is_dir() else None


@pytest.mark.parametrize("name", MSG_NAMES)
def test_installed_definitions_match_sources(name):
    """The installed package was generated from the current msg_defs/msg (rebuild if not)."""
    share = _installed_share_dir()
    if share is None:
        pytest.skip("installed share/thymio_adapt_msgs not found")
    installed = (share / "msg" / f"{name}.msg").read_text()
    assert (
        installed == (MSG_DIR / f"{name}.msg").read_text()
    ), f"installed {name}.msg differs from msg_defs/msg: reinstall with pip install ./msg_defs"


@pytest.mark.parametrize("name", MSG_NAMES)
def test_type_hash_matches_rosbags(typestore, name):
    """Check that rosidl's RIHS01 type hash (installed .json) equals the one rosbags computes."""
    share = _installed_share_dir()
    if share is None:
        pytest.skip("installed share/thymio_adapt_msgs not found")
    description = json.loads((share / "msg" / f"{name}.json").read_text())
    hashes = {h["type_name"]: h["hash_string"] for h in description["type_hashes"]}
    type_name = f"thymio_adapt_msgs/msg/{name}"
    assert hashes[type_name] == typestore.hash_rihs01(type_name)


# --------------------------------------------------------------------------- DDS


def test_genome_over_dds(ros_context):
    received = []
    qos = QoSProfile(
        depth=10,
        reliability=QoSReliabilityPolicy.RELIABLE,
        durability=QoSDurabilityPolicy.VOLATILE,
    )
    node = rclpy.create_node("test_interfaces_node", context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    try:
        pub = node.create_publisher(Genome, "genome_test", qos)
        node.create_subscription(Genome, "genome_test", received.append, qos)
        sent = make_genome()
        deadline = time.monotonic() + 15.0
        while not received and time.monotonic() < deadline:
            pub.publish(sent)
            executor.spin_once(timeout_sec=0.1)
        assert received, "no Genome arrived over DDS within 15 s"
        assert received[0] == sent
        assert as_plain(received[0]) == as_plain(sent)
    finally:
        executor.remove_node(node)
        executor.shutdown()
        node.destroy_node()
