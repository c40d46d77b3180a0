"""Experiment configs from TOML: defaults, overrides, and errors that name the key."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from stlreward.experiments.config import ConfigError, from_mapping, load_config, to_mapping
from stlreward.studies import cartpole, quadrotor
from stlreward.studies.cartpole import CartPoleConfig


def test_defaults_are_the_papers_values() -> None:
    config = load_config(CartPoleConfig)
    assert (
        config.learner.dqn.gamma,
        config.learner.dqn.learning_rate,
        config.learner.dqn.buffer_size,
    ) == (
        0.95,
        1e-3,
        2000,
    )
    assert config.learner.dqn.target_update == 15
    assert config.shaping.partial_length == 15
    assert config.shaping.semantics == "filtering"


def test_a_file_overrides_some_fields(tmp_path: Path) -> None:
    path = tmp_path / "c.toml"
    path.write_text(
        'seeds = 3\narms = ["vanilla", "bhnr"]\n[learner]\ngamma = 0.99\nnet_arch = [32]\n'
    )
    config = load_config(CartPoleConfig, path)
    assert config.seeds == 3
    assert config.arms == ("vanilla", "bhnr")
    assert config.learner.dqn.gamma == 0.99
    assert config.learner.dqn.net_arch == (32,)
    assert config.learner.dqn.learning_rate == 1e-3  # untouched


def test_round_trip_through_plain_values() -> None:
    config = CartPoleConfig(seeds=4)
    assert from_mapping(CartPoleConfig, to_mapping(config)) == config


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[learner]\nlerning_rate = 0.1\n", "unknown key 'lerning_rate'; known: batch_size"),
        ("seeds = 'ten'\n", "seeds must be int, received 'ten'"),
        ("learner = 3\n", "learner is a section"),
        ("arms = ['vanilla', 'magic']\n", "unknown arm 'magic'"),
        (
            "[learner]\ntarget_update_unit = 'weeks'\n",
            r"learner: target_update_unit must be one of \('steps', 'episodes'\), received 'weeks'",
        ),
        ("seeds = \n", "c.toml"),
    ],
)
def test_errors_name_the_problem(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "c.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message):
        load_config(CartPoleConfig, path)


def test_a_resolved_config_json_loads_back(tmp_path: Path) -> None:
    config = CartPoleConfig(seeds=3, steps=1234)
    path = tmp_path / "config.json"
    path.write_text(json.dumps(to_mapping(config)))
    assert load_config(CartPoleConfig, path) == config


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"learner": {"buffer_size": -5}}, "learner: buffer_size is a count, a size or a seed"),
        ({"learner": {"net_arch": [64, -3]}}, "net_arch is a count, .* received -3"),
        ({"learner": {"gamma": float("nan")}}, "gamma must be a finite number, received nan"),
        ({"learner": {"learning_rate": float("inf")}}, "must be a finite number, received inf"),
        ({"seeds": 2.5}, "seeds must be int, received 2.5"),
        ({"seeds": True}, "seeds must be int, received True"),
    ],
)
def test_negative_sizes_and_non_finite_numbers_are_refused(data, message) -> None:
    with pytest.raises(ConfigError, match=message):
        from_mapping(CartPoleConfig, data)


def test_a_file_that_is_not_utf8_is_a_config_error(tmp_path: Path) -> None:
    path = tmp_path / "c.toml"
    path.write_bytes(b"seeds = 3\n# \xff\xfe\n")
    with pytest.raises(ConfigError, match="c.toml"):
        load_config(CartPoleConfig, path)


CONFIGS = Path(__file__).parents[2] / "examples" / "configs"


@pytest.mark.parametrize("path", sorted(CONFIGS.rglob("*.toml")), ids=str)
def test_every_example_config_loads_as_its_case_studys_config(path: Path) -> None:
    """The configs behind the results pages stay loadable as the config classes change; each
    is named after its case study (``quadrotor_design.toml``, ``cartpole_semantics/agm.toml``)."""
    from stlreward.experiments import registry

    case = registry.get(path.relative_to(CONFIGS).parts[0].split("_")[0])
    config = load_config(case.config_class, path)
    assert config.seeds >= 1


def test_a_partial_shaping_section_keeps_the_studys_other_shaping_defaults() -> None:
    # both studies share one shaping type, each with its own defaults
    assert type(cartpole.paper_shaping()) is type(quadrotor.paper_shaping())
    cart = from_mapping(CartPoleConfig, {"shaping": {"partial_length": 5}})
    assert cart.shaping == dataclasses.replace(cartpole.paper_shaping(), partial_length=5)
    assert (cart.shaping.semantics, cart.shaping.terminal_reward) == ("filtering", "worst")
    quad = from_mapping(quadrotor.QuadrotorConfig, {"shaping": {"past_window": 50}})
    assert quad.shaping == dataclasses.replace(quadrotor.paper_shaping(), past_window=50)
    assert (quad.shaping.spec, quad.shaping.terminal_reward) == (quadrotor.SPEC, -1210.0)
    assert to_mapping(quad)["shaping"]["partial_length"] == 100
