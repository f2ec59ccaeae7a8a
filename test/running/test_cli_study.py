"""
``thymio-adapt run`` on the study executor.

``--ray`` gives the table and summary of the process pool (summary.json identical but for its
provenance: who ran it, where, when), the same command again skips finished runs, another
configuration in the same folder is refused (exit 2) unless ``--force``, and ``analyze`` of a study
reads its table.
"""

import json
import os
import sqlite3
import subprocess
import sys

import pytest

from thymio_adapt.cli import main
from thymio_adapt.studies.seed000.plugin import PROVENANCE, summary_results

STUDY = [
    "seed000_learning_il",
    "seed000_learning_sl30",
]  # sl30: social learning, so sources data too
SMALL = ["--reps", "2", "--evaluations", "4", "--set", "robots=3", "--quiet"]


def run_args(out, *extra):
    return ["run", *STUDY, *SMALL, "--out", str(out), *extra]


def table(out) -> list[tuple]:
    """Return the rows (measures exactly, but without the bag's provenance: who ran it, when)."""
    with sqlite3.connect(f"file:{out / 'results.sqlite'}?mode=ro", uri=True) as db:
        rows = db.execute(
            "SELECT run_id, study, variant, config_id, config_hash, seed, bag, measures_json "
            "FROM runs ORDER BY run_id"
        ).fetchall()
    out = []
    for *fixed, measures in rows:
        m = json.loads(measures)
        assert m.pop(PROVENANCE)["version"]
        out.append((*fixed, json.dumps(m, sort_keys=True)))
    return out


def provenance_runs(out) -> dict:
    """summary.json's per-bag provenance (recorded by each run: host, command, date...)."""
    runs = json.loads((out / "summary.json").read_text())["provenance"]["runs"]
    assert runs and all(p.get("version") for p in runs.values()), runs
    return runs


def bag_dirs(out) -> list[str]:
    return sorted(str(p.relative_to(out)) for p in out.glob("*/rep*"))


def bag_mtimes(out) -> dict[str, int]:
    return {str(p.relative_to(out)): p.stat().st_mtime_ns for p in out.glob("*/*/*.mcap")}


@pytest.fixture(scope="module")
def pool_study(tmp_path_factory):
    """Return the small study run once by the process pool (in this process, ``--jobs 1``)."""
    out = tmp_path_factory.mktemp("pool") / "study"
    assert main(run_args(out)) == 0
    return out


@pytest.mark.slow
def test_run_on_local_ray_writes_the_table_and_summary_of_the_pool(pool_study, tmp_path):
    home = tmp_path / "home"
    home.mkdir()
    env = {k: v for k, v in os.environ.items() if not k.startswith("RAY_")}
    env.update(HOME=str(home), MPLBACKEND="Agg", MPLCONFIGDIR=str(tmp_path / "mpl"))
    out = tmp_path / "ray"
    r = subprocess.run(
        [sys.executable, "-m", "thymio_adapt.cli", *run_args(out, "--ray", "--jobs", "2")],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert "4 run(s) done" in r.stderr
    assert table(out) == table(pool_study) and len(table(out)) == 4
    assert summary_results(out) == summary_results(pool_study)
    assert sorted(provenance_runs(out)) == sorted(str(out / k) for k in bag_dirs(pool_study))
    assert {"fitness.png", "sources.png"} <= {p.name for p in out.iterdir()}  # figures drawn too
    assert not any(home.iterdir()), list(home.rglob("*"))  # Ray wrote nothing in $HOME


def test_summary_from_the_table_is_the_analysis_of_the_bags(pool_study, tmp_path):
    from thymio_adapt.analysis import analyze

    analyze([pool_study], tmp_path / "bags")  # reads every bag
    assert summary_results(tmp_path / "bags") == summary_results(pool_study)
    assert provenance_runs(tmp_path / "bags") == provenance_runs(
        pool_study
    )  # each bag's, from the table
    summary = json.loads((pool_study / "summary.json").read_text())
    assert summary["variants"]["seed000_learning_sl30"]["sources"]["social_steps"] > 0
    assert (
        main(["analyze", str(pool_study), "--out", str(tmp_path / "a")]) == 0
    )  # analyze uses the table
    assert summary_results(tmp_path / "a") == summary_results(pool_study)


def test_the_same_command_again_skips_finished_runs_and_redoes_a_lost_one(pool_study, capsys):
    before, rows = bag_mtimes(pool_study), table(pool_study)
    summary = summary_results(pool_study)
    capsys.readouterr()
    assert main(run_args(pool_study)) == 0
    assert "0 run(s) done: all 4 already finished" in capsys.readouterr().err
    assert bag_mtimes(pool_study) == before and table(pool_study) == rows
    lost = sorted(before)[1]
    os.unlink(pool_study / lost)  # as if never finished
    assert main(run_args(pool_study)) == 0
    assert "1 run(s) done on 1 node(s), 3 already finished" in capsys.readouterr().err
    after = bag_mtimes(pool_study)
    assert {k: v for k, v in after.items() if k != lost} == {
        k: v for k, v in before.items() if k != lost
    }
    assert table(pool_study) == rows and summary_results(pool_study) == summary


def test_another_configuration_in_the_same_folder_is_refused_unless_force(tmp_path, capsys):
    out = tmp_path / "s"
    args = [
        "run",
        "seed000_learning_il",
        "--reps",
        "1",
        "--evaluations",
        "3",
        "--set",
        "robots=2",
        "--quiet",
        "--out",
        str(out),
    ]
    assert main(args) == 0
    manifest = (out / "manifest.json").read_text()
    capsys.readouterr()
    assert main([*args, "--evaluations", "4"]) == 2
    err = capsys.readouterr().err
    assert "different configuration (changed configuration: seed000_learning_il/rep00_seed0" in err
    assert "--force" in err and "Traceback" not in err
    assert (out / "manifest.json").read_text() == manifest  # nothing touched
    assert main(["run", "seed000_learning_sl0", *args[2:]]) == 2  # another study
    assert (
        "holds study 'seed000_learning_il', not 'seed000_learning_sl0'" in capsys.readouterr().err
    )
    assert main([*args, "--evaluations", "4", "--force"]) == 0  # deleted, run afresh
    assert (
        json.loads((out / "manifest.json").read_text())["study_hash"]
        != json.loads(manifest)["study_hash"]
    )
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    assert main([*args[:-1], str(other)]) == 2  # not a study folder
    assert "was not made by a study run" in capsys.readouterr().err
    assert (other / "notes.txt").read_text() == "mine"


def test_a_mistyped_config_name_gets_the_closest_shipped_names():
    from thymio_adapt.config import ConfigError
    from thymio_adapt.running.study import find_config, shipped_names

    assert {"seed000_learning", "seed000_learning_sl75", "seed001_quick"} <= set(shipped_names())
    with pytest.raises(ConfigError, match="did you mean seed000_learning_sl75 or "):
        find_config("seed000_lerning_sl75")
    with pytest.raises(ConfigError) as no_match:
        find_config("completely_else")
    assert "did you mean" not in str(no_match.value)
