"""Seed 002's cost projection: core-hours by variant, said before a study starts."""

from __future__ import annotations

import pytest

from thymio_adapt.cli import main
from thymio_adapt.running.ray_pool import RunFailed
from thymio_adapt.studies.seed002 import cost
from thymio_adapt.studies.seed002.config import dles_config
from thymio_adapt.studies.seed002.runner import dles_repetitions, expand_dles


def test_projection_is_evaluations_times_the_timed_seconds_by_variant(tmp_path):
    _, exps = expand_dles(["seed002_escape_room"])
    specs = [s for e in exps for s in dles_repetitions(e, tmp_path)]
    timed = []

    def timer(cfg):
        timed.append(cfg.arena)
        return 0.5

    rows = {r["variant"]: r for r in cost.projection(specs, timer)}
    assert timed == ["escape_room"]  # one arena, one physics: timed once
    lam = rows["seed002_escape_room_lamarckian"]
    assert (lam["runs"], lam["evaluations"]) == (20, 20 * 125_500)
    assert lam["core_hours"] == pytest.approx(20 * 125_500 * 0.5 / 3600)
    assert rows["seed002_escape_room_evolution_only"]["evaluations"] == 20 * 500
    text = cost.projection_text(rows.values())
    total = sum(r["core_hours"] for r in rows.values())
    assert f"total: {total:.1f} core-hours" in text and "lamarckian: 20 run(s)" in text


def test_a_full_evaluation_is_timed_in_the_configured_engine():
    cfg = dles_config(arena="escape_room", physics={"evaluation_time": 2.0})
    seconds = cost.seconds_per_evaluation(cfg, n_bodies=2)
    assert 0.0 < seconds < 60.0


def test_a_large_study_prints_its_projection_before_it_starts(tmp_path, monkeypatch, capsys):
    import thymio_adapt.running.execute as execute

    monkeypatch.setattr(cost, "seconds_per_evaluation", lambda cfg: 0.25)

    def stop(*args, **kwargs):
        raise RunFailed("stopped before running (test)")

    monkeypatch.setattr(execute, "execute_study", stop)
    assert main(["run", "seed002_amphitheatre", "--out", str(tmp_path / "s")]) == 1
    err = capsys.readouterr().err
    assert err.index("cost projection") < err.index("stopped before running")
    assert f"total: {20 * (2 * 125_500 + 500) * 0.25 / 3600:.1f} core-hours" in err  # 349.3


def test_a_small_study_starts_without_one(tmp_path, monkeypatch, capsys):
    import thymio_adapt.running.execute as execute

    monkeypatch.setattr(execute, "execute_study",
                        lambda *a, **k: (_ for _ in ()).throw(RunFailed("stopped (test)")))
    assert main(["run", "seed002_quick", "--out", str(tmp_path / "q")]) == 1
    assert "cost projection" not in capsys.readouterr().err
