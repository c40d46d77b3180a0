"""Bounded horizon nominal robustness (BHNR): one reward per step of a partial signal.

The paper's Definition 5 and equation (3): for a spec ``G φ`` or ``F φ`` (an unbounded outer
operator) and a partial signal ``x[i : j]``, step t gets the reward ``ρ(φ, x[t : j], t)`` — the
robustness of the inner formula φ at t, looking only at the samples from t to the end of the
partial signal. Because every future operator of φ looks forward, that is the value at t of
φ evaluated on ``x[i : j]`` as a whole, so a whole partial signal costs one evaluation. Past
operators in φ (``historically``, ``once``, ``since``, ``prev``) look back inside the slice only:
the reward is ``ρ(φ, x[i : j], t)``, the slice seeing nothing before i as nothing after j.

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

from collections.abc import Mapping

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from numpy.typing import ArrayLike, NDArray

from stlreward.errors import FormulaError, MissingSignalError, ShapingError
from stlreward.logic import Always, Eventually, Formula
from stlreward.semantics import Algebra
from stlreward.semantics._inputs import as_real
from stlreward.shaping._compiled import SpecShaper
from stlreward.shaping.labellers import slice_labeller
from stlreward.shaping.protocol import Labeller
from stlreward.shaping.termination import TerminalReward

__all__ = ["BHNR"]


class BHNR(SpecShaper):
    """Rewards from the bounded horizon nominal robustness of partial signals.

    Args:
        spec: ``G φ`` or ``F φ`` with no interval on the outer operator (text or Formula).
        semantics: ``"classical"``, ``"filtering"``, ``"smooth"`` or an :class:`~stlreward.Algebra`.
        dt: sampling period of the signals, in the spec's time units.
        nonfinite_reward: what a step gets where the algebra yields ±∞. That happens only where
            a window of φ lies wholly past the end of the partial signal (e.g. ``F[2,3]`` at its
            last two steps under classical semantics): there is no evidence either way, so the
            default is 0. Rewards handed to a learner are always finite.
        terminal_reward: the reward of a step that terminates its episode (not of a time-limit
            truncation), applied where rewards are delivered to a learner: ``"worst"`` (⊥, for
            filtering 0: ending early is never better than continuing), a number, or None to
            keep the BHNR reward. See :mod:`stlreward.shaping.termination`; under classical
            semantics "worst" is undefined and delivery asks for a number.
        scales: signal name to a positive scale; each predicate is divided by its signals' scale
            (:func:`~stlreward.shaping.scale_predicates`), so variables on different scales
            weigh alike under classical or smooth semantics.

    Raises:
        FormulaError: the spec is not ``G φ`` / ``F φ`` with an unbounded outer operator, or a
            scale is invalid.
        ShapingError: ``nonfinite_reward`` is not finite, or ``terminal_reward`` is not
            "worst", a finite number or None (the checks of every spec-based shaper,
            :class:`~stlreward.shaping.SpecShaper`).

    Example:
        >>> import numpy as np, stlreward as sr
        >>> shaper = sr.BHNR("G(abs(x) < 1)", semantics="classical", scales={"x": 2.0})
        >>> [float(r) for r in shaper.rewards({"x": np.array([0.0, 1.0])})]
        [0.5, 0.0]
    """

    needs_env_rewards = False

    def __init__(
        self,
        spec: str | Formula,
        semantics: str | Algebra = "filtering",
        dt: float = 1.0,
        *,
        nonfinite_reward: float = 0.0,
        terminal_reward: TerminalReward = "worst",
        scales: Mapping[str, float] | None = None,
    ) -> None:
        super().__init__(
            spec,
            semantics,
            dt,
            nonfinite_reward=nonfinite_reward,
            terminal_reward=terminal_reward,
            scales=scales,
        )

    def planned(self, spec: Formula) -> Formula:
        """The inner φ of ``spec = G φ`` or ``F φ``: BHNR evaluates φ at every step.

        Raises:
            FormulaError: the outer operator is not G or F, or has an interval.
        """
        if not isinstance(spec, Always | Eventually) or not spec.interval.is_unbounded:
            raise FormulaError(
                "BHNR needs a spec 'G φ' or 'F φ' whose outer operator has no interval "
                f"(paper, Definition 5); received '{spec}'"
            )
        return spec.arg

    @property
    def phi(self) -> Formula:
        """φ, the formula under the spec's outer operator."""
        return self.plan.formula

    def labeller(self, partial_length: int | None, sliding: bool) -> Labeller:
        """Slices of ``partial_length`` steps (the paper's τ_p), or the sliding variant.

        Raises:
            ShapingError: ``partial_length`` is not a positive integer.
        """
        return slice_labeller(self.rewards, partial_length, sliding)

    def rewards(self, partial_signal: Mapping[str, ArrayLike]) -> NDArray[np.float64]:
        """One finite reward per step: ``r[t] = ρ(φ, x[t : j], t)`` for the partial signal x[i:j].

        Args:
            partial_signal: name to samples of shape ``(*batch, T)`` (vectors ``(*batch, T, k)``);
                a leading batch axis evaluates several partial signals of one length at once.

        Returns:
            Array of shape ``(*batch, T)``.
        """
        return self.finite(self.plan(partial_signal))

    def sliding_rewards(self, signal: Mapping[str, ArrayLike], length: int) -> NDArray[np.float64]:
        """The sliding variant: ``r[t] = ρ(φ, x[t : t + length], t)`` for every step t.

        Each step sees the ``length`` samples that follow it (itself included), cut at the end
        of ``signal``, instead of the rest of a fixed slice.

        Args:
            signal: name to samples of shape ``(*batch, T)`` (vectors ``(*batch, T, k)``).
            length: the window, τ_p steps.

        Returns:
            Array of shape ``(*batch, T)``.

        Raises:
            ShapingError: ``length`` is not a positive integer.
            MissingSignalError: a signal the spec reads is not given.
            SignalValueError: a signal is not real numbers (complex, text, ragged lists).

        Note:
            All windows of full length are one batched evaluation of shape
            ``(*batch, T - length + 1, length)``; the last ``length - 1`` steps, whose windows
            reach the end, share one more (their values at t only read ``x[t:]``).
        """
        if isinstance(length, bool) or not isinstance(length, int | np.integer) or length < 1:
            raise ShapingError(f"length must be a positive integer, received {length!r}")
        length = int(length)
        arrays = {}
        for name in self.signals:
            if name not in signal:
                raise MissingSignalError(f"the spec reads signal {name!r}, which was not given")
            arrays[name] = as_real(name, signal[name])
        if not arrays:
            return self.rewards(signal)
        time_axis = {name: -2 if name in self.plan.vectors else -1 for name in arrays}
        steps = next(a.shape[time_axis[n]] for n, a in arrays.items())
        if steps <= length:
            return self.rewards(arrays)
        # shape: (*batch, T - length + 1, length[, k]) windows, with the window axis before k
        windows = {}
        for name, a in arrays.items():
            axis = time_axis[name]
            windows[name] = np.moveaxis(sliding_window_view(a, length, axis=axis), -1, axis)
        full = self.rewards(windows)[..., 0]
        if length == 1:
            return full
        tail = np.arange(steps - length + 1, steps)
        tails = {name: np.take(a, tail, axis=time_axis[name]) for name, a in arrays.items()}
        return np.concatenate([full, self.rewards(tails)], axis=-1)

    def __repr__(self) -> str:
        return f"BHNR('{self.spec}', semantics={self.plan.algebra.name}, dt={self.plan.dt:g})"
