"""Bag writing/reading with rosbags: round trips, raw CDR, broken bags, bag discovery."""

from __future__ import annotations

import shutil

import pytest

from thymio_adapt.bags import bagio
from thymio_adapt.bags.bagio import (
    CONFIG_TOPIC,
    FITNESS_TYPE,
    GENOME_TOPIC,
    GENOME_TYPE,
    MEMOME_TOPIC,
    MEMOME_TYPE,
    BagError,
    BagReadError,
    BagRecorder,
    find_bags,
    read_run,
)
from thymio_adapt.config import ExperimentConfig
from thymio_adapt.records import (
    FitnessRecord,
    GenomeBroadcast,
    MemomeBroadcast,
    StepKind,
)

LAYOUT = (True, False, True, True, False, True, True)


def fitness(robot="thymio_0", k=0, stamp=None, **kw) -> FitnessRecord:
    base = {
        "robot": robot,
        "evaluation": k,
        "generation": k // 10,
        "age": k % 10 + 1,
        "active_sensors": LAYOUT,
        "step_kind": StepKind(k % 4),
        "fitness": 100.0 * k + 0.5,
        "current_fitness": 90.0 * k + 0.25,
        "accepted": k % 2 == 1,
        "sigma": 1.0 / (k + 1),
        "max_fitness": 105000.0,
        "rejected_messages": k // 3,
        "stamp": 10.25 * (k + 1) if stamp is None else stamp,
    }
    base.update(kw)
    return FitnessRecord(**base)


def genome(sender="thymio_1", k=0) -> GenomeBroadcast:
    return GenomeBroadcast(
        sender=sender,
        generation=k // 10,
        evaluation=k,
        active_sensors=LAYOUT,
        fitness=1234.5 + k,
        stamp=10.25 * (k + 1) + 0.001,
    )


def memome(sender="thymio_1", k=0) -> MemomeBroadcast:
    return MemomeBroadcast(
        sender=sender,
        generation=0,
        evaluation=k,
        active_sensors=LAYOUT,
        weights=tuple(0.25 * i - 2.0 for i in range(16)),
        fitness=99.5 + k,
        stamp=10.25 * (k + 1) + 0.002,
    )


def config_yaml(**kw) -> str:
    return ExperimentConfig(**kw).to_yaml()


def test_typestore_has_thymio_types():
    ts = bagio.typestore()
    assert ts is bagio.typestore()  # cached
    for t in (GENOME_TYPE, MEMOME_TYPE, FITNESS_TYPE, "std_msgs/msg/String"):
        assert t in ts.types
    assert bagio.msg_dir().name == "msg"
    assert ts.types[FITNESS_TYPE].SOCIAL == StepKind.SOCIAL


def test_round_trip_out_of_order(tmp_path):
    cfg = ExperimentConfig(name="round_trip", robots=2, evaluations=5)
    recs = [fitness(r, k) for r in ("thymio_10", "thymio_2") for k in range(5)]
    gens = [genome("thymio_2", k) for k in range(5)]
    mems = [memome("thymio_10", k) for k in range(3)]
    with BagRecorder(tmp_path / "bag", cfg.to_yaml()) as rec:
        for r in reversed(recs):  # newest first: rosbags does not need monotone time
            rec.write_fitness(r)
        for g in gens[::-1]:
            rec.write_genome(g)
        for m in mems:
            rec.write_memome(m)
    assert (tmp_path / "bag" / "metadata.yaml").is_file()
    run = read_run(tmp_path / "bag")
    assert run.config == cfg
    assert run.config_error is None
    assert run.config_yaml == cfg.to_yaml()
    assert run.path == tmp_path / "bag"
    # natural robot order, then evaluation
    assert run.fitness == sorted(recs, key=lambda r: (int(r.robot.split("_")[1]), r.evaluation))
    assert run.robots == ["thymio_2", "thymio_10"]
    assert run.genomes == gens
    assert run.memomes == mems
    assert all(isinstance(r.step_kind, StepKind) for r in run.fitness)
    assert all(type(b) is bool for b in run.fitness[0].active_sensors)


def test_raw_cdr_round_trip_and_bare_mcap(tmp_path):
    g, f, m = genome("thymio_3", 4), fitness("thymio_3", 4), memome("thymio_3", 4)
    with BagRecorder(tmp_path / "raw", config_yaml(name="raw")) as rec:
        rec.write_raw(GENOME_TOPIC, GENOME_TYPE, bagio.serialize(bagio.genome_to_msg(g)), 7)
        rec.write_raw(
            "/thymio_3/fitness", FITNESS_TYPE, bagio.serialize(bagio.fitness_to_msg(f)), 5
        )
        rec.write_raw(MEMOME_TOPIC, MEMOME_TYPE, bagio.serialize(bagio.memome_to_msg(m)), 6)
        rec.write_fitness(fitness("thymio_3", 5))  # same connection as the raw one
        assert rec.message_count == 5
    run = read_run(tmp_path / "raw")
    assert run.genomes == [g] and run.memomes == [m]
    assert run.fitness == [f, fitness("thymio_3", 5)]
    # the .mcap alone (no metadata.yaml) is a bag too
    mcap = tmp_path / "raw" / "raw.mcap"
    bare = tmp_path / "bare.mcap"
    shutil.copy(mcap, bare)
    assert read_run(bare).fitness == run.fitness


