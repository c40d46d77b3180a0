"""Vector versions of :mod:`stlreward.envs.wrappers`, with the same names.

Each steps all sub-envs with one set of NumPy calls, as
:class:`~stlreward.envs.QuadrotorVectorEnv` does, and supports its ``NEXT_STEP`` and
``SAME_STEP`` autoreset modes.
"""

from stlreward.envs.wrappers.vector.episode_end import TerminalReward, TerminateOutsideRegion
from stlreward.envs.wrappers.vector.stateful_observation import ErrorIntegralObservation
from stlreward.envs.wrappers.vector.transform_action import HoverCentredAction
from stlreward.envs.wrappers.vector.transform_observation import (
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
]
