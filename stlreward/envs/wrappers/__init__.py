"""Wrappers of the quadrotor envs: the learning design's additions to the paper's task.

``stlreward/Quadrotor-v0`` is the paper's task as Table II reads. The quadrotor study's learning
design changes it in named pieces, each a Gymnasium wrapper (vector versions with the same
names in :mod:`stlreward.envs.wrappers.vector`):

* :class:`HoverCentredAction`: actions in a band about the hover speed;
* :class:`TerminateOutsideRegion`: the episode ends beyond a distance from the goal or a speed;
* :class:`TerminalReward`: a terminating step pays a fixed reward;
* :class:`GoalRelativeObservation`, :class:`RotorSpeedObservation`,
  :class:`HeadingVelocityObservation`, :class:`NearGoalErrorObservation`,
  :class:`ErrorIntegralObservation`: values appended to the observation, each named in
  ``observation_layout``.

The observation wrappers compute from the float64 ``state`` and ``goal`` of the env's
``info``, so that stacking them gives the same values, to the bit, whatever their number.

Example:
    >>> from gymnasium.wrappers import TimeLimit
    >>> from stlreward.envs import QuadrotorEnv
    >>> env = HoverCentredAction(QuadrotorEnv(terminate_on_collision=True), scale=0.15)
    >>> env = TerminateOutsideRegion(env, max_distance=2.5, max_speed=5.0)
    >>> env = GoalRelativeObservation(env, frame="heading")
    >>> env = TimeLimit(env, max_episode_steps=1000)
    >>> env.observation_space.shape
    (19,)
"""

from stlreward.envs.wrappers.episode_end import TerminalReward, TerminateOutsideRegion
from stlreward.envs.wrappers.stateful_observation import ErrorIntegralObservation
from stlreward.envs.wrappers.transform_action import HoverCentredAction, hover_centred_action
from stlreward.envs.wrappers.transform_observation import (
    GoalRelativeObservation,
    HeadingVelocityObservation,
    NearGoalErrorObservation,
    RotorSpeedObservation,
)

__all__ = [
    "ErrorIntegralObservation",
    "GoalRelativeObservation",
    "HeadingVelocityObservation",
    "HoverCentredAction",
    "NearGoalErrorObservation",
    "RotorSpeedObservation",
    "TerminalReward",
    "TerminateOutsideRegion",
    "hover_centred_action",
]
