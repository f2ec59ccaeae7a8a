"""Seed 002 end to end: CLI run -> bag -> analyze -> summary; resume; bad input; show --best."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from thymio_adapt.studies.seed002.experiment import dles_experiment_from_dict
from thymio_adapt.studies.seed002.load import read_dles_run
from thymio_adapt.studies.seed002.bag import find_dles_bags
from thymio_adapt.cli import main
from thymio_adapt.studies.seed002.runner import dles_repetitions, run_dles_experiment

VARIANTS = ("evolution_only", "baldwinian", "lamarckian")
# tiny budget and 3 s evaluations: a run takes about a second with the real pybullet evaluator
TINY = {
    "outer_population": 3,
    "outer_generations": 2,
    "inner_population": 2,
    "inner_generations": 2,
}
FAST = {"evaluation_time": 3.0}
FAKE = "support.dles_fakes:FakeEvaluator"


def write_study(tmp_path: Path, reps: int = 2, budget=TINY) -> Path:
    files = []
    for v in VARIANTS:
        p = tmp_path / f"tiny_{v}.yaml"
        p.write_text(
            yaml.safe_dump(
                {
                    "name": f"tiny_{v}",
                    "seed": 5,
                    "repetitions": reps,
                    "dles": {
                        "variant": v,
                        "arena": "escape_amphitheatre",
                        "budget": budget,
                        "physics": FAST,
                    },
                }
            )
        )
        files.append(p.name)
    study = tmp_path / "tiny_study.yaml"
    study.write_text(yaml.safe_dump({"name": "tiny", "experiments": files}))
    return study


def evaluations(budget, learning=True):
    outer = budget["outer_population"] * budget["outer_generations"]
    return (
        outer * (budget["inner_population"] * budget["inner_generations"] + 1)
        if learning
        else outer
    )


@pytest.mark.slow
def test_cli_run_writes_bags_that_analyze_reads(tmp_path, capsys):
    study = write_study(tmp_path)
    out = tmp_path / "runs"
    assert main(["run", str(study), "--out", str(out), "--quiet", "--jobs", "1"]) == 0
    bags = find_dles_bags(out)
    assert len(bags) == 6
    for bag in bags:
        run = read_dles_run(bag)
        assert run.config_error is None
        learning = run.config.dles.learning
        assert len(run.evaluations) == evaluations(TINY, learning)
        assert [b.outer_generation for b in run.bests] == [0, 1]
        assert {e.variant for e in run.evaluations} == {run.config.dles.variant}
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["variants"]) == {f"tiny_{v}" for v in VARIANTS}
    for name, v in summary["variants"].items():
        assert v["n"] == 2 and v["seeds"] == [5, 6]
        assert v["final_best_fitness_mean"] == pytest.approx(
            sum(v["final_best_fitness_per_run"]) / 2
        )
        assert "final_best_fitness_ci90" in v and len(v["best_fitness_mean"]) == 2
        assert len(v["diversity_mean"]) == 2
        assert bool(v["inner_best_mean"]) == (v["variant"] != "evolution_only")
    comps = summary["arenas"]["escape_amphitheatre"]["comparisons"]
    assert {(c["a"], c["b"]) for c in comps} == {
        ("tiny_baldwinian", "tiny_evolution_only"),
        ("tiny_baldwinian", "tiny_lamarckian"),
        ("tiny_evolution_only", "tiny_lamarckian"),
    }
    assert all(
        {"p_value", "p_adjusted", "difference", "difference_ci90", "welch_t"} <= set(c)
        for c in comps
    )
    assert set(summary["arenas"]["escape_amphitheatre"]["improvement"]) == {
        "tiny_baldwinian",
        "tiny_evolution_only",
    }
    for stem in (
        "fig7_escape_amphitheatre",
        "fig8_escape_amphitheatre",
        "components_escape_amphitheatre",
    ):
        assert (out / f"{stem}.png").is_file() and (out / f"{stem}.svg").is_file()
    assert "final best fitness" in capsys.readouterr().out
    # analyze alone gives the same numbers
    again = tmp_path / "again"
    assert main(["analyze", str(out), "--out", str(again)]) == 0
    s2 = json.loads((again / "summary.json").read_text())
    assert {n: v["final_best_fitness_mean"] for n, v in s2["variants"].items()} == {
        n: v["final_best_fitness_mean"] for n, v in summary["variants"].items()
    }
    # a rerun of the finished study runs nothing again and keeps the bags
    mtimes = {b: (b / "metadata.yaml").stat().st_mtime_ns for b in bags}
    assert main(["run", str(study), "--out", str(out), "--quiet"]) == 0
    assert mtimes == {b: (b / "metadata.yaml").stat().st_mtime_ns for b in bags}


def _spec(tmp_path, name, variant="lamarckian", budget=None):
    exp = dles_experiment_from_dict(
        {
            "name": "resume",
            "seed": 2,
            "repetitions": 1,
            "dles": {
                "variant": variant,
                "budget": budget
                or {
                    "outer_population": 4,
                    "outer_generations": 3,
                    "inner_population": 3,
                    "inner_generations": 2,
                },
            },
        }
    )
    return dles_repetitions(exp, tmp_path / name)[0]


def _records(bag):
    run = read_dles_run(bag)
    return run.evaluations, [
        (b.outer_generation, b.individual, b.fitness, b.genome) for b in run.bests
    ]


@pytest.mark.parametrize("stop_at", [3, 40, 60])  # inside generation 0, 1 and 2 (29 records each)
def test_interrupted_run_continues_to_the_same_bag(tmp_path, stop_at):
    full = _spec(tmp_path, "full")
    run_dles_experiment(full, evaluator=FAKE)
    cut = _spec(tmp_path, "cut")
    seen = []

    def interrupt(rec, seq):
        seen.append(seq)
        if seq == stop_at:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_dles_experiment(cut, evaluator=FAKE, on_record=interrupt)
    assert not cut.bag.exists() and cut.work.is_dir()
    res = run_dles_experiment(cut, evaluator=FAKE)
    assert res.status == ("resumed" if stop_at >= 4 * (3 * 2 + 1) + 1 else "done")
    assert not cut.work.exists()
    assert _records(cut.bag) == _records(full.bag)


def test_journal_ahead_of_the_checkpoint_is_cut_back(tmp_path):
    """A crash after a generation was journaled but before its checkpoint was committed."""
    full = _spec(tmp_path, "full")
    run_dles_experiment(full, evaluator=FAKE)
    cut = _spec(tmp_path, "cut")
    per_gen = 4 * (3 * 2 + 1) + 1

    def interrupt(rec, seq):
        if seq == 2 * per_gen + 1:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_dles_experiment(cut, evaluator=FAKE, on_record=interrupt)
    committed = json.loads((cut.work / "committed.json").read_text())
    assert committed["generation"] == 1
    # roll the committed checkpoint back by one generation: the journal now runs ahead of it
    state = cut.work / "dles" / "dles_checkpoint.json"
    gen0 = tmp_path / "gen0.json"
    cut0 = _spec(tmp_path, "cut0")

    def stop_after_gen0(rec, seq):
        if seq == per_gen:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_dles_experiment(cut0, evaluator=FAKE, on_record=stop_after_gen0)
    gen0.write_text((cut0.work / "committed.json").read_text())
    (cut.work / "committed.json").write_text(gen0.read_text())
    state.unlink()
    run_dles_experiment(cut, evaluator=FAKE)
    assert _records(cut.bag) == _records(full.bag)


@pytest.mark.slow
def test_rerun_with_another_configuration_is_refused_before_running(tmp_path, capsys):
    study = write_study(tmp_path, reps=1, budget=dict(TINY, outer_generations=1))
    out = tmp_path / "runs"
    assert main(["run", str(study), "--out", str(out), "--quiet"]) == 0
    assert main(["run", str(study), "--out", str(out), "--quiet", "--set", "dles.d_max=2.0"]) == 2
    assert "--fresh" in capsys.readouterr().err
    assert (
        main(
            ["run", str(study), "--out", str(out), "--quiet", "--fresh", "--set", "dles.d_max=2.0"]
        )
        == 0
    )
    assert read_dles_run(find_dles_bags(out)[0]).config.dles.d_max == 2.0


@pytest.mark.parametrize(
    "override,field",
    [
        ("dles.budget.outer_population=1", "dles.budget.outer_population"),
        ("dles.budget.inner_generations=-3", "dles.budget.inner_generations"),
        ("dles.budget=setup9", "dles.budget"),
        ("dles.arena=moon", "dles.arena"),
        ("dles.variant=darwinian", "dles.variant"),
    ],
)
def test_invalid_budget_arena_or_variant_fails_before_running(tmp_path, capsys, override, field):
    out = tmp_path / "runs"
    rc = main(
        ["run", "seed002_escape_room_lamarckian", "--out", str(out), "--quiet", "--set", override]
    )
    err = capsys.readouterr().err
    assert rc == 2
    assert f"{field}:" in err and "Traceback" not in err
    assert not out.exists()


def test_shipped_configs_validate():
    from thymio_adapt.studies.seed002.runner import expand_dles

    for arena in ("escape_room", "amphitheatre", "escape_amphitheatre"):
        study, exps = expand_dles([f"seed002_{arena}"])
        assert [e.dles.variant for e in exps] == list(VARIANTS)
        assert all(e.dles.arena == arena and e.repetitions == 20 for e in exps)
        assert all(
            e.dles.budget.evaluations(e.dles.learning) == (125_500 if e.dles.learning else 500)
            for e in exps
        )
    _, abl = expand_dles(["seed002_ablation"])
    assert [tuple(e.dles.budget.model_dump().values()) for e in abl] == [
        (50, 10, 25, 10),
        (100, 10, 25, 10),
        (50, 20, 25, 10),
        (50, 10, 50, 10),
        (50, 10, 25, 20),
    ]
    _, quick = expand_dles(["seed002_quick"])
    assert [e.dles.variant for e in quick] == list(VARIANTS)
    assert {e.dles.arena for e in quick} == {"escape_amphitheatre"}


def _one_generation_run(tmp_path, name):
    """Run one generation of 8 (evolution only, 3 s evaluations); return its spec and best."""
    exp = dles_experiment_from_dict(
        {
            "name": name,
            "seed": 1,
            "repetitions": 1,
            "dles": {
                "variant": "evolution_only",
                "budget": {
                    "outer_population": 8,
                    "outer_generations": 1,
                    "inner_population": 2,
                    "inner_generations": 1,
                },
                "physics": FAST,
            },
        }
    )
    spec = dles_repetitions(exp, tmp_path)[0]
    run_dles_experiment(spec)
    return spec, max(read_dles_run(spec.bag).bests,
                     key=lambda b: (b.fitness, b.outer_generation))


def test_show_best_writes_the_replay_png_without_display(tmp_path, monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    spec, best = _one_generation_run(tmp_path, "show")
    png = tmp_path / "best.png"
    assert main(["show", str(spec.bag), "--best", "--out", str(png)]) == 0
    out = capsys.readouterr().out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    if "no actuator" not in out:
        # evolution only: the assigned fitness is this very controller's evaluation, replayed
        # exactly
        assert f"replay fitness {best.fitness:.3f} (assigned {best.fitness:.3f}: matches)" in out
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["show", str(spec.bag), "--best", "--gui"]) == 2
    assert "no display" in capsys.readouterr().err


class _Viewer:
    """MuJoCo's passive viewer where no display exists: it records what it is shown."""

    def __init__(self, model, data):
        self.model, self.data = model, data
        self.times: list[float] = []
        self.running, self.closed, self.polls = True, False, 0

    def is_running(self):
        self.polls += 1  # a replay that never steps (a body rejected at spawn) ends too
        return self.running and self.polls < 10_000

    def sync(self):
        if self.times and self.data.time < self.times[-1]:  # a second replay began: close
            self.running = False
        self.times.append(float(self.data.time))

    def close(self):
        self.closed = True


