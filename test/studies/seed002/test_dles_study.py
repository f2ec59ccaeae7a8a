"""
Seed 002 (DLES) studies on the study executor.

The process pool and a private local Ray instance give the same results table and summary.json
(the analysis of the same bags), a rerun skips finished runs, an interrupted Ray study continues
its unfinished run from its last finished generation, older bags are adopted and other
configurations refused.
"""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from contextlib import chdir
from pathlib import Path

import pytest
from support.study_holds import committed_generation, interrupt_held, ray_workers, terminated

from thymio_adapt.cli import main
from thymio_adapt.studies.seed000.plugin import summary_results

# shipped study, tiny budget, 3 s evaluations: a run takes about a second (real pybullet evaluator)
TINY = ["--set", "dles.budget.outer_population=3", "--set", "dles.budget.outer_generations=2",
        "--set", "dles.budget.inner_population=2", "--set", "dles.budget.inner_generations=2",
        "--set", "dles.physics.evaluation_time=3.0"]
LONGER = ["--set", "dles.budget.outer_population=4", "--set", "dles.budget.outer_generations=4",
          "--set", "dles.budget.inner_population=2", "--set", "dles.budget.inner_generations=2",
          "--set", "dles.physics.evaluation_time=3.0"]
#: LONGER's physics and budget make another variant: the suffix the command line gives its name
RENAMED = "__dles.physics.evaluation_time-3.0__dles.budget-4x4x2x2"
VARIABLE = ("wall_seconds", "host", "finished_at", "attempts")


def run_args(*extra, budget=TINY, reps=2, study="seed002_quick"):
    return ["run", study, "--out", "study", "--reps", str(reps), "--quiet", *budget, *extra]


def private_env(tmp_path: Path) -> tuple[Path, dict[str, str]]:
    """Return a $HOME of the test's own and no RAY_* settings of the caller (test_ray_local)."""
    home = tmp_path / "home"
    home.mkdir(exist_ok=True)
    env = {k: v for k, v in os.environ.items() if not k.startswith("RAY_")}
    env.update(HOME=str(home), MPLBACKEND="Agg", MPLCONFIGDIR=str(tmp_path / "mpl"))
    return home, env


def cli(args, cwd: Path, env: dict[str, str], **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "thymio_adapt.cli", *args], cwd=cwd, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, **kw)


def finish(proc: subprocess.Popen, timeout: float = 120) -> tuple[int, str]:
    try:
        _, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        raise
    return proc.returncode, err


def table(study: Path) -> list[tuple]:
    """Return the results rows without what depends on where and when a run executed."""
    with sqlite3.connect(f"file:{study / 'results.sqlite'}?mode=ro", uri=True) as db:
        db.row_factory = sqlite3.Row
        rows = db.execute("SELECT * FROM runs ORDER BY run_id").fetchall()
    return [tuple((k, r[k]) for k in r.keys() if k not in VARIABLE) for r in rows]


def bag_mtimes(study: Path) -> dict[str, int]:
    return {str(p.relative_to(study)): p.stat().st_mtime_ns for p in study.glob("*/rep*/*")}


def records(bag: Path):
    from thymio_adapt.studies.seed002.load import read_dles_run

    run = read_dles_run(bag)
    bests = [(b.outer_generation, b.individual, b.fitness, b.genome) for b in run.bests]
    return run.evaluations, bests


@pytest.fixture(scope="module")
def pool_study(tmp_path_factory):
    """
    Run seed002_quick (3 variants x 2 repetitions, tiny budget) on the process pool.

    In this process, with 2 evaluation worker processes per run; the study folder is ``study``
    relative to the working directory, so summary.json names the same bag paths as Ray's.
    """
    cwd = tmp_path_factory.mktemp("pool")
    with chdir(cwd):
        assert main(run_args("--jobs", "2")) == 0
    return cwd / "study"


@pytest.mark.slow
def test_pool_study_writes_a_row_per_run_with_the_analysis_measures(pool_study):
    rows = table(pool_study)
    assert len(rows) == 6
    summary = json.loads((pool_study / "summary.json").read_text())
    for row in rows:
        r = dict(row)
        m = json.loads(r["measures_json"])
        v = summary["variants"][r["variant"]]
        assert m["variant"] == r["variant"] and m["seed"] == r["seed"]
        i = v["seeds"].index(r["seed"])
        assert m["final_best_fitness"] == v["final_best_fitness_per_run"][i]
        assert len(m["best_fitness"]) == len(m["diversity"]) == 2
        assert m["final_best_fitness"] == m["best_fitness"][-1]
        assert m["evaluations"] == v["evaluations_per_run"][i]
        assert (m["inner_best"] is None) == (m["dles_variant"] == "evolution_only")
        assert m["resumed_evaluations"] == 0
        assert not (pool_study / (r["bag"] + ".work")).exists()
    # summary.json of the run is the analysis of its bags
    with chdir(pool_study.parent):
        assert main(["analyze", "study", "--out", "again"]) == 0
    a = json.loads((pool_study.parent / "again" / "summary.json").read_text())
    assert a["variants"] == summary["variants"] and a["arenas"] == summary["arenas"]


def test_rerun_skips_every_finished_run(pool_study, capsys):
    before = bag_mtimes(pool_study)
    rows = table(pool_study)
    summary = summary_results(pool_study)
    with chdir(pool_study.parent):
        assert main(run_args("--jobs", "2")) == 0
    assert "0 run(s) done: all 6 already finished" in capsys.readouterr().err
    assert bag_mtimes(pool_study) == before and len(before) >= 6
    assert table(pool_study) == rows
    assert summary_results(pool_study) == summary


