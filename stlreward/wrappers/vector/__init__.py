"""Vector-env versions of :mod:`stlreward.wrappers`, under the same names (as Gymnasium keeps
``gymnasium.wrappers.vector``): :class:`STLReward` and :class:`STLInfo`."""

from stlreward.wrappers.vector.stl_info import STLInfo
from stlreward.wrappers.vector.stl_reward import STLReward

__all__ = ["STLInfo", "STLReward"]