def test_show_best_gui_plays_the_runs_mujoco_physics_in_its_viewer(
    tmp_path, monkeypatch, capsys
):
    import mujoco.viewer

    from thymio_adapt.studies.seed002 import show

    spec, best = _one_generation_run(tmp_path, "gui")
    assert read_dles_run(spec.bag).config.dles.physics.backend == "mujoco"  # the default engine
    viewers = []
    monkeypatch.setattr(
        mujoco.viewer, "launch_passive", lambda m, d: viewers.append(_Viewer(m, d)) or viewers[-1]
    )
    monkeypatch.setattr(show, "_RealTime", lambda controller, period: controller)
    monkeypatch.setattr(show.time, "sleep", lambda s: None)
    monkeypatch.setenv("DISPLAY", ":0")
    assert main(["show", str(spec.bag), "--best", "--gui"]) == 0
    out = capsys.readouterr().out
    if "no actuator" in out:
        pytest.skip("this tiny run's best cannot move")
    (viewer,) = viewers
    assert "replaying in the MuJoCo viewer" in out and viewer.closed
    steps = viewer.times[:-1]  # the last sync is the second replay's first
    # it watched the evaluating data itself, one sync per control step of the first replay
    assert len(steps) > 1
    assert steps == pytest.approx([0.05 * (k + 1) for k in range(len(steps))])
    assert f"replay: fitness {best.fitness:.3f}," in out  # the run's own fitness, replayed


