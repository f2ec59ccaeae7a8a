"""
The study seam: one study list, and a fourth study added with one line.

The toy study of ``examples/toy_study``, kept outside the package, runs through ``run``,
``analyze`` and ``rerun`` once registered; the command line dispatches every command through the
one list.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from thymio_adapt import studies
from thymio_adapt.cli import main
from thymio_adapt.config import ConfigError

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
TOY = EXAMPLES / "toy_study" / "toy.yaml"


@pytest.fixture
def toy(monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLES))
    monkeypatch.setitem(studies.STUDIES, "toy", "toy_study.study")  # what register() does
    yield studies.get("toy")
    for name in [m for m in sys.modules if m.startswith("toy_study")]:
        del sys.modules[name]


def _bags(out: Path) -> list[Path]:
    return sorted(p.parent for p in out.rglob("metadata.yaml") if ".staging" not in p.parts)


def test_a_registered_study_runs_analyses_and_reruns(toy, tmp_path, capsys):
    out = tmp_path / "s"
    assert main(["run", str(TOY), "--out", str(out), "--quiet"]) == 0
    bags = _bags(out)
    assert [b.name for b in bags] == ["rep00_seed7", "rep01_seed8", "rep02_seed9"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["variants"]["toy_demo"]["n"] == 3
    from toy_study.study import read_bag

    finals = []
    for bag in bags:
        config, records = read_bag(bag)
        assert len(records) == 60 and config["seed"] == int(bag.name[-1])
        best = [r["best"] for r in records]
        assert best == sorted(best)  # the best so far never falls
        # it is the best of the starting memome and every challenger: the learner keeps the best
        assert best[-1] == max(best[0], *(r["fitness"] for r in records))
        assert best[-1] > sorted(r["fitness"] for r in records)[30]
        finals.append(best[-1])
    assert len(set(finals)) == 3  # three seeds, three different runs

    capsys.readouterr()
    assert main(["analyze", str(out)]) == 0
    assert json.loads((out / "summary.json").read_text()) == summary
    assert main(["rerun", str(bags[1])]) == 0
    assert "MATCH: 60 of 60 records" in capsys.readouterr().out

    # the same command resumes (nothing to do); --force starts the study anew
    assert main(["run", str(TOY), "--out", str(out), "--quiet"]) == 0
    assert "0 run(s) done, 3 already finished" in capsys.readouterr().err
    assert main(["run", str(TOY), "--out", str(out), "--quiet", "--force"]) == 0
    assert "3 run(s) done, 0 already finished" in capsys.readouterr().err


def test_rerun_tells_a_changed_task_apart(toy, tmp_path, monkeypatch, capsys):
    out = tmp_path / "s"
    assert main(["run", str(TOY), "--out", str(out), "--quiet", "--reps", "1"]) == 0
    import toy_study.task as task

    monkeypatch.setattr(task, "fitness", lambda w: float(1.0 - abs(w - 0.4).mean()))
    capsys.readouterr()
    assert main(["rerun", str(_bags(out)[0])]) == 1
    assert "DIFFERENT" in capsys.readouterr().out


def test_name_seed_and_set_reach_the_registered_study(toy, tmp_path):
    out = tmp_path / "s"
    assert main(["run", str(TOY), "--out", str(out), "--quiet", "--name", "mine", "--seed", "40",
                 "--set", "toy.evaluations=5", "--reps", "2"]) == 0
    names = [str(b.relative_to(out)) for b in _bags(out)]
    assert names == ["mine/rep00_seed40", "mine/rep01_seed41"]
    from toy_study.study import read_bag

    assert len(read_bag(_bags(out)[0])[1]) == 5


def test_configs_of_two_studies_in_one_command_are_refused_by_name(toy):
    with pytest.raises(ConfigError, match="different studies.*toy study.*seed 000"):
        studies.for_configs([TOY, "seed000_learning_il"])
    assert studies.for_configs([TOY]).name == "toy"
    assert studies.for_configs([]).name == studies.DEFAULT


def test_every_shipped_study_claims_its_own_configs():
    assert studies.for_configs(["seed000_learning"]).name == "seed000"
    assert studies.for_configs(["seed001_baseline"]).name == "seed001"
    assert studies.for_configs(["seed002_quick"]).name == "seed002"


def test_a_command_a_study_lacks_is_refused_by_name(tmp_path):
    with pytest.raises(ConfigError, match="show: not available for seed 001"):
        studies.get("seed001").show(None)
    bag = tmp_path / "nope"
    assert main(["show", str(bag), "--best"]) == 2


#: a small run of each shipped study, named on the command line
SMALL = {
    "seed000": ["seed000_learning_il", "--evaluations", "6"],
    "seed001": ["seed001_foraging", "--evaluations", "60", "--set", "task.steps=100",
                "--set", "learning.population_size=20"],
    "seed002": ["seed002_quick_evolution_only", "--set", "dles.budget.outer_population=3",
                "--set", "dles.budget.outer_generations=2", "--set",
                "dles.budget.inner_population=2", "--set", "dles.budget.inner_generations=2",
                "--set", "dles.physics.evaluation_time=3.0"],
}


@pytest.mark.parametrize("study", sorted(SMALL))
def test_every_study_names_its_variant_and_reruns_its_bag(study, tmp_path, capsys):
    out = tmp_path / "s"
    args = ["run", *SMALL[study], "--reps", "1", "--name", "mine", "--out", str(out), "--quiet"]
    assert main(args) == 0
    (bag,) = _bags(out)
    assert bag.parent.name == "mine"
    assert studies.for_bag(bag).name == study
    capsys.readouterr()
    assert main(["rerun", str(bag)]) == 0
    said = capsys.readouterr().out
    assert "MATCH" in said and "DIFFERENT" not in said, said


def test_a_seed001_or_seed002_rerun_tells_a_different_run_apart(tmp_path, monkeypatch, capsys):
    import thymio_adapt.studies.seed001.runner as r001
    import thymio_adapt.studies.seed002.runner as r002

    for study, module, name in (("seed001", r001, "run_r2r"),
                                ("seed002", r002, "run_dles_experiment")):
        out = tmp_path / study
        assert main(["run", *SMALL[study], "--reps", "1", "--out", str(out), "--quiet"]) == 0
        (bag,) = _bags(out)
        real = getattr(module, name)
        if study == "seed001":
            def other(cfg, *a, real=real, **kw):  # another seed: another run
                return real(cfg.model_copy(update={"seed": cfg.seed + 1}), *a, **kw)
        else:
            def other(spec, *a, real=real, **kw):
                exp = spec.experiment.model_copy(update={"seed": spec.experiment.seed + 1})
                return real(type(spec)(exp, spec.bag), *a, **kw)
        monkeypatch.setattr(module, name, other)
        capsys.readouterr()
        assert main(["rerun", str(bag)]) == 1
        assert "DIFFERENT" in capsys.readouterr().out
