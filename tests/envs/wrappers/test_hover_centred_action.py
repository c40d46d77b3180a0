"""HoverCentredAction: actions in a band about the hover speed."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.wrappers import TimeLimit
from hypothesis import given, settings
from hypothesis import strategies as st

from stlreward.envs import CRAZYFLIE_2, QuadrotorEnv
from stlreward.envs.wrappers import HoverCentredAction, hover_centred_action
from stlreward.envs.wrappers.transform_action import hover_rotor_speeds
from stlreward.errors import EnvError

from .utils import HOVER, SEED


@pytest.mark.parametrize(
    ("action", "speed"), [(0.0, HOVER), (1.0, 1.3 * HOVER), (-1.0, 0.7 * HOVER)]
)
def test_actions_map_to_a_band_about_hover(action: float, speed: float) -> None:
    env = HoverCentredAction(QuadrotorEnv(), scale=0.3)
    env.reset(seed=SEED)
    for _ in range(60):  # 5 motor time constants: within e^-5 of the command
        *_, info = env.step(np.full(4, action, dtype=np.float32))
    tolerance = 0.01 * abs(speed - HOVER) / HOVER + 1e-6
    np.testing.assert_allclose(info["rotor_speed"], speed, rtol=tolerance)


def test_out_of_band_actions_are_clipped() -> None:
    env = HoverCentredAction(QuadrotorEnv(), scale=0.3)
    env.reset(seed=SEED)
    for _ in range(60):
        *_, info = env.step(np.full(4, 5.0, dtype=np.float32))
    assert (info["rotor_speed"] < 1.3 * HOVER + 1e-6).all()


@settings(max_examples=25, deadline=None)
@given(speed=st.floats(0.7 * HOVER, 1.3 * HOVER), scale=st.floats(0.3, 0.45))
def test_hover_centred_action_inverts_the_mapping(speed: float, scale: float) -> None:
    action = hover_centred_action(np.array(speed), scale)
    np.testing.assert_allclose(hover_rotor_speeds(action, scale, CRAZYFLIE_2), speed, rtol=1e-9)


def test_check_env_passes_under_a_time_limit() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # the checker recommends the raw env; here the wrapped one is what is checked
        warnings.filterwarnings("ignore", message=".*different from the unwrapped")
        check_env(TimeLimit(HoverCentredAction(QuadrotorEnv(), 0.15), 1000), skip_render_check=True)


def test_it_wraps_the_quadrotor_env_itself() -> None:
    with pytest.raises(EnvError, match="wraps a QuadrotorEnv itself"):
        HoverCentredAction(TimeLimit(QuadrotorEnv(), 10), 0.15)


@pytest.mark.parametrize("scale", [0.0, 1.5, float("nan"), True])
def test_scales_outside_the_unit_interval_are_errors(scale: float) -> None:
    with pytest.raises(EnvError, match="scale must be in"):
        HoverCentredAction(QuadrotorEnv(), scale)