def test_show_of_a_missing_bag_is_a_clear_error(tmp_path, capsys):
    assert main(["show", str(tmp_path / "nope"), "--best"]) == 2
    assert "no such file" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.moment
def test_ctrl_c_then_the_same_command_continues(tmp_path):
    """
    A real SIGINT to the CLI's process group (as Ctrl-C in a terminal) with 2 worker processes.

    Exit 130, the finished generations are kept, and the same command finishes the run with the bag
    an uninterrupted run writes.
    """
    import subprocess
    import sys
    import time

    from support.study_holds import committed_generation, interrupt_held, interrupted, pool_workers

    budget = {
        "outer_population": 4,
        "outer_generations": 8,
        "inner_population": 2,
        "inner_generations": 2,
    }
    study = write_study(tmp_path, reps=1, budget=budget)
    lam = tmp_path / "tiny_lamarckian.yaml"
    out = tmp_path / "runs"
    cmd = [
        sys.executable,
        "-m",
        "thymio_adapt.cli",
        "run",
        str(lam),
        "--out",
        str(out),
        "--quiet",
        "--jobs",
        "2",
    ]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    work = out / "tiny_lamarckian" / "rep00_seed5.work"
    committed = work / "committed.json"
    deadline = time.monotonic() + 60
    while not committed.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert proc.poll() is None, "the run finished before it could be interrupted"
    # with the evaluation workers held the driver can commit at most one more generation: two
    # must be left after the committed one for the run to be unfinished whatever the machine's
    # speed; the workers continue with the SIGINT pending (their jobs stop)
    last = budget["outer_generations"] - 1
    interrupt_held(proc, pool_workers, lambda: last - 1 - committed_generation(work),
                   interrupted, group=True)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted" in err
    assert committed.exists() and not (out / "tiny_lamarckian" / "rep00_seed5").exists()
    rerun = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert rerun.returncode == 0, rerun.stderr
    assert "1 run(s) resumed" in rerun.stderr
    ref = tmp_path / "ref"
    assert main(["run", str(lam), "--out", str(ref), "--quiet"]) == 0
    assert _records(out / "tiny_lamarckian" / "rep00_seed5") == _records(
        ref / "tiny_lamarckian" / "rep00_seed5"
    )
    del study


def test_show_of_a_non_bag_and_bench_of_a_non_dles_config_are_clear_errors(
    tmp_path, monkeypatch, capsys
):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["show", str(tmp_path), "--best", "--gui"]) == 2
    assert "not a bag" in capsys.readouterr().err
    assert main(["bench", "seed000_learning_il"]) == 2
    assert "bench CONFIG: not available for seed 000" in capsys.readouterr().err