@pytest.mark.slow
def test_local_ray_gives_the_table_and_summary_of_the_pool(pool_study, tmp_path):
    home, env = private_env(tmp_path)
    rc, err = finish(cli(run_args("--ray", "--jobs", "2"), tmp_path, env), timeout=180)
    assert rc == 0, err
    assert "on Ray" in err
    out = tmp_path / "study"
    assert table(out) == table(pool_study)
    assert summary_results(out) == summary_results(pool_study)
    assert not any(home.iterdir()), list(home.rglob("*"))      # Ray wrote nothing in $HOME
    # the same command again (on Ray) skips them all
    before = bag_mtimes(out)
    rc, err = finish(cli(run_args("--ray", "--jobs", "2"), tmp_path, env), timeout=180)
    assert rc == 0, err
    assert "all 6 already finished" in err and bag_mtimes(out) == before


@pytest.mark.slow
# Ray 2.61's core worker can abort on SIGINT with an internal check failure ('Tried to complete
# task that was not pending', task_manager.cc) -- a Ray race, not ours: one rerun.
@pytest.mark.moment
@pytest.mark.flaky(reruns=1, reruns_delay=2)
def test_interrupted_ray_study_continues_from_the_last_finished_generation(tmp_path):
    """
    Interrupt the driver while the run is in a Ray task, then run the same command again.

    SIGINT after the first generation was committed: exit 130; the same command continues that
    run (1 run resumed) to the bag an uninterrupted run writes.
    """
    _, env = private_env(tmp_path)
    exp = "seed002_quick_lamarckian"
    args = run_args("--ray", "--jobs", "1", budget=LONGER, reps=1, study=exp)
    work = tmp_path / "study" / (exp + RENAMED) / "rep00_seed0.work"
    committed = work / "committed.json"
    proc = cli(args, tmp_path, env)
    deadline = time.monotonic() + 90
    while not committed.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert proc.poll() is None, "the run finished (or failed) before it could be interrupted"
    # the driver (as test_ray_local.py does), with the run's Ray worker held while generations
    # are left to do; it continues once the driver's shutdown has terminated it
    last = 3  # LONGER's last outer generation
    interrupt_held(proc, ray_workers, lambda: last - committed_generation(work), terminated)
    rc, err = finish(proc, timeout=90)
    assert rc == 130, err
    assert committed.exists()
    assert not (tmp_path / "study" / (exp + RENAMED) / "rep00_seed0").exists()
    rc, err = finish(cli(args, tmp_path, env), timeout=180)
    assert rc == 0, err
    assert "1 run(s) resumed" in err
    ref = tmp_path / "ref"
    ref.mkdir()
    rc, err = finish(cli([a for a in args if a not in ("--ray",)], ref, env), timeout=180)
    assert rc == 0, err
    bag = Path("study") / (exp + RENAMED) / "rep00_seed0"
    assert records(tmp_path / bag) == records(ref / bag)


def test_bags_of_an_older_folder_are_adopted_and_other_configurations_refused(tmp_path, capsys):
    """
    Adopt the finished bags of a folder without a results table; refuse other configurations.

    Such a folder was made before studies had a table: its bags are not rerun. Another
    configuration in the folder is refused naming --fresh, which replaces it.
    """
    from thymio_adapt.studies.seed002.runner import (
        dles_repetitions,
        expand_dles,
        run_dles_experiment,
    )

    out = tmp_path / "old"
    overrides = [a for a in TINY if a != "--set"]
    _, exps = expand_dles(["seed002_quick_evolution_only"], overrides)
    spec = dles_repetitions(exps[0], out, 1)[0]
    run_dles_experiment(spec)
    mtime = (spec.bag / "metadata.yaml").stat().st_mtime_ns
    args = ["run", "seed002_quick_evolution_only", "--out", str(out), "--reps", "1", "--quiet",
            *TINY]
    assert main(args) == 0
    err = capsys.readouterr().err
    assert "1 finished bag(s) adopted" in err and "all 1 already finished" in err
    assert (spec.bag / "metadata.yaml").stat().st_mtime_ns == mtime
    assert len(table(out)) == 1
    assert main([*args, "--set", "dles.d_max=2.0"]) == 2
    err = capsys.readouterr().err
    assert "--fresh" in err and "Traceback" not in err
    assert (spec.bag / "metadata.yaml").stat().st_mtime_ns == mtime
    assert main([*args, "--set", "dles.d_max=2.0", "--fresh"]) == 0
    from thymio_adapt.studies.seed002.load import read_dles_run

    # --set made another variant, under a name of its own (results never filed under another's)
    _, (other,) = expand_dles(["seed002_quick_evolution_only"], [*overrides, "dles.d_max=2.0"])
    assert other.name == exps[0].name.replace("__dles.budget", "__dles.d_max-2.0__dles.budget")
    renamed = out / other.name / spec.bag.name
    assert read_dles_run(renamed).config.dles.d_max == 2.0


def test_work_folder_is_kept_next_to_the_final_bag(tmp_path):
    """
    Keep checkpoint and journal where the next attempt (another staging folder) finds them.

    Elsewhere (a worker that does not see the study directory) next to its bag.
    """
    from thymio_adapt.studies.seed002.runner import dles_repetitions, expand_dles
    from thymio_adapt.studies.seed002.plugin import study_runs, work_dir_of

    _, exps = expand_dles(["seed002_quick_evolution_only"])
    study = tmp_path / "s"
    run = study_runs(dles_repetitions(exps[0], study, 1), study)[0]
    assert run.bag == "seed002_quick_evolution_only/rep00_seed0"
    staged = study / ".staging" / "x-123" / "rep00_seed0"
    assert work_dir_of(run, staged) == study / "seed002_quick_evolution_only" / "rep00_seed0.work"
    assert work_dir_of(run, tmp_path / "t" / "rep00_seed0") == tmp_path / "t" / "rep00_seed0.work"
