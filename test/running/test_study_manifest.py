"""Study directories: manifest, finished-run detection, resume, results table (no Ray here)."""

import json
import math
import sqlite3

import pytest

from thymio_adapt.config import ConfigError
from thymio_adapt.running.execute import execute_study
from thymio_adapt.running.manifest import Manifest, StudyDirError, bag_finished
from thymio_adapt.running.ray_pool import LocalPool
from thymio_adapt.running.results_table import ResultsTable, RunRow, read_measures
from thymio_adapt.studies.seed000.plugin import (
    expand_study,
    main,
    run_seed000,
    summary_from_table,
    summary_results,
)

SMALL = ["robots=3", "evaluations=4"]


def small_study(tmp_path, name="study", reps=2, overrides=()):
    return expand_study(
        ["seed000_learning_il", "seed000_learning_sl0"],
        [*SMALL, *overrides],
        tmp_path / name,
        reps,
    )


def mtimes(study_dir, runs):
    return {
        r.run_id: (study_dir / r.bag / f"{r.bag.split('/')[-1]}.mcap").stat().st_mtime_ns
        for r in runs
    }


def test_manifest_refuses_another_study_or_configuration(tmp_path):
    study, out, runs = small_study(tmp_path)
    Manifest.prepare(out, study, runs)
    assert (
        Manifest.prepare(out, study, runs).hash == Manifest.read(out).hash
    )  # same study: accepted
    with pytest.raises(StudyDirError, match="holds study 'comparison', not 'other'"):
        Manifest.prepare(out, "other", runs)
    _, _, changed = small_study(
        tmp_path, overrides=["evaluations=5"]
    )  # same variant names, other config
    with pytest.raises(
        StudyDirError,
        match=r"different configuration \(changed configuration: seed000_learning_il/rep00",
    ):
        Manifest.prepare(out, study, changed)
    assert issubclass(StudyDirError, ConfigError)  # the CLI exits with 2


def test_command_exits_2_on_a_directory_of_another_configuration(tmp_path, capsys):
    args = [
        "seed000_learning_il",
        "--reps",
        "1",
        "--evaluations",
        "3",
        "--set",
        "robots=2",
        "--quiet",
        "--out",
        str(tmp_path / "s"),
    ]
    assert main(args) == 0
    assert main([*args, "--evaluations", "4"]) == 2
    err = capsys.readouterr().err
    assert "different configuration" in err and "Traceback" not in err


def test_bag_finished_needs_a_closed_mcap_with_every_record(tmp_path):
    study, out, runs = small_study(tmp_path, reps=1)
    run = runs[0]
    run_seed000(run, out / run.bag)
    bag = out / run.bag
    assert bag_finished(bag, run.expected_records) == (True, "")
    assert not bag_finished(bag, {"/*/fitness": 13})[0]  # a record missing
    mcap = next(bag.glob("*.mcap"))
    data = mcap.read_bytes()
    mcap.write_bytes(data[:-40])  # footer cut off
    ok, why = bag_finished(bag, run.expected_records)
    assert not ok and "not closed" in why
    mcap.write_bytes(data)
    (bag / "metadata.yaml").unlink()
    assert not bag_finished(bag, run.expected_records)[0]


def test_resume_skips_finished_runs_and_redoes_broken_ones(tmp_path):
    study, out, runs = small_study(tmp_path, reps=2)
    first = execute_study(runs, run_seed000, out, LocalPool(1), progress=False, study=study)
    assert sorted(first.ran) == sorted(r.run_id for r in runs)
    summary = (summary_from_table(out, figures=False), summary_results(out))[1]
    before = mtimes(out, runs)

    again = execute_study(runs, run_seed000, out, LocalPool(1), progress=False, study=study)
    assert again.ran == [] and sorted(again.skipped) == sorted(before)
    assert mtimes(out, runs) == before  # nothing rewritten

    broken, lost = runs[0], runs[3]
    mcap = next((out / broken.bag).glob("*.mcap"))
    mcap.write_bytes(mcap.read_bytes()[:-100])  # as if killed mid-write
    ResultsTable(out).delete([lost.run_id])  # finished, never recorded
    third = execute_study(runs, run_seed000, out, LocalPool(1), progress=False, study=study)
    assert sorted(third.ran) == sorted([broken.run_id, lost.run_id])
    after = mtimes(out, runs)
    for r in runs[1:3]:
        assert after[r.run_id] == before[r.run_id]
    assert len(ResultsTable(out).rows()) == len(runs)
    summary_from_table(out, figures=False)
    assert summary_results(out) == summary
    manifest = json.loads((out / "manifest.json").read_text())
    assert {r["status"] for r in manifest["runs"]} == {"done"} and manifest["study"] == study


def test_summary_from_table_equals_analysis_of_the_bags(tmp_path):
    from thymio_adapt.analysis import analyze

    study, out, runs = small_study(tmp_path, reps=2)
    execute_study(runs, run_seed000, out, LocalPool(2), progress=False, study=study)
    from_table = summary_from_table(out, tmp_path / "from_table", figures=False)
    from_bags = analyze([out], tmp_path / "from_bags")
    from_bags.pop("figures")
    assert from_table.pop("provenance")["runs"] == from_bags.pop("provenance")["runs"]
    assert from_table == from_bags
    assert from_table["variants"]["seed000_learning_sl0"]["n"] == 2


