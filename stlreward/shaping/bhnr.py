"""Bounded horizon nominal robustness (BHNR): one reward per step of a partial signal.

The paper's Definition 5 and equation (3): for a spec ``G φ`` or ``F φ`` (an unbounded outer
operator) and a partial signal ``x[i : j]``, step t gets the reward ``ρ(φ, x[t : j], t)`` — the
robustness of the inner formula φ at t, looking only at the samples from t to the end of the
partial signal. Because every operator of φ looks forward, that is the value at t of φ
evaluated on ``x[i : j]`` as a whole, so a whole partial signal costs one evaluation.

Example:
    >>> import numpy as np, stlreward as sr
    >>> shaper = sr.BHNR("G(F(abs(x_dot) < 0.01) & abs(theta) < 2 deg & abs(x) < 0.5)",
    ...                  semantics="filtering", dt=0.02)
    >>> partial = {"x": np.zeros(4), "x_dot": np.array([0.1, 0.0, 0.1, 0.1]),
    ...            "theta": np.zeros(4)}
    >>> [round(float(r), 3) for r in shaper.rewards(partial)]
    [0.25, 0.333, 0.0, 0.0]
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stlreward.errors import FormulaError
from stlreward.logic import Always, Eventually, Formula, parse
from stlreward.semantics import Algebra, Plan, compile_formula

__all__ = ["BHNR"]


class BHNR:
    """Rewards from the bounded horizon nominal robustness of partial signals.

    Args:
        spec: ``G φ`` or ``F φ`` with no interval on the outer operator (text or Formula).
        semantics: ``"classical"``, ``"filtering"``, ``"smooth"`` or an :class:`~stlreward.Algebra`.
        dt: sampling period of the signals, in the spec's time units.
        nonfinite_reward: what a step gets where the algebra yields ±∞. That happens only where
            a window of φ lies wholly past the end of the partial signal (e.g. ``F[2,3]`` at its
            last two steps under classical semantics): there is no evidence either way, so the
            default is 0. Rewards handed to a learner are always finite.

    Raises:
        FormulaError: the spec is not ``G φ`` / ``F φ`` with an unbounded outer operator.
    """

    def __init__(
        self,
        spec: str | Formula,
        semantics: str | Algebra = "filtering",
        dt: float = 1.0,
        *,
        nonfinite_reward: float = 0.0,
    ) -> None:
        formula = parse(spec) if isinstance(spec, str) else spec
        if not isinstance(formula, Always | Eventually) or not formula.interval.is_unbounded:
            raise FormulaError(
                "BHNR needs a spec 'G φ' or 'F φ' whose outer operator has no interval "
                f"(paper, Definition 5); received '{formula}'"
            )
        if not math.isfinite(nonfinite_reward):
            raise FormulaError(f"nonfinite_reward must be finite, received {nonfinite_reward}")
        self.spec: Formula = formula
        self.phi: Formula = formula.arg
        self.nonfinite_reward = float(nonfinite_reward)
        self.plan: Plan = compile_formula(self.phi, semantics, dt)

    @property
    def signals(self) -> tuple[str, ...]:
        """The signal names the spec reads."""
        return self.plan.signals

    def rewards(self, partial_signal: Mapping[str, ArrayLike]) -> NDArray[np.float64]:
        """One finite reward per step: ``r[t] = ρ(φ, x[t : j], t)`` for the partial signal x[i:j].

        Args:
            partial_signal: name to samples of shape ``(*batch, T)`` (vectors ``(*batch, T, k)``);
                a leading batch axis evaluates several partial signals of one length at once.

        Returns:
            Array of shape ``(*batch, T)``.
        """
        values = self.plan(partial_signal)
        if not np.isfinite(values).all():
            values = np.where(np.isfinite(values), values, self.nonfinite_reward)
        return values

    def __repr__(self) -> str:
        return f"BHNR('{self.spec}', semantics={self.plan.algebra.name}, dt={self.plan.dt:g})"
