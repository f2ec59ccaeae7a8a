"""Hostile files and arguments: bags, configs, results tables, --jobs, the recorded command."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from thymio_adapt.bags.bagio import BagReadError, BagRecorder, read_run
from thymio_adapt.config import ConfigError, ExperimentConfig
from thymio_adapt.records import FitnessRecord, StepKind

# 12 levels of 9 (109 aliases): 9**12 leaves if anything expanded it
BOMB = "a: &a [x,x,x,x,x,x,x,x,x]\n" + "".join(
    f"{c}: &{c} [{','.join(['*' + p] * 9)}]\n" for p, c in zip("abcdefghijkl", "bcdefghijklm")
) + "social: {rate: *m}\nname: bomb\n"


def cli(*args, timeout=60):
    env = dict(os.environ, THYMIO_ADAPT_DEBUG="0", MPLBACKEND="Agg")
    return subprocess.run(
        [sys.executable, "-m", "thymio_adapt.cli", *map(str, args)],
        capture_output=True, text=True, timeout=timeout, env=env,
    )


def record(k: int) -> FitnessRecord:
    return FitnessRecord(
        robot="thymio_0", evaluation=k, generation=0, age=k + 1, active_sensors=(True,) * 7,
        step_kind=StepKind.INDIVIDUAL, fitness=1000.0 * (k + 1),
        current_fitness=1000.0 * (k + 1), accepted=False, sigma=1.0, max_fitness=105000.0,
        rejected_messages=0, stamp=10.0 * (k + 1),
    )


def bag(path: Path, config_yaml: str) -> Path:
    with BagRecorder(path, config_yaml) as rec:
        for k in range(3):
            rec.write_fitness(record(k))
    return path


def good_config() -> str:
    return ExperimentConfig(name="v", robots=1, evaluations=3).to_yaml()


def _few_alias_bomb(levels: int) -> str:
    """``levels`` levels of 10 aliases each: 10**(levels+1) values once expanded."""
    lines = ["a0: &a0 [1,1,1,1,1,1,1,1,1,1]"]
    lines += [f"a{i}: &a{i} [{','.join([f'*a{i - 1}'] * 10)}]" for i in range(1, levels + 1)]
    return "\n".join(lines) + "\n"


def test_1_a_bomb_under_the_alias_limit_is_refused_by_its_expanded_size():
    from thymio_adapt.config.safe_yaml import MAX_ALIASES, MAX_NODES, YamlError, load_text

    text = _few_alias_bomb(8)  # 80 aliases, 10**9 values
    assert text.count("*") < MAX_ALIASES
    t0 = time.monotonic()
    with pytest.raises(YamlError, match="once its aliases are expanded"):
        load_text(text)
    assert time.monotonic() - t0 < 0.5
    small = load_text(_few_alias_bomb(3))  # 10**4 values: shared, not refused
    assert len(small["a3"]) == 10 and small["a3"][0] is small["a2"]
    assert 10 ** 4 < MAX_NODES < 10 ** 9


def test_1_the_expanded_size_counts_each_shared_value_at_every_use():
    import yaml

    from thymio_adapt.config.safe_yaml import expanded_size

    node = yaml.compose("a: &x [1, 2]\nb: *x\nc: *x\n")
    # the mapping, 3 keys, 3 uses of a list of 2: 1 + 3 + 3 * 3
    assert expanded_size(node) == 13


def test_1_an_alias_bomb_in_a_bag_config_is_refused_fast(tmp_path):
    b = bag(tmp_path / "bomb", BOMB)
    t0 = time.monotonic()
    with pytest.raises(BagReadError, match="aliases"):
        read_run(b)
    assert time.monotonic() - t0 < 0.5
    bag(tmp_path / "good", good_config())
    res = cli("analyze", tmp_path, "--out", tmp_path / "out")
    assert res.returncode == 0, res.stderr
    assert "skipping bag" in res.stderr and "bomb" in res.stderr and "aliases" in res.stderr


def test_2_a_bag_with_random_metadata_is_skipped_by_name(tmp_path):
    for i in range(3):
        bag(tmp_path / f"b{i}", good_config())
    (tmp_path / "b1" / "metadata.yaml").write_bytes(os.urandom(4000))
    res = cli("analyze", tmp_path, "--out", tmp_path / "out")
    assert res.returncode == 0, res.stderr
    assert "Traceback" not in res.stderr
    assert f"skipping bag: {tmp_path / 'b1'}" in res.stderr
    assert "  2  " in res.stdout  # the two others analysed


def test_2_seed001_and_seed002_readers_skip_random_metadata(tmp_path):
    from thymio_adapt.studies.seed001.bag import is_neat_bag
    from thymio_adapt.studies.seed002.bag import is_dles_bag

    b = bag(tmp_path / "b", good_config())
    (b / "metadata.yaml").write_bytes(b"\xff\xfe" + os.urandom(4000))
    assert not is_neat_bag(b) and not is_dles_bag(b)  # no UnicodeDecodeError


def test_3_the_dles_node_calls_a_broken_bag_broken(tmp_path):
    from thymio_adapt.studies.seed002.node import _check_bag

    broken = tmp_path / "x"
    broken.mkdir()
    (broken / "metadata.yaml").write_bytes(os.urandom(100))
    with pytest.raises(ConfigError, match="cannot be read") as exc:
        _check_bag(broken, fresh=False)
    assert "another configuration" not in str(exc.value)
    _check_bag(broken, fresh=True)  # --fresh replaces it


def test_4_rerun_refuses_an_empty_embedded_config(tmp_path):
    b = bag(tmp_path / "empty", "")
    res = cli("rerun", b)
    assert res.returncode == 2, (res.stdout, res.stderr)
    assert "empty /experiment/config" in res.stderr and "Traceback" not in res.stderr


def test_5_a_garbage_results_table_names_the_remedy(tmp_path):
    from thymio_adapt.running.results_table import ResultsTable, read_measures

    (tmp_path / "results.sqlite").write_bytes(os.urandom(5000))
    with pytest.raises(ConfigError, match="--fresh or --force"):
        ResultsTable(tmp_path).run_ids()
    with pytest.raises(ConfigError, match="delete it"):
        read_measures(tmp_path)
    bag(tmp_path / "b", good_config())
    res = cli("analyze", tmp_path)
    assert res.returncode == 2 and "results.sqlite" in res.stderr, res.stderr
    assert "Traceback" not in res.stderr


@pytest.mark.parametrize(
    "text",
    [
        "root:$6$SECRETHASH:19000:0:99999:7:::\ndaemon:*:19000:0:99999:7:::\n",
        "name: x\nrobots: [SECRETVALUE\n",
        "robots: SECRETVALUE\n",
        "name: x\n'SECRET KEY': 1\n",
    ],
)
def test_6_error_messages_never_echo_the_file(tmp_path, text):
    f = tmp_path / "c.yaml"
    f.write_text(text)
    res = cli("run", f, "--out", tmp_path / "out")
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert "c.yaml" in res.stderr
    assert "SECRET" not in res.stderr and "daemon" not in res.stderr, res.stderr


def test_7_jobs_is_capped_at_the_cpu_count(capsys):
    from thymio_adapt.cli import build_parser
    from thymio_adapt.cli_checks import cpu_count

    cpus = cpu_count()
    assert cpus == len(os.sched_getaffinity(0))
    args = build_parser().parse_args(["run", "--jobs", "10000"])
    assert args.jobs == cpus
    assert "--jobs 10000" in capsys.readouterr().err
    args = build_parser().parse_args(["run", "--jobs", "1"])
    assert args.jobs == 1 and capsys.readouterr().err == ""


def _command_of(run, bag_path):
    from thymio_adapt.provenance import provenance

    return {"measures": {"command": provenance()["command"]}}


def test_8_a_worker_records_the_users_command(monkeypatch):
    from thymio_adapt.provenance import COMMAND_ENV, provenance, user_command
    from thymio_adapt.running.manifest import StudyRun
    from thymio_adapt.running.ray_pool import Task, execute_task

    assert provenance(["thymio-adapt", "run", "a b"])["command"] == "thymio-adapt run 'a b'"
    monkeypatch.delenv(COMMAND_ENV, raising=False)
    monkeypatch.setattr(sys, "argv", ["/usr/bin/thymio-adapt", "run", "--ray"])
    fields = StudyRun.__dataclass_fields__
    run = StudyRun(**dict.fromkeys(fields))
    task = Task(run, "/nonexistent", "h")  # made in the driver: the user's command
    assert task.command == user_command() == "thymio-adapt run --ray"
    monkeypatch.setattr(sys, "argv", ["/ray/default_worker.py", "--node-ip-address=1"])
    out = execute_task(_command_of, task)  # in a worker: argv is Ray's
    assert out["measures"]["command"] == "thymio-adapt run --ray"
    assert COMMAND_ENV not in os.environ


def test_9_a_hostile_json_record_in_a_dles_bag_is_left_out_and_counted(tmp_path):
    """A generation best whose genome JSON nests 100 000 deep (or is 5 MB): one counted reject."""
    import dataclasses
    import sys as _sys

    from thymio_adapt.studies.seed002 import bag as dbag
    from thymio_adapt.studies.seed002.config import dles_config
    from thymio_adapt.studies.seed002.evolution import DlesGenerationBest, run_dles
    from thymio_adapt.studies.seed002.load import read_dles_run

    _sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # test/, for support.*
    c = dles_config(variant="evolution_only", budget={"outer_population": 4,
                                                      "outer_generations": 3})
    fake = "support.dles_fakes:FakeEvaluator"
    recs = list(run_dles(c, tmp_path / "work", seed=1, evaluator=fake))
    path = tmp_path / "bag"
    with dbag.DlesBagWriter(path, "name: x\n", "x") as w:
        for k, rec in enumerate(recs):
            w.write(rec, k)
        good = next(r for r in recs if isinstance(r, DlesGenerationBest))
        for k, text in enumerate(["[" * 100_000 + "]" * 100_000, '"' + "x" * 5_000_000 + '"'],
                                 start=len(recs)):
            msg = dataclasses.replace(dbag.to_msg(good, "x", k), genome_json=text)
            w.recorder.write_raw(dbag.BEST_TOPIC, msg.__msgtype__, dbag.serialize(msg),
                                 dbag.record_t_ns(k))
    run = read_dles_run(path)
    assert run.rejected == {dbag.BEST_TOPIC: 2}
    assert len(run.bests) == sum(isinstance(r, DlesGenerationBest) for r in recs) == 3
    assert len(run.evaluations) == len(recs) - 3