def test_results_table_keeps_every_measure_and_reads_in_one_line(tmp_path):
    table = ResultsTable(tmp_path / "s")
    measures = {
        "final_fitness": 0.1 + 0.2,
        "curve": [0.5, math.nan, 1 / 3],
        "variant": "v",
        "ok": True,
        "counts": {"SOCIAL": 3},
    }
    table.put(
        RunRow(
            "v/rep00", "s", "v", "cid", "chash", 7, "v/rep00", 1.5, 20.0, "h", measures=measures
        )
    )
    table.put(
        RunRow(
            "v/rep01",
            "s",
            "v",
            "cid",
            "chash",
            8,
            "v/rep01",
            1.5,
            20.0,
            "h",
            measures={**measures, "extra": 2},
        )
    )
    got = read_measures(tmp_path / "s")
    assert got["v/rep00"]["final_fitness"] == 0.1 + 0.2 and got["v/rep00"]["curve"][2] == 1 / 3
    assert math.isnan(got["v/rep00"]["curve"][1]) and got["v/rep00"]["counts"] == {"SOCIAL": 3}
    with sqlite3.connect(table.path) as db:
        cols = [r[1] for r in db.execute("PRAGMA table_info(runs)")]
        assert {"final_fitness", "m_variant", "extra", "curve"} <= set(cols)
        assert db.execute(
            "SELECT seed, final_fitness, extra FROM runs ORDER BY run_id"
        ).fetchall() == [(7, 0.1 + 0.2, None), (8, 0.1 + 0.2, 2)]


def test_results_table_reads_into_pandas_in_one_line(tmp_path):
    pd = pytest.importorskip("pandas")
    table = ResultsTable(tmp_path / "s")
    for seed in (7, 8):
        table.put(
            RunRow(
                f"v/rep{seed}",
                "s",
                "v",
                "cid",
                "chash",
                seed,
                None,
                1.0,
                2.0,
                "h",
                measures={"final_fitness": seed / 10},
            )
        )
    df = pd.read_sql("SELECT * FROM runs", sqlite3.connect(table.path))
    assert list(df.seed) == [7, 8] and list(df.final_fitness) == [0.7, 0.8]


@pytest.mark.slow
@pytest.mark.moment
def test_sigint_then_resume_keeps_finished_runs(tmp_path):
    """The study command interrupted (SIGINT) while the process pool runs, then run again."""
    # mid-study by construction: the SIGINT is sent with the pool's workers held (SIGSTOP) and
    # runs still to do; they continue once the driver terminated them (study_holds)
    import time

    from support.ray_helpers import driver, finished_bag_mtimes, table_rows
    from support.study_holds import interrupt_held, pool_workers, terminated, unplaced_runs

    ref = driver(tmp_path / "ref", reps=3, evaluations=30)
    assert ref.wait(300) == 0, ref.communicate()
    out = tmp_path / "s"
    proc = driver(out, "--jobs", "2", reps=3, evaluations=30)
    deadline = time.monotonic() + 120
    while table_rows(out) < 2:
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.05)
    interrupt_held(proc, pool_workers, lambda: unplaced_runs(out), terminated)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    done = table_rows(out)
    assert 2 <= done < 6
    stamps = finished_bag_mtimes(out)
    again = driver(out, "--jobs", "2", reps=3, evaluations=30)
    _, err = again.communicate(timeout=300)
    assert again.returncode == 0, err
    assert f"{6 - done} run(s) done" in err and f"{done} already finished" in err
    after = finished_bag_mtimes(out)
    assert len(after) == 6 and all(after[b] == t for b, t in stamps.items())
    assert summary_results(out) == summary_results(tmp_path / "ref")


def test_a_node_without_the_study_directory_ships_its_bags_back(tmp_path):
    """
    Test a worker without the study directory (no shared file system).

    A worker that does not see the study directory (no shared file system) returns the bag as an
    archive; the driver puts it in place, and the results are those of a shared directory.
    """
    from dataclasses import replace

    from thymio_adapt.running.ray_pool import execute_task

    class NoSharedDisk(LocalPool):

        def run_unordered(self, run_fn, tasks):
            for t in tasks:
                result = execute_task(
                    run_fn, replace(t, study_hash="elsewhere")
                )  # marker not found
                assert result["bag_archive"] and not (tmp_path / "s" / t.run.bag).exists()
                yield t, result

    study, out, runs = small_study(tmp_path, name="s", reps=1)
    execute_study(runs, run_seed000, out, NoSharedDisk(1), progress=False, study=study)
    shipped = summary_from_table(out, tmp_path / "a", figures=False)
    assert all(bag_finished(out / r.bag, r.expected_records)[0] for r in runs)
    _, out2, runs2 = small_study(tmp_path, name="t", reps=1)
    execute_study(runs2, run_seed000, out2, LocalPool(1), progress=False, study=study)
    shipped.pop("provenance")  # who ran it, where, when: differs by design
    again = summary_from_table(out2, tmp_path / "b", figures=False)
    again.pop("provenance")
    assert again == shipped
