"""
Bags as an independent reader sees them.

The ``mcap`` + ``mcap-ros2-support`` packages decode every message of a batch bag and of a swarm
bag; metadata carries the offered QoS, each channel's type hash (the one rosidl generated), the ROS
distribution, the run's start time and its provenance.
"""

import time

import pytest
import yaml
from conftest import new_domain, small_config

mcap_reader = pytest.importorskip("mcap.reader")
mcap_ros2 = pytest.importorskip("mcap_ros2.decoder")

from thymio_adapt.bags.bagio import bag_provenance, find_bags, offered_qos  # noqa: E402
from thymio_adapt.running.runner import run_swarm  # noqa: E402


def decode_all(bag):
    """Decode every message: (by topic, channel metadata, MCAP metadata, stats, schema names)."""
    (mcap,) = sorted(bag.glob("*.mcap"))
    with open(mcap, "rb") as f:
        reader = mcap_reader.make_reader(f, decoder_factories=[mcap_ros2.DecoderFactory()])
        got: dict[str, list] = {}
        for _, channel, _, decoded in reader.iter_decoded_messages():
            got.setdefault(channel.topic, []).append(decoded)
        summary = reader.get_summary()
        channels = {c.topic: c.metadata for c in summary.channels.values()}
        types = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        records = {m.name: m.metadata for m in reader.iter_metadata()}
        stats = summary.statistics
    total = sum(len(v) for v in got.values())
    assert total == stats.message_count  # every message decoded
    return got, channels, records, stats, types


def generated_type_hash(msgtype: str) -> str:
    """Return the RIHS01 hash rosidl generated for ``msgtype`` (its installed ``.json``)."""
    import json
    import sys
    from pathlib import Path

    pkg, kind, name = msgtype.split("/")
    data = json.loads((Path(sys.prefix) / "share" / pkg / kind / f"{name}.json").read_text())
    (entry,) = [h for h in data["type_hashes"] if h["type_name"] == msgtype]
    return entry["hash_string"]


def check_metadata(bag, channels, records, stats, started_ns, types):
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    # every channel carries its type's hash, as Jazzy's rosbag2 writes it
    for topic, meta in channels.items():
        assert meta["topic_type_hash"] == generated_type_hash(types[topic]), topic
    assert info["ros_distro"] == "jazzy"
    inner = yaml.safe_load(records["rosbag2"]["serialized_metadata"])
    assert inner["ros_distro"] == "jazzy"
    # QoS as offered: the fitness topic is transient-local (a replay keeps it latched)
    for topic, meta in channels.items():
        (qos,) = yaml.safe_load(meta["offered_qos_profiles"])
        reliability, durability, depth = offered_qos(topic)
        assert (qos["reliability"], qos["durability"], qos["depth"]) == (
            reliability.lower(),
            durability.lower(),
            depth,
        ), topic
    fitness = [t for t in channels if t.endswith("/fitness")]
    assert fitness and all(
        "transient_local" in channels[t]["offered_qos_profiles"] for t in fitness
    )
    # stamps from the run's start, not 1970
    assert started_ns - 60e9 < stats.message_start_time < time.time_ns()
    prov = bag_provenance(bag)
    assert prov["package"] == "thymio_adapt" and prov["version"] and prov["host"] and prov["date"]
    assert prov["ros_distro"] == "jazzy" and "command" in prov and "commit" in prov
    assert info["custom_data"]["thymio_adapt.version"] == prov["version"]


def test_batch_bag_decodes_with_an_independent_reader(tmp_path):
    cfg = small_config(robots=2, evaluations=4)
    started = time.time_ns()
    run_swarm(cfg, tmp_path / "bag")
    got, channels, records, stats, types = decode_all(tmp_path / "bag")
    check_metadata(tmp_path / "bag", channels, records, stats, started, types)
    assert len(got["/thymio_0/fitness"]) == 4 and got["/thymio_1/fitness"][0].robot == "thymio_1"
    assert yaml.safe_load(got["/experiment/config"][0].data)["repetitions"] == 1


@pytest.mark.slow
def test_swarm_bag_with_record_all_decodes_with_an_independent_reader(tmp_path):
    from thymio_adapt.ros.launcher import run_graph

    pytest.importorskip("tf2_msgs.msg")
    cfg = small_config(robots=2, evaluations=3, repetitions=10)
    started = time.time_ns()
    code, graph = run_graph(
        cfg,
        tmp_path,
        show_progress=False,
        domain_id=new_domain(),
        timeout=180,
        supervisor_params={"record_all": "true"},
    )
    assert code == 0
    (bag,) = find_bags([graph.bag])
    got, channels, records, stats, types = decode_all(bag)
    check_metadata(bag, channels, records, stats, started, types)
    assert (
        yaml.safe_load(got["/experiment/config"][0].data)["repetitions"] == 1
    )  # one run, one bag
    assert len(got["/thymio_0/fitness"]) == 3
    # --record-all: TF (the robots from the arena, their wheels from the HALs), the clock and
    # proximity too
    assert {t.child_frame_id for m in got["/tf"] for t in m.transforms} == {
        f"thymio_{i}/{link}" for i in (0, 1) for link in ("base_link", "left_wheel_link",
                                                          "right_wheel_link")
    }
    assert got["/tf_static"] and len(got["/clock"]) > 100
    assert got["/thymio_1/proximity/raw"] and "/thymio_0/proximity/left" in got
