"""Bad arguments of the quadrotor envs and their wrappers: an EnvError at construction that names
the argument and shows the value received, never a NumPy or attribute error later."""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Callable
from types import ModuleType
from typing import Any

import gymnasium
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode
from hypothesis import given, settings
from hypothesis import strategies as st

from stlreward.envs import CRAZYFLIE_2, QuadrotorEnv, QuadrotorParams, QuadrotorVectorEnv
from stlreward.envs import wrappers as single
from stlreward.envs.wrappers import vector
from stlreward.errors import EnvError

NOT_A_NUMBER = st.one_of(
    st.text(max_size=4),
    st.booleans(),
    st.just(np.bool_(True)),
    st.complex_numbers(max_magnitude=10.0),
    st.lists(st.floats(allow_nan=False), min_size=1, max_size=2),
    st.dictionaries(st.text(max_size=2), st.integers(), max_size=1),
)
"""Values that are not a real number, ``None`` aside (a bound's way of saying none)."""
NOT_FINITE = st.sampled_from([math.nan, math.inf, -math.inf, np.float32("nan")])
NOT_POSITIVE = st.one_of(
    NOT_A_NUMBER,
    st.none(),
    NOT_FINITE,
    st.floats(max_value=0.0, allow_nan=False),
    st.integers(max_value=0),
)
"""Anything where a positive finite number is due."""


def raises_naming(name: str, value: Any) -> Any:
    """``pytest.raises`` for an EnvError whose message names ``name`` and shows ``value``."""
    return pytest.raises(EnvError, match=rf"{re.escape(name)} must .*got {re.escape(repr(value))}")


def quadrotors(module: ModuleType) -> Any:
    """A fresh env for ``module``'s wrappers: the single env, or a batch of 2."""
    if module is single:
        return QuadrotorEnv()
    return QuadrotorVectorEnv(2, autoreset_mode=AutoresetMode.SAME_STEP)


WRAPPERS = pytest.mark.parametrize("module", [single, vector], ids=["single", "vector"])

# ---------------------------------------------------------------------------------------------
# The env


@settings(max_examples=60, deadline=None)
@given(
    corner=st.one_of(
        NOT_A_NUMBER,
        st.none(),
        st.lists(st.floats(-1.0, 1.0), max_size=5).filter(lambda values: len(values) != 3),
        st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.one_of(NOT_A_NUMBER, NOT_FINITE)),
        st.just([[0.0], [0.0], [0.0]]),
        st.just({0.0, 1.0, 2.0}),  # three numbers, but in no order
        st.just(["0", "0", "1"]),  # strings NumPy would read as numbers
    ),
    which=st.sampled_from(["goal_low", "goal_high"]),
    make=st.sampled_from([QuadrotorEnv, lambda **kwargs: QuadrotorVectorEnv(2, **kwargs)]),
)
def test_a_goal_corner_that_is_not_three_finite_numbers_is_refused(
    corner: Any, which: str, make: Callable[..., Any]
) -> None:
    with raises_naming(which, corner):
        make(**{which: corner})


def test_numpy_arrays_are_goal_corners() -> None:
    env = QuadrotorEnv(goal_low=np.full(3, 2.0), goal_high=np.array([2.0, 2.0, 2.0], np.float32))
    obs, _ = env.reset(seed=0)
    np.testing.assert_array_equal(obs[12:15], 2.0)


@settings(max_examples=30, deadline=None)
@given(
    params=st.one_of(
        NOT_A_NUMBER, st.none(), st.integers(), st.just(dataclasses.asdict(CRAZYFLIE_2))
    )
)
@pytest.mark.parametrize("make", [QuadrotorEnv, lambda **kwargs: QuadrotorVectorEnv(2, **kwargs)])
def test_params_that_are_not_an_airframe_are_refused(make: Callable[..., Any], params: Any) -> None:
    with pytest.raises(
        EnvError, match=rf"params must be a QuadrotorParams.*got {re.escape(repr(params))}"
    ):
        make(params=params)


@settings(max_examples=30, deadline=None)
@given(value=NOT_POSITIVE, field=st.sampled_from(["mass", "arm_length", "gravity"]))
def test_an_airframe_parameter_that_is_not_a_positive_number_is_refused(
    value: Any, field: str
) -> None:
    with raises_naming(field, value):
        dataclasses.replace(CRAZYFLIE_2, **{field: value})


@pytest.mark.parametrize(
    ("inertia", "message"),
    [
        ("abc", "inertia must have 3 entries"),
        (1e-5, "inertia must have 3 entries"),
        ((1e-5, "x", 1e-5), r"inertia\[1\] must be a positive finite number, got 'x'"),
        ((1e-5, 1e-5, -1e-5), r"inertia\[2\] must be a positive finite number, got -1e-05"),
    ],
)
def test_an_inertia_that_is_not_three_positive_numbers_is_refused(
    inertia: Any, message: str
) -> None:
    with pytest.raises(EnvError, match=message):
        dataclasses.replace(CRAZYFLIE_2, inertia=inertia)