def test_stamp_fills_message_and_bag_time(tmp_path):
    start = 1_800_000_000_000_000_000  # the run's start (wall time): bag times are after it
    with BagRecorder(tmp_path / "b", config_yaml(), config_t_ns=3, start_ns=start) as rec:
        rec.write_fitness(fitness(stamp=12.5))
    from rosbags.highlevel import AnyReader

    with AnyReader([tmp_path / "b"], default_typestore=bagio.typestore()) as reader:
        got = {c.topic: (t, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages()}
    t, msg = got["/thymio_0/fitness"]
    assert t == start + 12_500_000_000 and (msg.stamp.sec, msg.stamp.nanosec) == (12, 500_000_000)
    assert got[CONFIG_TOPIC][0] == start + 3


def test_bag_closed_after_exception_is_readable(tmp_path):
    with pytest.raises(RuntimeError, match="boom"):
        with BagRecorder(tmp_path / "crash", config_yaml(name="crash")) as rec:
            rec.write_fitness(fitness(k=0))
            rec.write_fitness(fitness(k=1))
            raise RuntimeError("boom")
    run = read_run(tmp_path / "crash")
    assert [r.evaluation for r in run.fitness] == [0, 1]
    assert run.config.name == "crash"
    with pytest.raises(BagError, match="not open"):
        rec.write_fitness(fitness(k=2))


def test_lazy_open_without_with(tmp_path):
    rec = BagRecorder(tmp_path / "lazy", config_yaml(name="lazy"))
    assert not rec.is_open and not (tmp_path / "lazy").exists()
    rec.write_fitness(fitness(k=0))  # opens the bag and writes the config first
    rec.close()
    rec.close()  # idempotent
    run = read_run(tmp_path / "lazy")
    assert run.config.name == "lazy" and len(run.fitness) == 1
    with pytest.raises(BagError, match="closed"):
        rec.write_fitness(fitness(k=1))


def test_writer_refuses_bad_input(tmp_path):
    with BagRecorder(tmp_path / "b", config_yaml()) as rec:
        with pytest.raises(ValueError, match="robot name"):
            rec.write_fitness(fitness(robot="bad/name"))
        with pytest.raises(ValueError, match="stamp"):
            rec.write_fitness(fitness(stamp=-1.0))
        with pytest.raises(BagError, match="unknown message type"):
            rec.write_raw("/x", "nope_msgs/msg/Nope", b"", 0)
    with pytest.raises(BagError, match="exists already"):
        BagRecorder(tmp_path / "b", config_yaml()).open()
    with pytest.raises(TypeError):
        BagRecorder(tmp_path / "c", {"name": "x"})


def test_missing_config_is_clear_error(tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer

    path = tmp_path / "noconfig"
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection("/thymio_0/fitness", FITNESS_TYPE, typestore=bagio.typestore())
        w.write(conn, 1, bagio.serialize(bagio.fitness_to_msg(fitness())))
    with pytest.raises(BagReadError, match=f"{path}.*no /experiment/config"):
        read_run(path)


def test_truncated_and_missing_bags(tmp_path):
    with BagRecorder(tmp_path / "t", config_yaml()) as rec:
        for k in range(20):
            rec.write_fitness(fitness(k=k))
    mcap = tmp_path / "t" / "t.mcap"
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])
    with pytest.raises(BagReadError, match=str(tmp_path / "t")):
        read_run(tmp_path / "t")
    with pytest.raises(BagReadError, match="no such file"):
        read_run(tmp_path / "missing")
    (tmp_path / "junk.mcap").write_bytes(b"not an mcap file at all")
    with pytest.raises(BagReadError, match="junk.mcap"):
        read_run(tmp_path / "junk.mcap")


def test_invalid_config_gives_raw_dict(tmp_path):
    with BagRecorder(tmp_path / "old", "name: old_variant\nrobots: 6\nobsolete_key: 3\n") as rec:
        rec.write_fitness(fitness())
    run = read_run(tmp_path / "old")
    assert run.config == {"name": "old_variant", "robots": 6, "obsolete_key": 3}
    assert "obsolete_key" in run.config_error


def test_find_bags(tmp_path):
    for rel in ("a/run1", "a/deeper/run2", "b/run3"):
        with BagRecorder(tmp_path / rel, config_yaml()) as rec:
            rec.write_fitness(fitness())
    shutil.copy(tmp_path / "b/run3/run3.mcap", tmp_path / "b/loose.mcap")
    (tmp_path / "b/notes.txt").write_text("x")
    found = find_bags([tmp_path / "a", tmp_path / "b", tmp_path / "a/run1"])
    assert found == sorted(
        [
            tmp_path / "a/run1",
            tmp_path / "a/deeper/run2",
            tmp_path / "b/run3",
            tmp_path / "b/loose.mcap",
        ],
        key=str,
    )
    assert find_bags(tmp_path / "b/run3") == [tmp_path / "b/run3"]
    with pytest.raises(FileNotFoundError):
        find_bags([tmp_path / "nowhere"])
