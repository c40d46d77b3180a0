"""Shaping: rewards for learners from STL specs (partial signals, BHNR, delivery to learners).

* :class:`Shaper`: what delivery needs of a shaper (BHNR, a baseline or a user's own class;
  :mod:`~stlreward.shaping.protocol`), with :class:`SpecShaper`, the shared base of the
  spec-based shapers, and :func:`slice_labeller` for rewards of whole partial signals.
* :class:`BHNR`: the paper's reward vector of a partial signal (and its sliding variant).
* :class:`SignalMap`: signal names to observation indices, slices or functions.
* :class:`PartialSignalRecorder`: algorithm-agnostic delivery, one partial signal per
  sub-environment, each step handed back once its reward is known; :class:`RecorderGroup`,
  several side by side (one reward per block of sub-environments) used as one.
* Baselines on the same interface: :class:`EnvReward`, :class:`EpisodeRobustness` (TLTL),
  :class:`PastWindowRobustness`.
* :class:`RewardStatistics`: the rewards delivered and the episodes' classical robustness
  and binding conjuncts, over a window of training (the recorder's ``statistics=``).
* :func:`scale_predicates` (the ``scales=`` option) and :mod:`~stlreward.shaping.termination`
  (the ``terminal_reward=`` option).

Depends on :mod:`stlreward.semantics` and :mod:`stlreward.logic`; imports no RL library.
"""

from stlreward.shaping._compiled import SpecShaper
from stlreward.shaping.baselines import (
    CausalShaper,
    EnvReward,
    EpisodeRobustness,
    PastWindowRobustness,
)
from stlreward.shaping.bhnr import BHNR
from stlreward.shaping.delivery import Delivery, ShapedStep
from stlreward.shaping.group import RecorderGroup
from stlreward.shaping.labellers import slice_labeller
from stlreward.shaping.protocol import Labeller, Shaper
from stlreward.shaping.recorder import PartialSignalRecorder
from stlreward.shaping.scales import scale_predicates
from stlreward.shaping.signals import SignalMap, SignalSource
from stlreward.shaping.statistics import RewardStatistics

__all__ = [
    "BHNR",
    "CausalShaper",
    "Delivery",
    "EnvReward",
    "EpisodeRobustness",
    "Labeller",
    "PartialSignalRecorder",
    "PastWindowRobustness",
    "RecorderGroup",
    "RewardStatistics",
    "ShapedStep",
    "Shaper",
    "SignalMap",
    "SignalSource",
    "SpecShaper",
    "scale_predicates",
    "slice_labeller",
]