@settings(max_examples=30, deadline=None)
@given(value=st.one_of(st.text(max_size=4), st.integers(), st.none(), st.floats()))
@pytest.mark.parametrize("make", [QuadrotorEnv, lambda **kwargs: QuadrotorVectorEnv(2, **kwargs)])
def test_terminate_on_collision_must_be_a_bool(make: Callable[..., Any], value: Any) -> None:
    with raises_naming("terminate_on_collision", value):
        make(terminate_on_collision=value)


@settings(max_examples=30, deadline=None)
@given(
    value=st.one_of(NOT_A_NUMBER, NOT_FINITE, st.integers(max_value=0), st.just(2.0)),
    name=st.sampled_from(["num_envs", "max_episode_steps"]),
)
def test_counts_that_are_not_positive_integers_are_refused(value: Any, name: str) -> None:
    with raises_naming(name, value):
        QuadrotorVectorEnv(**{name: value})


def test_numpy_numbers_are_numbers() -> None:
    envs = QuadrotorVectorEnv(np.int64(3), max_episode_steps=np.int32(5))
    envs = vector.HoverCentredAction(envs, np.float32(0.25))
    envs = vector.TerminateOutsideRegion(envs, np.float64(2.5), np.int64(5))
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (3, 16)
    assert envs.max_distance == 2.5
    assert envs.max_speed == 5.0
    assert envs.env.scale == pytest.approx(0.25)  # type: ignore[attr-defined]
    airframe = QuadrotorParams(**{**dataclasses.asdict(CRAZYFLIE_2), "mass": np.float32(0.03)})
    assert airframe.mass == pytest.approx(0.03)


# ---------------------------------------------------------------------------------------------
# The wrappers


@WRAPPERS
@settings(max_examples=40, deadline=None)
@given(scale=st.one_of(NOT_POSITIVE, st.floats(min_value=1.0, exclude_min=True)))
def test_an_action_scale_outside_the_unit_interval_is_refused(
    module: ModuleType, scale: Any
) -> None:
    with raises_naming("HoverCentredAction: scale", scale):
        module.HoverCentredAction(quadrotors(module), scale)


@WRAPPERS
@settings(max_examples=40, deadline=None)
@given(
    bound=st.one_of(NOT_A_NUMBER, NOT_FINITE, st.floats(max_value=0.0, allow_nan=False)),
    name=st.sampled_from(["max_distance", "max_speed"]),
)
def test_a_region_bound_that_is_not_a_positive_number_is_refused(
    module: ModuleType, bound: Any, name: str
) -> None:
    other = "max_speed" if name == "max_distance" else "max_distance"
    with raises_naming(f"TerminateOutsideRegion: {name}", bound):
        module.TerminateOutsideRegion(quadrotors(module), **{name: bound, other: 1.0})


@WRAPPERS
@settings(max_examples=30, deadline=None)
@given(reward=st.one_of(NOT_A_NUMBER, st.none(), NOT_FINITE))
def test_a_terminal_reward_that_is_not_a_finite_number_is_refused(
    module: ModuleType, reward: Any
) -> None:
    with raises_naming("TerminalReward: reward", reward):
        module.TerminalReward(quadrotors(module), reward)


@WRAPPERS
@settings(max_examples=40, deadline=None)
@given(
    radius=NOT_POSITIVE,
    wrapper=st.sampled_from(["NearGoalErrorObservation", "ErrorIntegralObservation"]),
)
def test_a_radius_that_is_not_a_positive_number_is_refused(
    module: ModuleType, radius: Any, wrapper: str
) -> None:
    with raises_naming(f"{wrapper}: radius", radius):
        getattr(module, wrapper)(quadrotors(module), radius)


@WRAPPERS
@settings(max_examples=30, deadline=None)
@given(
    frame=st.one_of(NOT_A_NUMBER, st.none(), st.just("body")),
    wrapper=st.sampled_from(
        ["GoalRelativeObservation", "NearGoalErrorObservation", "ErrorIntegralObservation"]
    ),
)
def test_a_frame_other_than_world_or_heading_is_refused(
    module: ModuleType, frame: Any, wrapper: str
) -> None:
    arguments = (frame,) if wrapper == "GoalRelativeObservation" else (0.1, frame)
    with raises_naming(f"{wrapper}: frame", frame):
        getattr(module, wrapper)(quadrotors(module), *arguments)


@WRAPPERS
@pytest.mark.parametrize(
    "wrap",
    [
        lambda module, env: module.RotorSpeedObservation(env),
        lambda module, env: module.TerminateOutsideRegion(env, max_distance=2.5),
    ],
    ids=["RotorSpeedObservation", "TerminateOutsideRegion"],
)
def test_wrappers_that_read_the_quadrotor_refuse_another_env(
    module: ModuleType, wrap: Callable[[ModuleType, Any], Any]
) -> None:
    if module is single:
        env: Any = gymnasium.make("CartPole-v1")
    else:
        env = gymnasium.make_vec("CartPole-v1", num_envs=2, vectorization_mode="sync")
    with pytest.raises(EnvError, match="needs a QuadrotorEnv or QuadrotorVectorEnv underneath"):
        wrap(module, env)
