"""Termination: what the step that ends an episode (not a time limit) is rewarded.

Negative rewards and early termination do not mix: where per-step rewards are mostly negative
(classical robustness), an episode that can end early makes ending early attractive, and an
agent learns to fall (docs/design.md, "Termination and evaluation"). Every shaper therefore states
what the *terminating* step earns, through its ``terminal_reward`` option:

* ``"worst"`` (the default of :class:`~stlreward.shaping.BHNR` and
  :class:`~stlreward.shaping.PastWindowRobustness`): the algebra's ⊥, for algebras valued in
  [⊥, ⊤] with ⊥ ≥ 0, such as filtering (⊥ = 0, rewards in [0, 1]). Every reward the episode
  could still have earned is ≥ ⊥, so ending it is never better than the worst continuation,
  whatever the horizon and discount. Under classical or smooth semantics ⊥ = −∞, and "worst"
  is refused when rewards are delivered: give a number instead (e.g. the worst per-step reward
  you expect times the horizon, or its discounted sum ``r_min / (1 - gamma)``).
* a number: the terminating step's reward is that number.
* ``None``: the terminating step keeps the shaper's own reward (the default of
  :class:`~stlreward.shaping.EnvReward` and :class:`~stlreward.shaping.EpisodeRobustness`,
  whose rewards already say how the episode ended).

Only termination is treated: a truncated step (time limit) keeps its reward, and learners
keep bootstrapping it. The terminating step still contributes its sample to its partial signal,
so the other steps of its slice see the failure.
"""

from __future__ import annotations

import math
import numbers
from typing import Literal

from stlreward.errors import SemanticsError, ShapingError
from stlreward.semantics import Algebra

__all__ = ["TerminalReward", "check_terminal_reward", "resolve_terminal_reward"]

TerminalReward = float | Literal["worst"] | None
"""A ``terminal_reward`` option: ``"worst"``, a finite number, or ``None`` (keep the reward)."""


def check_terminal_reward(option: object) -> TerminalReward:
    """Validate a ``terminal_reward`` option (numbers become floats).

    Raises:
        ShapingError: neither ``"worst"``, ``None`` nor a finite number.
    """
    if option is None or option == "worst":
        return option
    if (
        isinstance(option, bool)
        or not isinstance(option, numbers.Real)
        or not math.isfinite(option)
    ):
        raise ShapingError(
            f"terminal_reward must be 'worst', a finite number or None, received {option!r}"
        )
    return float(option)


def resolve_terminal_reward(
    option: TerminalReward, algebra: Algebra | None, owner: str
) -> float | None:
    """The reward of a terminating step under ``option`` (None: keep the shaper's reward).

    Args:
        option: a checked ``terminal_reward`` option.
        algebra: the semantics of the shaper's rewards (None if they are not robustness values).
        owner: the shaper, named in the error.

    Raises:
        SemanticsError: ``"worst"`` for rewards without a finite, non-negative lower bound.
    """
    if option != "worst":
        return option
    if algebra is None or not (math.isfinite(algebra.bottom) and algebra.bottom >= 0):
        bottom = "unknown" if algebra is None else f"{algebra.bottom:g}"
        semantics = "its rewards" if algebra is None else f"{algebra.name} semantics"
        raise SemanticsError(
            f"{owner}: terminal_reward='worst' needs rewards bounded below by ⊥ >= 0 (filtering: "
            f"0); {semantics} has ⊥ = {bottom}. Give terminal_reward=<number> (no better than "
            "the worst return of continuing) or None (keep the reward; ending early may then pay)"
        )
    return float(algebra.bottom)
