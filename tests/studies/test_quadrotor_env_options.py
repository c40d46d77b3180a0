"""The quadrotor's [env] section is the options of the env it builds: the paper env's own and
the learning design's wrappers, checked once, where the section is made."""

from __future__ import annotations

import pytest
from gymnasium.vector import AutoresetMode

from stlreward.envs import QuadrotorVectorEnv
from stlreward.envs.quadrotor_v0 import DEFAULT_MAX_EPISODE_STEPS
from stlreward.envs.wrappers import vector as wrappers
from stlreward.experiments.config import ConfigError, from_mapping
from stlreward.studies.quadrotor import EnvConfig, learning_design, vector_env


def test_the_paper_options_make_the_paper_env_with_5_s_episodes() -> None:
    env = EnvConfig().make(3, 0.95)
    assert isinstance(env, QuadrotorVectorEnv)
    assert env.num_envs == 3
    assert env.max_episode_steps == DEFAULT_MAX_EPISODE_STEPS
    assert env.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP


def test_the_env_keeps_its_own_option_under_the_wrappers() -> None:
    env = learning_design().env.make(2, 0.995)
    inner = env
    while not isinstance(inner, QuadrotorVectorEnv):
        inner = inner.env  # type: ignore[attr-defined]
    assert inner.max_episode_steps == DEFAULT_MAX_EPISODE_STEPS
    assert isinstance(env, wrappers.ErrorIntegralObservation)


def test_the_layout_is_that_of_the_env_it_makes() -> None:
    options = learning_design().env
    env, layout = options.make(1, 0.5), options.observation_layout()
    assert dict(layout) == dict(env.observation_layout)  # type: ignore[attr-defined]
    assert env.single_observation_space.shape == (layout["error_integral"].stop,)


def test_vector_env_is_make() -> None:
    options = learning_design().env
    made, built = options.make(2, 0.995), vector_env(2, options, 0.995)
    assert type(made) is type(built)
    assert made.observation_layout == built.observation_layout  # type: ignore[attr-defined]


@pytest.mark.parametrize(
    ("env", "message"),
    [
        ({"heading_frame": True}, "env.heading_frame needs env.extended_observation"),
        ({"action_scale": 2.0}, "env: "),
        ({"max_distance": 0.0}, "env: "),
        ({"near_goal_error": -0.1}, "env: "),
    ],
)
def test_options_the_env_or_a_wrapper_refuses_are_config_errors(
    env: dict[str, object], message: str
) -> None:
    with pytest.raises(ConfigError, match=message):
        from_mapping(EnvConfig, env)
