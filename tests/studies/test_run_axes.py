"""Both case studies' run axes are the framework's one declaration (RunAxes), at the defaults
their published configs and finished runs were made with."""

from __future__ import annotations

import pytest

from stlreward.experiments.arms import run_params
from stlreward.experiments.config import RunAxes, from_mapping, to_mapping
from stlreward.studies.cartpole import CartPoleConfig
from stlreward.studies.cartpole.config import ARMS as CARTPOLE_ARMS
from stlreward.studies.quadrotor import QuadrotorConfig

AXES = ["arms", "seeds", "first_seed", "steps", "workers"]


@pytest.mark.parametrize(
    ("config_class", "arms", "steps"),
    [(CartPoleConfig, CARTPOLE_ARMS, 50_000), (QuadrotorConfig, ("vanilla", "bhnr"), 1_000_000)],
)
def test_a_study_config_is_run_axes_with_its_own_arms_and_steps(
    config_class: type[RunAxes], arms: tuple[str, ...], steps: int
) -> None:
    config = config_class()
    assert isinstance(config, RunAxes)
    assert (config.arms, config.seeds, config.first_seed, config.steps, config.workers) == (
        arms,
        10,
        0,
        steps,
        2,
    )
    assert list(to_mapping(config))[: len(AXES)] == AXES


def test_the_run_axes_are_settings_of_the_file_and_left_out_of_a_runs_params() -> None:
    config = from_mapping(CartPoleConfig, {"seeds": 3, "first_seed": 7, "workers": 1})
    assert (config.seeds, config.first_seed, config.workers) == (3, 7, 1)
    params = run_params(config)
    assert "steps" in params
    assert not {"arms", "seeds", "first_seed", "workers"} & set(params)
