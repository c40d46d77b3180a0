"""The shared base of the shapers that hold a compiled plan of a spec.

:class:`SpecShaper` is the one constructor path of BHNR and the spec-based baselines (parse,
scale, check the options, compile), so they accept and refuse the same options alike. Plans hold
closures, which the standard pickle refuses; SB3 pickles replay buffers (and so their shapers) in
``save_replay_buffer``. A shaper pickles as its other attributes plus the plan's formula, algebra
and sampling period, and compiles the plan again when loaded.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from stlreward.errors import ShapingError
from stlreward.logic import Formula, parse
from stlreward.semantics import Algebra, Plan, compile_formula
from stlreward.shaping.scales import scale_predicates
from stlreward.shaping.termination import (
    TerminalReward,
    check_terminal_reward,
    resolve_terminal_reward,
)

__all__ = ["SpecShaper"]


class SpecShaper:
    """A shaper that evaluates a compiled plan of an STL spec (base of BHNR and the baselines).

    Subclasses choose the formula to compile with :meth:`planned` (the whole spec by default)
    and add the rest of the :class:`~stlreward.shaping.Shaper` protocol (``labeller`` and
    ``needs_env_rewards``).

    Args:
        spec: the specification (text or Formula).
        semantics: ``"classical"``, ``"filtering"``, ``"smooth"`` or an
            :class:`~stlreward.Algebra`.
        dt: sampling period of the signals, in the spec's time units.
        nonfinite_reward: substituted where the plan yields ±∞ (rewards stay finite).
        terminal_reward: the reward of a terminating step (:mod:`stlreward.shaping.termination`).
        scales: signal name to a positive scale (:func:`~stlreward.shaping.scale_predicates`).

    Raises:
        FormulaError: the spec does not suit the shaper (:meth:`planned`), or a scale is invalid.
        ShapingError: ``nonfinite_reward`` is not finite, or ``terminal_reward`` is not
            "worst", a finite number or None.

    Example:
        >>> import numpy as np
        >>> shaper = SpecShaper("G(x > 0)", "classical", nonfinite_reward=-1.0)
        >>> shaper.signals, shaper.finite(np.array([2.0, -np.inf])).tolist()
        (('x',), [2.0, -1.0])
    """

    def __init__(
        self,
        spec: str | Formula,
        semantics: str | Algebra = "filtering",
        dt: float = 1.0,
        *,
        nonfinite_reward: float = 0.0,
        terminal_reward: TerminalReward = None,
        scales: Mapping[str, float] | None = None,
    ) -> None:
        formula = parse(spec) if isinstance(spec, str) else spec
        if scales:
            formula = scale_predicates(formula, scales)
        planned = self.planned(formula)
        if not math.isfinite(nonfinite_reward):
            raise ShapingError(f"nonfinite_reward must be finite, received {nonfinite_reward}")
        self.spec: Formula = formula
        self.nonfinite_reward = float(nonfinite_reward)
        self.terminal_reward: TerminalReward = check_terminal_reward(terminal_reward)
        self.scales: dict[str, float] = dict(scales or {})
        self.plan: Plan = compile_formula(planned, semantics, dt)

    def planned(self, spec: Formula) -> Formula:
        """The formula to compile from ``spec`` (the spec itself; BHNR takes its inner φ).

        Raises:
            FormulaError: ``spec`` does not suit the shaper.
        """
        return spec

    @property
    def signals(self) -> tuple[str, ...]:
        """The signal names the spec reads."""
        return self.plan.signals

    @property
    def vector_signals(self) -> frozenset[str]:
        """The signals the spec reads as vectors (through ``norm()`` or ``v[i]``)."""
        return self.plan.vectors

    def finite(self, values: NDArray[np.float64]) -> NDArray[np.float64]:
        """``values`` with every ±∞ replaced by :attr:`nonfinite_reward`."""
        if np.isfinite(values).all():
            return values
        return np.where(np.isfinite(values), values, self.nonfinite_reward)

    def resolve_terminal_reward(self) -> float | None:
        """The reward of a terminating step (None: the shaper's own reward).

        Raises:
            SemanticsError: ``terminal_reward="worst"`` under semantics unbounded below.
        """
        return resolve_terminal_reward(self.terminal_reward, self.plan.algebra, repr(self))

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        plan: Plan = state.pop("plan")
        state["_plan_args"] = (plan.formula, plan.algebra, plan.dt)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        state = dict(state)
        formula, algebra, dt = state.pop("_plan_args")
        self.__dict__.update(state)
        self.plan = compile_formula(formula, algebra, dt)

    def __repr__(self) -> str:
        return f"{type(self).__name__}('{self.spec}', semantics={self.plan.algebra.name})"
