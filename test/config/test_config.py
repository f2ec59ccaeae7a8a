"""Configuration validation: defaults are the seed's table; bad input names field and range."""

import pytest

from thymio_adapt.config import (
    ConfigError,
    ExperimentConfig,
    config_from_dict,
    load_config,
)


def test_defaults_are_the_seed_parameter_table():
    c = ExperimentConfig()
    assert (c.learning.reevaluation_rate, c.learning.reevaluation_weight) == (0.2, 0.8)
    assert (c.learning.sigma_initial, c.learning.sigma_min, c.learning.sigma_max) == (
        1.0,
        0.01,
        4.0,
    )
    assert (c.social.rate, c.social.store_size) == (0.3, 20)
    assert (c.evolution.inactive_chance, c.evolution.tournament_size) == (0.3, 2)
    assert (c.evolution.mutation_rate, c.evolution.store_size) == (0.05, 5)
    assert c.controller.weight_range == 4.0 and c.task.max_fitness == 105000
    assert c.evaluation_seconds == pytest.approx(10.25)
    assert c.task.max_fitness == 2 * c.controller.max_speed * c.timing.evaluation_steps


@pytest.mark.parametrize(
    "data, overrides, needle",
    [
        (
            {"learning": {"sigma_maxx": 3}},
            [],
            "learning.sigma_maxx: unknown key; allowed: sigma_initial",
        ),
        ({}, ["social.treshold=0.3"], "social.treshold: unknown key"),
        ({}, ["nonsense=1"], "nonsense: unknown key"),
        ({"robots": "six"}, [], "robots: Input should be a valid integer"),
        (
            {},
            ["social.threshold=1.5"],
            "social.threshold: Input should be less than or equal to 1",
        ),
        (
            {},
            ["evolution.mutation_rate=-0.1"],
            "evolution.mutation_rate: Input should be greater than or equal to 0",
        ),
        ({"learning": {"sigma_min": 2.0}}, [], "sigma_min <= sigma_initial"),
        ({"social": 3}, [], "social: Input should be a valid dictionary"),
        ({}, ["robots"], "expected key=value"),
    ],
)
def test_bad_configs_name_field_and_allowed_range(data, overrides, needle):
    with pytest.raises(ConfigError) as exc:
        config_from_dict(data, overrides)
    assert needle in str(exc.value)


def test_override_types_are_yaml():
    c = config_from_dict({}, ["social.enabled=false", "social.threshold=0.75", "name=abc"])
    assert c.social.enabled is False and c.social.threshold == 0.75 and c.name == "abc"


def test_unreadable_and_malformed_yaml(tmp_path):
    with pytest.raises(ConfigError, match="cannot read configuration"):
        load_config(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("robots: [1, 2\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(bad)
    top = tmp_path / "list.yaml"
    top.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="top level must be a mapping"):
        load_config(top)


def test_yaml_round_trip():
    c = config_from_dict({"name": "x", "social": {"threshold": 0.3}})
    import yaml

    assert config_from_dict(yaml.safe_load(c.to_yaml())) == c
