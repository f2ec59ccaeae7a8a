"""Seed 001's batch runner, its bag, the CLI (run, analyze) and bad configurations."""

import json
import textwrap
from pathlib import Path

import numpy as np
import pytest

from thymio_adapt.studies.seed001.bag import read_neat_run
from thymio_adapt.cli import main
from thymio_adapt.config import ConfigError
from thymio_adapt.studies.seed001.runner import generations, run_r2r, total_evaluations
from thymio_adapt.running.study import expand

ROOT = Path(__file__).resolve().parents[3]
DESIGN = ROOT / "config" / "seed001" / "design_pydoe3.csv"  # ids 8, 10, 13 below are its
BASE = ROOT / "config" / "experiments" / "seed001_foraging.yaml"
TINY = ["evaluations=60", "task.steps=100", "learning.population_size=20"]


def _cfg(robots, seed=3, extra=()):
    _, (cfg,) = expand("seed001_foraging", TINY + [f"robots={robots}", f"seed={seed}", *extra])
    return cfg


def _trace(res):
    return (
        [
            (
                r.robot,
                r.generation,
                r.individual,
                r.genome_key,
                r.fitness,
                r.nodes,
                r.connections,
                r.species,
                r.received,
            )
            for r in res.records
        ],
        [
            (
                e.generation,
                e.receiver,
                e.sender,
                e.fitness,
                e.accepted,
                json.dumps(e.genome, sort_keys=True),
            )
            for e in res.exchanges
        ],
    )


@pytest.mark.parametrize("robots", [1, 2, 4])
def test_same_seed_same_run(robots):
    cfg = _cfg(robots)
    a, b = run_r2r(cfg), run_r2r(cfg)
    assert generations(cfg) == 3 and len(a.records) == total_evaluations(cfg) == 60
    assert _trace(a) == _trace(b)
    assert len(a.exchanges) == (0 if robots == 1 else 3 * robots)
    c = run_r2r(_cfg(robots, seed=4))
    assert _trace(c)[0] != _trace(a)[0]
    assert {r.robot for r in a.records} == {f"epuck_{i}" for i in range(robots)}


def test_population_split_and_budget():
    cfg = _cfg(4, extra=["learning.population_size=60", "evaluations=200"])
    res = run_r2r(cfg, keep_records=True)
    assert generations(cfg) == 4  # ceil(200 / 60), as the paper's 334 for 20 000 / 60
    per_robot = {r.robot: 0 for r in res.records}
    for r in res.records:
        per_robot[r.robot] += 1
    assert set(per_robot.values()) == {4 * 15}


def test_bag_holds_every_evaluation_and_exchange(tmp_path):
    cfg = _cfg(2)
    res = run_r2r(cfg, tmp_path / "bag", meta={"config_id": 7})
    data = read_neat_run(tmp_path / "bag")
    assert (
        data.meta["config_id"] == 7
        and data.meta["generations"] == 3
        and "[SeedGenome]" in data.meta["neat_ini"]
    )
    assert data.config["learning"]["type"] == "neat"
    assert data.robots == ["epuck_0", "epuck_1"]
    assert data.fitness.size == len(res.records)
    got = sorted(
        (data.robots[f["robot"]], int(f["generation"]), int(f["individual"]), float(f["fitness"]))
        for f in data.fitness
    )
    want = sorted((r.robot, r.generation, r.individual, r.fitness) for r in res.records)
    assert got == want
    assert len(data.exchanges) == len(res.exchanges) == 6
    assert [e["accepted"] for e in data.exchanges] == [
        e.accepted for e in sorted(res.exchanges, key=lambda e: (e.generation, e.receiver))
    ]
    assert data.exchanges[0]["genome"]["connections"]


def _study(tmp_path, name, body):
    path = tmp_path / f"{name}.yaml"
    path.write_text(textwrap.dedent(f"""\
        name: {name}
        base: {BASE}
        design: {DESIGN}
        """) + textwrap.dedent(body))
    return path


