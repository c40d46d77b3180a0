"""Gymnasium wrappers that put STL specs on any env, for any RL library.

* :class:`STLReward`: the env's reward replaced by an STL reward known at step time (a past-time
  spec's robustness, :class:`~stlreward.shaping.PastWindowRobustness`,
  :class:`~stlreward.shaping.EpisodeRobustness`).
* :class:`STLInfo`: the spec's robustness and satisfaction in ``info``, nothing else changed.

Vector-env versions of the same names are in :mod:`stlreward.wrappers.vector`. Built on
:mod:`stlreward.monitor` and :mod:`stlreward.shaping`; importing this imports Gymnasium.
"""

from stlreward.wrappers.stl_info import STLInfo
from stlreward.wrappers.stl_reward import STLReward

__all__ = ["STLInfo", "STLReward"]
