"""DLES configuration: Table I default, Table II presets, bad input named."""

import pytest

from thymio_adapt.studies.seed002.config import BUDGET_PRESETS, DlesConfig, dles_config
from thymio_adapt.config import ConfigError


def test_defaults_are_table_1():
    c = DlesConfig()
    b = c.budget
    assert (b.outer_population, b.outer_generations, b.inner_population, b.inner_generations) == (
        50,
        10,
        25,
        10,
    )
    assert b.evaluations(True) == 125_500 and b.evaluations(False) == 500
    assert c.d_max == 1.06 and c.physics.evaluation_time == 30.0


def test_table_2_presets():
    assert len(BUDGET_PRESETS) == 5
    assert dles_config(budget="setup2").budget.outer_population == 100
    assert dles_config(budget="setup3").budget.outer_generations == 20
    assert dles_config(budget="setup4").budget.inner_population == 50
    assert dles_config(budget="setup5").budget.inner_generations == 20


@pytest.mark.parametrize(
    "data,field",
    [
        ({"variant": "darwinian"}, "dles.variant"),
        ({"arena": "maze"}, "dles.arena"),
        ({"budget": {"outer_population": 1}}, "dles.budget.outer_population"),
        ({"budget": {"inner_generations": 0}}, "dles.budget.inner_generations"),
        ({"budget": "setup6"}, "dles.budget"),
        ({"arenas": {"step_edges": [0.7, 0.5]}}, "dles.arenas"),
        ({"physics": {"substeps": 0}}, "dles.physics.substeps"),
        ({"bogus": 1}, "dles.bogus"),
    ],
)
def test_bad_input_names_the_field(data, field):
    with pytest.raises(ConfigError) as err:
        dles_config(data)
    assert field in str(err.value)


def test_errors_stay_short_whatever_the_input():
    """A huge value, a huge key and many bad fields give a bounded message naming the fields."""
    from thymio_adapt.studies.seed002.experiment import dles_experiment_from_dict

    bad = {"dles": {"budget": {"outer_population": "x" * 100_000}, "k" * 10_000: 1}}
    bad["dles"].update({f"bogus{i}": i for i in range(50)})
    with pytest.raises(ConfigError) as err:
        dles_experiment_from_dict(bad)
    text = str(err.value)
    assert "dles.budget.outer_population" in text and "dles.bogus0" in text
    assert "more errors" in text and len(text) < 20_000


def test_both_roots_word_an_error_alike_and_never_echo_a_value():
    """Seed 000's root and seed 002's go through one formatter: allowed keys, the value's kind."""
    from thymio_adapt.config import config_from_dict
    from thymio_adapt.studies.seed002.experiment import dles_experiment_from_dict

    secret = "hunter2-" * 3
    with pytest.raises(ConfigError) as e2:
        dles_experiment_from_dict({"dles": {"budget": {"outer_population": secret}, "bogus": 1}})
    with pytest.raises(ConfigError) as e0:
        config_from_dict({"social": {"threshold": secret, "bogus": 1}})
    for err, section, field in ((e2, "dles", "dles.budget.outer_population"),
                                (e0, "social", "social.threshold")):
        text = str(err.value)
        assert f"{field}: " in text and "(got a str)" in text and secret not in text
        assert f"{section}.bogus: unknown key; allowed: " in text


def test_the_bench_projects_the_table_1_study_the_shipped_configs_run(tmp_path):
    from thymio_adapt.studies.seed002.bench import STUDY_EVALUATIONS
    from thymio_adapt.studies.seed002.runner import dles_repetitions, expand_dles

    arenas = ("escape_room", "amphitheatre", "escape_amphitheatre")
    _, exps = expand_dles([f"seed002_{a}" for a in arenas])
    specs = [s for e in exps for s in dles_repetitions(e, tmp_path)]
    assert len(specs) == 3 * 3 * 20
    assert STUDY_EVALUATIONS == sum(s.evaluations for s in specs) == 15_090_000
