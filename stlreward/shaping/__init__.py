"""Shaping: rewards for learners from STL specs (partial signals, BHNR, delivery to learners).

Depends on :mod:`stlreward.semantics` and :mod:`stlreward.logic`; imports no RL library.
"""

from stlreward.shaping.bhnr import BHNR

__all__ = ["BHNR"]
