"""
Every study's bag reader goes through one scan (thymio_adapt.bags.scan).

The same refusals, the same recovery of a bag whose writer died.

Each case writes a genuine bag with the study's own writer, flushes part of it and "dies" (the rest
is never written, no ``metadata.yaml``), then reads it with the study's own reader.
"""

from __future__ import annotations

import pytest

from thymio_adapt.bags.bagio import BagReadError

#: 12 levels of 9 aliases: 9**12 leaves if anything expanded it
BOMB = "a0: &a0 [x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"a{i}: &a{i} [*a{i - 1}, *a{i - 1}, *a{i - 1}, *a{i - 1}, *a{i - 1}, *a{i - 1}, *a{i - 1},"
    f" *a{i - 1}, *a{i - 1}]\n"
    for i in range(1, 13)
)


def _seed000(path, flushed: int, more: int):
    from thymio_adapt.bags.bagio import BagRecorder, read_run
    from thymio_adapt.config import config_from_dict
    from thymio_adapt.running.runner import run_swarm

    cfg = config_from_dict({"robots": 2, "evaluations": 8, "seed": 1})
    records = run_swarm(cfg).records
    rec = BagRecorder(path, cfg.to_yaml()).open()
    for r in records[:flushed]:
        rec.write_fitness(r)
    rec.flush()
    for r in records[flushed:flushed + more]:
        rec.write_fitness(r)

    def count(run):
        return len(run.fitness)

    return rec, read_run, count, rec.close


def _seed001(path, flushed: int, more: int):
    from thymio_adapt.studies.seed001.bag import NeatBagWriter, read_neat_run
    from thymio_adapt.studies.seed001.exchange import EvaluationRecord

    w = NeatBagWriter(path, "name: x\n", {"robots": 1}).__enter__()
    for k in range(flushed + more):
        if k == flushed:
            w.recorder.flush()
        rec = EvaluationRecord("epuck_0", 0, k // 4, k % 4, k, float(k), 2, 22, 1, False)
        w.write_fitness(rec, k, 0.5 * k, 12.0)

    def count(run):
        return len(run.fitness)

    return w, read_neat_run, count, w.recorder.close


def _seed002(path, flushed: int, more: int):
    from thymio_adapt.studies.seed002.bag import DlesBagWriter, read_dles_bag
    from thymio_adapt.studies.seed002.evolution import DlesEvaluation

    w = DlesBagWriter(path, "name: x\n", "rt").open()
    for k in range(flushed + more):
        if k == flushed:
            w.recorder.flush()
        w.write(DlesEvaluation(0, k, None, 0.01 * k, (1, 2, 0, 1), "lamarckian"), k)

    def count(run):
        return len(run.evaluations)

    return w, read_dles_bag, count, w.close


STUDIES = {"seed000": _seed000, "seed001": _seed001, "seed002": _seed002}


@pytest.mark.parametrize("study", sorted(STUDIES))
def test_a_bag_whose_writer_died_is_read_up_to_its_last_flush(study, tmp_path, capfd):
    writer, read, count, _ = STUDIES[study](tmp_path / "bag", flushed=6, more=5)
    assert not (tmp_path / "bag" / "metadata.yaml").exists()  # the writer "died"
    mcap = next((tmp_path / "bag").glob("*.mcap"))
    with open(mcap, "ab") as f:  # and left a half-written record at the end
        f.write(b"\x06" + (10_000).to_bytes(8, "little") + b"partial")
    run = read(tmp_path / "bag")
    assert count(run) == 6  # the flushed ones, none of the lost ones
    assert "recovered" in capfd.readouterr().err
    if hasattr(run, "recovered"):
        assert run.recovered and "recovered" in run.recovered
    del writer


@pytest.mark.parametrize("study", sorted(STUDIES))
def test_a_whole_bag_is_read_whole_and_a_hostile_metadata_file_refused(study, tmp_path, capfd):
    writer, read, count, close = STUDIES[study](tmp_path / "bag", flushed=3, more=4)
    close()
    run = read(tmp_path / "bag")
    assert count(run) == 7 and "recovered" not in capfd.readouterr().err
    assert getattr(run, "recovered", None) is None
    (tmp_path / "bag" / "metadata.yaml").write_text(BOMB)
    with pytest.raises(BagReadError, match="unreadable metadata.yaml"):
        read(tmp_path / "bag")


@pytest.mark.parametrize("study", sorted(STUDIES))
def test_what_is_no_bag_is_refused_by_name(study, tmp_path):
    _, read, _, _ = STUDIES[study](tmp_path / "bag", flushed=1, more=0)
    with pytest.raises(BagReadError, match="no such file"):
        read(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagReadError, match="not a rosbag2 directory"):
        read(tmp_path / "empty")
    junk = tmp_path / "junk"
    junk.mkdir()
    (junk / "x.mcap").write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 40)
    with pytest.raises(BagReadError, match="not a readable rosbag2/MCAP bag"):
        read(junk)