@pytest.mark.slow
def test_cli_run_and_analyze(tmp_path, capsys):
    """Baseline (1 robot) and a robot-to-robot study ranked by it; analyze reads the bags."""
    steps = "set: [evaluations=40, task.steps=60]\n"
    base = _study(
        tmp_path,
        "tiny_baseline",
        "configurations: [8, 10, 13]\nrobots: [1]\nrepetitions: 3\n" + steps,
    )
    out = tmp_path / "runs"
    assert main(["run", str(base), "--out", str(out / "tiny_baseline"), "--quiet"]) == 0
    summary = json.loads((out / "tiny_baseline" / "summary.json").read_text())
    assert sorted(summary["ranking"]) == [8, 10, 13] and summary["runs"] == 9
    r2r = _study(
        tmp_path,
        "tiny_r2r",
        "configurations: {ranking: tiny_baseline, ranks: [1, 3]}\n"
        "robots: [2, 4]\nrepetitions: 3\n" + steps,
    )
    assert main(["run", str(r2r), "--out", str(out / "tiny_r2r"), "--quiet"]) == 0
    s = json.loads((out / "tiny_r2r" / "summary.json").read_text())
    picked = [summary["ranking"][0], summary["ranking"][2]]
    assert s["selection"]["tiny_r2r"]["ranks"] == [1, 3]
    for k in ("2", "4"):
        assert sorted(s["comparisons"][k]) == sorted(f"c{c:02d}" for c in picked)
        for row in s["comparisons"][k].values():
            for m in ("SRR", "PFR", "LSI"):
                assert set(row[m]) == {"value", "reason"}
                assert (row[m]["value"] is None) == (row[m]["reason"] is not None)
    assert (out / "tiny_r2r" / "fig4_srr_pfr.png").is_file() and (
        out / "tiny_r2r" / "fig5_lsi.png"
    ).is_file()
    capsys.readouterr()
    again = tmp_path / "again"
    assert (
        main(["analyze", str(out / "tiny_baseline"), str(out / "tiny_r2r"), "--out", str(again)])
        == 0
    )
    assert "SRR" in capsys.readouterr().out
    t = json.loads((again / "summary.json").read_text())
    assert t["comparisons"] == s["comparisons"] and t["ranking"] == summary["ranking"]
    # the ranking belongs to its design: a study on another design refuses it, naming both
    import hashlib

    assert summary["design_sha256"] == [hashlib.sha256(DESIGN.read_bytes()).hexdigest()]
    other = tmp_path / "other_design.csv"
    other.write_text(DESIGN.read_text().replace("\n", "\n", 1) + "\n")  # same rows, other file
    other_sha = hashlib.sha256(other.read_bytes()).hexdigest()
    assert other_sha != summary["design_sha256"][0]
    moved = tmp_path / "moved_r2r.yaml"
    moved.write_text(r2r.read_text().replace(f"design: {DESIGN}", f"design: {other}"))
    assert main(["run", str(moved), "--out", str(out / "moved_r2r"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert summary["design_sha256"][0][:12] in err and other_sha[:12] in err
    assert not (out / "moved_r2r").exists() or not any((out / "moved_r2r").rglob("*.mcap"))


@pytest.mark.parametrize(
    "setting, needle",
    [
        ("learning.p_xover=0.3", "learning.p_xover"),
        ("learning.population_size=50", "learning.population_size"),
        ("learning.pxover=0.2", "learning.pxover: unknown key"),
    ],
)
def test_bad_parameter_fails_before_running(tmp_path, capsys, setting, needle):
    study = _study(
        tmp_path, "bad", f"configurations: [1]\nrobots: [1]\nrepetitions: 1\nset: [{setting}]\n"
    )
    assert main(["run", str(study), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_unknown_neat_key_and_bad_split_fail(tmp_path, capsys):
    exp = tmp_path / "exp.yaml"
    exp.write_text(BASE.read_text() + "  library_overrides: {SeedGenome.no_such_key: 1}\n")
    assert main(["run", str(exp), "--out", str(tmp_path / "o1"), "--quiet"]) == 2
    assert "unknown NEAT key 'SeedGenome.no_such_key'" in capsys.readouterr().err
    study = _study(tmp_path, "split", "configurations: [8]\nrobots: [3]\nrepetitions: 1\n")
    assert main(["run", str(study), "--out", str(tmp_path / "o2"), "--quiet"]) == 2
    assert "cannot be split evenly over 3 robots" in capsys.readouterr().err


def test_robot_to_robot_needs_the_baseline(tmp_path, capsys):
    assert (
        main(
            [
                "run",
                "seed001_robot_to_robot",
                "--out",
                str(tmp_path / "seed001_robot_to_robot"),
                "--quiet",
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert "seed001_baseline" in err and "summary.json" in err


def test_shipped_studies_expand():
    from thymio_adapt.studies.seed001.plugin import expand_r2r

    _, _, runs = expand_r2r(["seed001_baseline"])
    assert len(runs) == 50 * 20 and len({r.variant for r in runs}) == 50
    assert runs[0].expected_records == {"/*/fitness": 20040}  # config 1: size 60, 334 generations
    _, _, quick = expand_r2r(["seed001_quick"])
    assert {r.config["experiment"]["robots"] for r in quick} == {1, 4}
    with pytest.raises(ConfigError):
        expand_r2r(["seed001_robot_to_robot"], baseline=Path("/nonexistent"))
    assert np.all(np.diff([r.seed for r in runs[:20]]) == 1)


@pytest.mark.slow
def test_two_jobs_give_the_same_study_and_a_rerun_resumes(tmp_path, capsys):
    study = _study(
        tmp_path,
        "jobs",
        "configurations: [8, 13]\nrobots: [1, 2]\nrepetitions: 2\n"
        "set: [evaluations=40, task.steps=60]\n",
    )
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["run", str(study), "--out", str(a), "--quiet"]) == 0
    assert main(["run", str(study), "--out", str(b), "--quiet", "--jobs", "2"]) == 0
    sa, sb = (json.loads((d / "summary.json").read_text()) for d in (a, b))
    for key in ("experiments", "comparisons", "ranking", "max_observed_fitness"):
        assert sa[key] == sb[key]
    capsys.readouterr()
    assert main(["run", str(study), "--out", str(a), "--quiet"]) == 0
    assert "0 run(s) done, 8 already finished" in capsys.readouterr().err
