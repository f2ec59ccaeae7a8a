"""
Results that cannot be mislabelled.

Variants changed by --set get their own name, shipped configs are listed, and ``rerun`` re-runs a
bag and finds a changed configuration.
"""

import subprocess
import sys

import pytest
import yaml
from conftest import small_config

from thymio_adapt import __version__
from thymio_adapt.bags.bagio import CONFIG_TOPIC, read_run, typestore
from thymio_adapt.cli import main
from thymio_adapt.config import ConfigError
from thymio_adapt.running.rerun import rerun
from thymio_adapt.running.runner import run_swarm
from thymio_adapt.running.study import expand_all


def test_a_set_that_changes_a_variant_renames_it_and_name_overrides():
    _, (cfg,) = expand_all(
        ["seed000_learning_il"], ["social.enabled=true", "social.threshold=0.3"]
    )
    assert cfg.name == "seed000_learning_il__social.enabled-true__social.threshold-0.3"
    assert cfg.social.threshold == 0.3
    _, (same,) = expand_all(["seed000_learning_il"], ["evaluations=3", "seed=9", "robots=3"])
    assert same.name == "seed000_learning_il"  # a shorter or other-seed look is the same variant
    _, (named,) = expand_all(["seed000_learning_il"], ["social.threshold=0.3", "name=my_sl30"])
    assert named.name == "my_sl30"
    study, configs = expand_all(["seed000_learning"], ["learning.sigma_max=2.0"])
    assert all(c.name.endswith("__learning.sigma_max-2.0") for c in configs) and len(configs) == 4


def test_too_many_changes_demand_a_name():
    many = [
        "world.arena=open",
        "social.threshold=0.31",
        "social.rate=0.41",
        "learning.sigma_max=3.5",
        "evolution.lifetime=7",
        "evolution.mutation_rate=0.11",
        "evolution.tournament_size=3",
        "social.store_size=11",
        "evolution.store_size=4",
        "learning.reevaluation_rate=0.13",
    ]
    with pytest.raises(ConfigError, match="--name"):
        expand_all(["seed000_learning_il"], many)


def test_list_shows_every_shipped_config_and_study(capsys):
    from thymio_adapt.running.study import config_dirs

    assert main(["list"]) == 0
    out = capsys.readouterr().out
    base = config_dirs()[0]
    for kind in ("studies", "experiments"):
        for f in (base / kind).glob("*.yaml"):
            assert f"  {f.stem}" in out


def test_version():
    res = subprocess.run(
        [sys.executable, "-m", "thymio_adapt.cli", "--version"], capture_output=True, text=True
    )
    assert res.returncode == 0 and __version__ in res.stdout


def copy_with_config(src, dst, change):
    """Return a copy of the bag ``src`` whose /experiment/config has ``change(dict)`` applied."""
    from rosbags.rosbag2 import Reader, Writer

    ts = typestore()
    with Reader(src) as reader, Writer(dst, version=9) as writer:
        conns = {}
        for c in reader.connections:
            conns[c.id] = writer.add_connection(
                c.topic, c.msgtype, typestore=ts, offered_qos_profiles=c.ext.offered_qos_profiles
            )
        for c, t, raw in reader.messages():
            if c.topic == CONFIG_TOPIC:
                data = yaml.safe_load(ts.deserialize_cdr(raw, c.msgtype).data)
                change(data)
                String = ts.types["std_msgs/msg/String"]
                raw = ts.serialize_cdr(
                    String(data=yaml.safe_dump(data, sort_keys=False)), c.msgtype
                )
            writer.write(conns[c.id], t, raw)


def test_rerun_matches_and_detects_a_changed_config_field(tmp_path, capsys):
    cfg = small_config(robots=2, evaluations=6)
    run_swarm(cfg, tmp_path / "bag")
    report = rerun(tmp_path / "bag")
    assert report.ok and report.records == report.matched == 12 and not report.version_note
    assert main(["rerun", str(tmp_path / "bag")]) == 0
    assert "MATCH: 12 of 12" in capsys.readouterr().out

    copy_with_config(
        tmp_path / "bag", tmp_path / "changed", lambda d: d["learning"].update(sigma_max=2.0)
    )
    assert read_run(tmp_path / "changed").config.learning.sigma_max == 2.0
    report = rerun(tmp_path / "changed")
    assert not report.ok and report.mismatches
    robot, evaluation, what = report.mismatches[0]
    assert "(bag)" in what and "(re-run)" in what
    assert main(["rerun", str(tmp_path / "changed")]) == 1
    out = capsys.readouterr().out
    assert "MISMATCH" in out and "DIFFERENT" in out


def test_rerun_names_a_version_mismatch(tmp_path, monkeypatch, capsys):
    import thymio_adapt

    cfg = small_config(robots=1, evaluations=2)
    run_swarm(cfg, tmp_path / "bag")
    monkeypatch.setattr(thymio_adapt, "__version__", "9.9.9")
    report = rerun(tmp_path / "bag")
    assert "version 0.1.0 (bag) vs 9.9.9 (this install)" in report.version_note
    main(["rerun", str(tmp_path / "bag")])
    assert "software differs" in capsys.readouterr().out
