"""What a learner is trained on, summarised: shaped rewards, episode satisfaction, binding.

A :class:`RewardStatistics` accumulates, over a window of training (a rollout, N steps):

* the rewards delivered to the learner (after the terminal reward and any normalisation):
  their number, mean, min and max;
* every episode that ended in the window (by termination or truncation): whether it satisfies
  the shaper's spec under classical robustness (ρ(spec, episode, 0) > 0), and that robustness;
* the binding share of each top-level conjunct of the spec: over every step of those episodes,
  the share of steps at which that conjunct had the least classical robustness of them all
  (:meth:`~stlreward.semantics.explain.Explanation.binding_share`). The top-level conjuncts are
  the operands of the spec if it is an ``and``, else of the ``and`` under a leading ``G``
  (BHNR's ``G(a & b & c)``: a, b and c).

A :class:`~stlreward.shaping.PartialSignalRecorder` built with ``statistics=`` feeds one as it
records and delivers; :meth:`RewardStatistics.summary` reads the window and
:meth:`RewardStatistics.reset` starts the next. The SB3 ``STLLoggerCallback`` logs the summary.

Example:
    >>> import numpy as np, stlreward as sr
    >>> from stlreward.shaping import PartialSignalRecorder, RewardStatistics
    >>> shaper = sr.BHNR("G((x < 1) & (y < 1))", semantics="classical", terminal_reward=None)
    >>> stats = RewardStatistics.for_shaper(shaper)
    >>> recorder = PartialSignalRecorder(shaper, {"x": 0, "y": 1}, partial_length=2,
    ...                                  statistics=stats)
    >>> for x, y, end in ((0.0, 0.5, False), (0.5, 0.0, False), (0.25, 0.0, True)):
    ...     _ = recorder.add(np.array([[x, y]]), [False], [end])
    >>> for key, value in stats.summary().items():
    ...     print(f"{key}: {value:.3f}")
    rewards: 3.000
    reward_mean: 0.583
    reward_min: 0.500
    reward_max: 0.750
    episodes: 1.000
    satisfied: 1.000
    robustness_mean: 0.500
    binding/x < 1: 0.667
    binding/y < 1: 0.333
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stlreward.logic import Always, And, Formula, parse
from stlreward.semantics import CLASSICAL, compile_formula, explain
from stlreward.shaping._history import Batch, History

__all__ = ["RewardStatistics", "top_level_conjunction"]

_Flags = NDArray[np.bool_]

JUDGE_EVERY = 256
"""Steps a :class:`RewardStatistics` collects before judging them (it judges sooner when read)."""


def top_level_conjunction(spec: Formula) -> And | None:
    """The ``and`` whose operands are the spec's top-level conjuncts, or None.

    Example:
        >>> import stlreward as sr
        >>> str(top_level_conjunction(sr.parse("G((x < 1) & F(y > 0))")))
        '(x < 1) and eventually(y > 0)'
    """
    if isinstance(spec, Always):
        spec = spec.arg
    return spec if isinstance(spec, And) else None


class RewardStatistics:
    """Accumulates delivered rewards and finished episodes' classical robustness over a window.

    Args:
        spec: the formula episodes are judged by (text or Formula); None keeps reward
            statistics only (e.g. for :class:`~stlreward.shaping.EnvReward`).
        dt: the signals' sampling period, in the spec's time units.

    Raises:
        STLSyntaxError, FormulaError: the spec does not parse or compile.
    """

    def __init__(self, spec: Formula | str | None, dt: float = 1.0) -> None:
        self.spec: Formula | None = parse(spec) if isinstance(spec, str) else spec
        self.dt = dt
        self.conjunction = None if self.spec is None else top_level_conjunction(self.spec)
        self.signals: tuple[str, ...] = ()
        """The signal names the spec reads (a recorder extracts them too)."""
        self.vector_signals: frozenset[str] = frozenset()
        """The signals the spec reads as vectors."""
        self._looks_back = False
        if self.spec is not None:  # fail here, not at the first episode's end
            plan = compile_formula(self.spec, CLASSICAL, dt)
            self.signals, self.vector_signals = plan.signals, plan.vectors
            self._looks_back = plan.looks_back
        # The samples of every sub-environment's open episode (History keeps whole episodes),
        # so that the episodes a batch ends are gathered with one indexing, not a loop.
        self._history: History | None = None
        # Steps observed but not yet judged. Judging is for logs only, nothing a learner reads
        # waits for it, so steps are judged in batches of at least JUDGE_EVERY (or when the
        # numbers are read): a lock-step learner hands over a few steps at a time, and the
        # cost of a judgement is mostly per call, not per sample.
        self._unjudged: list[tuple[dict[str, NDArray[Any]], _Flags, _Flags, _Flags]] = []
        self._unjudged_steps = 0
        self._operand_texts: tuple[str, ...] | None = None
        self.reset()

    @classmethod
    def for_shaper(cls, shaper: Any) -> RewardStatistics:
        """Statistics judging episodes by ``shaper``'s spec (with its scales) at its ``dt``;
        reward statistics only for a shaper without a spec."""
        spec = getattr(shaper, "spec", None)
        plan = getattr(shaper, "plan", None)
        return cls(spec, plan.dt if plan is not None else 1.0)

    def reset(self) -> None:
        """Start a new window (open episodes stay open and count where they end)."""
        self._judge_observed()
        self._delivered: list[tuple[NDArray[np.intp], NDArray[np.float64]]] = []
        self._episodes: list[_Episode] = []

    def deliver(self, rewards: ArrayLike, envs: ArrayLike | None = None) -> None:
        """Count rewards delivered to the learner, with their sub-environments (default 0)."""
        values = np.asarray(rewards, dtype=np.float64).ravel()
        where = np.zeros(values.size, np.intp) if envs is None else np.asarray(envs, np.intp)
        if values.size:
            self._delivered.append((where.ravel(), values))

    def observe(
        self,
        signals: Mapping[str, NDArray[np.float64]],
        stepped: NDArray[np.bool_],
        terminated: NDArray[np.bool_],
        truncated: NDArray[np.bool_],
    ) -> None:
        """Record K steps of every sub-environment; judge each episode that ends among them
        (at once or with later steps: by the next :meth:`summary`, :meth:`reset` or
        :meth:`abandon` in any case).

        Args:
            signals: name to samples of shape ``(K, num_envs)`` (``(K, num_envs, k)`` vectors).
            stepped: ``(K, num_envs)`` which sub-environments took each step.
            terminated, truncated: ``(K, num_envs)`` how a step ended its episode, if it did.
        """
        if self.spec is None:
            return
        if self._unjudged and self._unjudged[0][1].shape[1] != stepped.shape[1]:
            self._judge_observed()
        # copies: a caller may reuse its arrays before the steps are judged
        chosen = {name: np.array(signals[name]) for name in self.signals}
        flags = (np.array(stepped), np.array(terminated), np.array(truncated))
        self._unjudged.append((chosen, *flags))
        self._unjudged_steps += stepped.shape[0]
        if self._unjudged_steps >= JUDGE_EVERY:
            self._judge_observed()

    def _judge_observed(self) -> None:
        """Record the observed steps in the open episodes; judge each episode they end."""
        if not self._unjudged:
            return
        parts, self._unjudged, self._unjudged_steps = self._unjudged, [], 0
        signals = {name: np.concatenate([p[0][name] for p in parts]) for name in self.signals}
        stepped, terminated, truncated = (np.concatenate([p[k] for p in parts]) for k in (1, 2, 3))
        shape = stepped.shape
        if self._history is None or self._history.n_envs != shape[1]:
            self._history = History(shape[1], memory=None, payloads=False)
        history = self._history
        batch = history.extend(signals, None, stepped, terminated, truncated, np.zeros(shape))
        history.settle()  # no step waits for a reward here
        ending = np.flatnonzero(batch.ended)
        if ending.size:
            self._judge(batch, ending)

    def abandon(self, envs: ArrayLike | None = None) -> None:
        """Forget the open episodes of ``envs`` (default: all): they never finish."""
        self._judge_observed()
        if self._history is not None:
            chosen = slice(None) if envs is None else np.asarray(envs, np.intp).ravel()
            self._history.length[chosen] = 0

    def summary(self, envs: ArrayLike | None = None) -> dict[str, float]:
        """The window's numbers, over all sub-environments or those in ``envs``; keys with no
        data in the window are left out.

        ``rewards`` (how many were delivered), ``reward_mean``, ``reward_min``, ``reward_max``;
        ``episodes`` (how many ended), ``satisfied`` (the share with ρ(spec, episode, 0) > 0),
        ``robustness_mean`` (the mean of that ρ); ``binding/<conjunct>`` per top-level
        conjunct, its binding share over the episodes' steps.
        """
        self._judge_observed()
        chosen = None if envs is None else np.asarray(envs, np.intp).ravel()
        out: dict[str, float] = {}
        if self._delivered:
            where, values = (np.concatenate(c) for c in zip(*self._delivered, strict=True))
            if chosen is not None:
                values = values[np.isin(where, chosen)]
            if values.size:
                out.update(
                    rewards=float(values.size),
                    reward_mean=float(values.mean()),
                    reward_min=float(values.min()),
                    reward_max=float(values.max()),
                )
        wanted = None if chosen is None else set(chosen.tolist())  # `in` an array is slow
        episodes = [e for e in self._episodes if wanted is None or e.env in wanted]
        if episodes:
            rho = np.array([e.robustness for e in episodes])
            out.update(
                episodes=float(rho.size),
                satisfied=float(np.mean(rho > 0)),
                robustness_mean=float(rho.mean()),
            )
            steps = sum(e.steps for e in episodes)
            for text in episodes[0].binding:
                out[f"binding/{text}"] = sum(e.binding[text] for e in episodes) / steps
        return out

    def _judge(self, batch: Batch, cells: NDArray[np.intp]) -> None:
        """Judge the episodes that end at ``cells``: one evaluation of right-aligned episodes,
        or one per length for a spec that looks back."""
        assert self.spec is not None
        episodes = batch.windows(cells, batch.episode[cells], looks_back=self._looks_back)
        for group, samples, start in episodes:
            why = explain(self.spec, samples, CLASSICAL, self.dt)
            width = why.robustness.shape[-1]
            steps = width - start
            rho = why.robustness[np.arange(group.size), start]
            counts = np.zeros((group.size, 0))
            if self.conjunction is not None:
                # Explanation.binding_share's numbers; the operands' texts rendered once, not
                # per episode (rendering dominated the cost of judging a short episode)
                if self._operand_texts is None:
                    self._operand_texts = why.operands(self.conjunction)
                chosen = np.where(
                    np.arange(width) >= start[:, None], why.binding(self.conjunction), -1
                )
                operands = np.arange(len(self._operand_texts))
                counts = (chosen[:, :, None] == operands).sum(axis=1)
            texts = self._operand_texts or ()
            rows = zip(
                batch.env[group].tolist(),
                rho.tolist(),
                steps.tolist(),
                counts.tolist(),
                strict=True,
            )
            for env, value, n, row in rows:
                binding: dict[str, float] = {}
                for text, count in zip(texts, row, strict=True):  # a conjunct may repeat
                    binding[text] = binding.get(text, 0.0) + float(count)
                self._episodes.append(_Episode(env, value, n, binding))


@dataclass(frozen=True)
class _Episode:
    """A finished episode: its sub-environment, ρ(spec, episode, 0), its length, and per
    top-level conjunct the steps at which it binds."""

    env: int
    robustness: float
    steps: int
    binding: dict[str, float]
