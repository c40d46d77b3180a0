"""The quadrotor study's env: the paper's ``stlreward/Quadrotor-v0`` under the learning
design's wrappers, as the ``[env]`` section (:class:`EnvConfig`) chooses them."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

from gymnasium.vector import AutoresetMode

from stlreward.envs.quadrotor_v0 import (
    DEFAULT_MAX_EPISODE_STEPS,
    QuadrotorVectorEnv,
    worst_step_reward,
)
from stlreward.envs.wrappers import vector as wrappers
from stlreward.errors import EnvError
from stlreward.experiments.config import ConfigError, Retired
from stlreward.learners.ppo import BatchEnv

__all__ = ["EnvConfig"]


@dataclass(frozen=True)
class EnvConfig:
    """The options of the study's env, the same for every arm: the paper env's own
    (``terminate_on_collision``), and which of the learning design's wrappers
    (:mod:`stlreward.envs.wrappers.vector`) wrap it, with their arguments. :meth:`make` builds
    the env; the options' checks are the env's and the wrappers' own, made once here when the
    section is, and the one the options make together (``heading_frame``)."""

    terminate_on_collision: bool = False
    """end an episode on ground contact; off, so crashing is never a way out of bad rewards"""
    action_scale: float | None = None
    """None: actions span the rotor speed range (Table II's literal reading); s: rotor speed
    ω_hover (1 + s a), a band around hover"""
    max_distance: float | None = None
    """end an episode farther than this from the goal [m] (None: never)"""
    max_speed: float | None = None
    """end an episode faster than this [m/s] (None: never)"""
    extended_observation: bool = False
    """append the goal relative to the position and the rotor speeds to the 16 values"""
    near_goal_error: float | None = None
    """a radius r [m]: append (goal − position) / r, each axis clipped to [-1, 1]: the last r
    of the approach over the whole input range of the policy (None: not)"""
    error_integral: float | None = None
    """a radius r [m]: append ∫ (goal − position) dt over the steps within r of the goal,
    each axis clipped to ± r · 1 s (None: not); ``learner.normalize_observations`` divides
    them by that clip (:meth:`QuadrotorConfig.fixed_scales`)"""
    heading_frame: bool = False
    """the appended goal-relative values (goal − position, the near-goal error, the error
    integral) in the heading frame (the world frame turned about z by the yaw), and the
    velocity in that frame appended after the rotor speeds; the paper's 16 stay as they are"""

    RETIRED: ClassVar[dict[str, Retired]] = {
        "curriculum_steps": Retired(0, "ran a goal curriculum over that many training steps"),
        "curriculum_start": Retired(0.1, "set the goal curriculum's first fraction"),
        "near_goal_share": Retired(0.0, "started that share of training episodes by the goal"),
        "near_goal_scale": Retired(0.05, "set how near the goal those episodes started"),
    }
    """Deleted settings (a goal curriculum, near-goal training episodes) at the values that
    switched them off, as the published resolved configs hold them."""

    def __post_init__(self) -> None:
        if self.heading_frame and not self.extended_observation:
            raise ConfigError("env.heading_frame needs env.extended_observation = true")
        try:  # the env's and the wrappers' own checks (a scale in (0, 1], positive bounds ...)
            self.make(1, 0.5)
        except EnvError as error:
            raise ConfigError(f"env: {error}") from None

    def make(self, num_envs: int, gamma: float) -> BatchEnv:
        """The batched env of ``num_envs`` sub-envs with these options: the paper's env with
        its 1000-step (5-s) episodes, autoreset in an episode's last step, under
        :meth:`wrap`'s wrappers (``gamma``: the learner's discount, which sets the terminal
        reward).

        Raises:
            EnvError: for an option the env or a wrapper refuses.
        """
        quadrotors = QuadrotorVectorEnv(
            num_envs,
            max_episode_steps=DEFAULT_MAX_EPISODE_STEPS,
            terminate_on_collision=self.terminate_on_collision,
            autoreset_mode=AutoresetMode.SAME_STEP,
        )
        return self.wrap(quadrotors, gamma)

    def wrap(self, envs: QuadrotorVectorEnv, gamma: float) -> BatchEnv:
        """``envs`` under the wrappers this section asks for, in the order that gives the
        published runs' observation layout. With both bounds set, a terminating step pays the
        worst reward (6) inside them discounted over all later steps, so that for the vanilla
        arm no episode end is ever better than staying.

        Raises:
            EnvError: for a setting a wrapper refuses.
        """
        frame = "heading" if self.heading_frame else "world"
        wrapped: Any = envs
        if self.action_scale is not None:
            wrapped = wrappers.HoverCentredAction(envs, self.action_scale)
        if self.max_distance is not None or self.max_speed is not None:
            wrapped = wrappers.TerminateOutsideRegion(wrapped, self.max_distance, self.max_speed)
        if self.max_distance is not None and self.max_speed is not None:
            worst = worst_step_reward(self.max_distance, self.max_speed) / (1.0 - gamma)
            wrapped = wrappers.TerminalReward(wrapped, worst)
        if self.extended_observation:
            wrapped = wrappers.GoalRelativeObservation(wrapped, frame)
            wrapped = wrappers.RotorSpeedObservation(wrapped)
        if self.heading_frame:
            wrapped = wrappers.HeadingVelocityObservation(wrapped)
        if self.near_goal_error is not None:
            wrapped = wrappers.NearGoalErrorObservation(wrapped, self.near_goal_error, frame)
        if self.error_integral is not None:
            wrapped = wrappers.ErrorIntegralObservation(wrapped, self.error_integral, frame)
        result: BatchEnv = wrapped
        return result

    def observation_layout(self) -> Mapping[str, slice]:
        """The slices of the wrapped env's observation, by name."""
        layout: Mapping[str, slice] = self.make(1, 0.5).observation_layout  # type: ignore[attr-defined]
        return layout
