"""Shaping: rewards for learners from STL specs (partial signals, BHNR, delivery to learners).

* :class:`BHNR`: the paper's reward vector of a partial signal (and its sliding variant).
* :class:`SignalMap`: signal names to observation indices, slices or functions.
* :class:`PartialSignalRecorder`: algorithm-agnostic delivery, one partial signal per
  sub-environment, each step handed back once its reward is known.
* Baselines on the same interface: :class:`EnvReward`, :class:`EpisodeRobustness` (TLTL),
  :class:`PastWindowRobustness`.
* :class:`RewardStatistics`: the rewards delivered and the episodes' classical robustness
  and binding conjuncts, over a window of training (the recorder's ``statistics=``).
* :func:`scale_predicates` (the ``scales=`` option) and :mod:`~stlreward.shaping.termination`
  (the ``terminal_reward=`` option).

Depends on :mod:`stlreward.semantics` and :mod:`stlreward.logic`; imports no RL library.
"""

from stlreward.shaping.baselines import (
    CausalShaper,
    EnvReward,
    EpisodeRobustness,
    PastWindowRobustness,
)
from stlreward.shaping.bhnr import BHNR
from stlreward.shaping.recorder import Delivery, PartialSignalRecorder, ShapedStep
from stlreward.shaping.scales import scale_predicates
from stlreward.shaping.signals import SignalMap, SignalSource
from stlreward.shaping.statistics import RewardStatistics

__all__ = [
    "BHNR",
    "CausalShaper",
    "Delivery",
    "EnvReward",
    "EpisodeRobustness",
    "PartialSignalRecorder",
    "PastWindowRobustness",
    "RewardStatistics",
    "ShapedStep",
    "SignalMap",
    "SignalSource",
    "scale_predicates",
]
