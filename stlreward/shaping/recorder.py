"""Deliver a shaper's per-step rewards to any learner, once each step's partial signal is complete.

A :class:`PartialSignalRecorder` is fed one transition per sub-environment per step
(:meth:`~PartialSignalRecorder.add`), or K steps at once
(:meth:`~PartialSignalRecorder.add_steps`, the same deliveries for a fraction of the cost),
and hands back the transitions whose rewards are now known. It keeps one partial signal per
sub-environment. The rules (the same in the SB3 buffers, which use it):

* **A step's sample** is the state its action reached: the next observation, and at an
  episode's end the real terminal observation (not the reset one). Pass that as ``next_obs``.
* **Slices** (BHNR, the paper's scheme): consecutive, non-overlapping partial signals of
  ``partial_length`` (τ_p) steps from the episode's start. A slice also ends where its episode
  ends, by termination or by truncation, and where the stream is cut (:meth:`flush`, e.g. at
  the end of an on-policy rollout). All steps of a slice are delivered when it ends, step t
  with ``ρ(φ, x[t : end of slice], t)`` (:meth:`BHNR.rewards` of the slice).
* **Sliding** (``sliding=True``): step t gets ``ρ(φ, x[t : t + τ_p], t)``, the τ_p samples that
  follow it, cut at the episode's end or a flush; it is delivered τ_p − 1 steps later (when
  its window is full) or at that cut (:meth:`BHNR.sliding_rewards`).
* **Baselines** (:mod:`stlreward.shaping.baselines`) read only the past: each step is
  delivered on arrival.
* **Any other shaper** (:class:`~stlreward.shaping.Shaper`) is delivered by the labeller it
  builds (:mod:`stlreward.shaping.protocol`), under the same rules.
* **Termination**: a terminating step's reward becomes the shaper's resolved
  ``terminal_reward`` (:mod:`stlreward.shaping.termination`); truncated steps keep theirs,
  and the ``terminated``/``truncated`` flags are delivered apart so that a learner keeps
  bootstrapping truncations.

Example:
    >>> import numpy as np, stlreward as sr
    >>> from stlreward.shaping import PartialSignalRecorder
    >>> shaper = sr.BHNR("G(x < 1)", semantics="classical", terminal_reward=None)
    >>> recorder = PartialSignalRecorder(shaper, {"x": 0}, num_envs=1, partial_length=2)
    >>> [len(recorder.add(np.array([[x]]), [False], [False])) for x in (0.0, 0.5)]
    [0, 2]
    >>> [(step.payload, step.reward) for step in recorder.flush()]  # nothing open
    []
    >>> recorder.add(np.array([[0.25]]), [False], [True]).rewards.tolist()  # truncation
    [0.75]
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stlreward.errors import ShapingError, SignalShapeError, STLError
from stlreward.semantics import Plan
from stlreward.semantics.serial import by_value
from stlreward.shaping._checks import (
    batch_steps,
    check_finite,
    check_normalizer,
    check_shaper,
    checked_terminal_reward,
    object_array,
    refuse_label,
    refuse_rewards,
    step_payloads,
)
from stlreward.shaping._history import Batch, History
from stlreward.shaping.baselines import EnvReward
from stlreward.shaping.delivery import Delivery, ShapedStep, joined
from stlreward.shaping.normalize import RewardNormalizer
from stlreward.shaping.protocol import Labeller, Shaper
from stlreward.shaping.signals import SignalMap, SignalSource
from stlreward.shaping.statistics import RewardStatistics

# Delivery, ShapedStep and Shaper are the types of the recorder's interface, importable with it.
__all__ = ["Delivery", "PartialSignalRecorder", "ShapedStep", "Shaper"]


class PartialSignalRecorder:
    """Per-step rewards of ``shaper``, delivered once each step's partial signal is complete.

    Args:
        shaper: a :class:`~stlreward.shaping.BHNR`, a baseline from
            :mod:`stlreward.shaping.baselines`, or any :class:`~stlreward.shaping.Shaper`.
        signal_map: a :class:`~stlreward.shaping.SignalMap` or the mapping to build one from
            (None for shapers that read no signal, such as EnvReward).
        num_envs: sub-environments; each keeps its own partial signal.
        partial_length: τ_p, the steps of a partial signal (BHNR, or a shaper labelling
            slices; the paper's cart-pole uses 15). Ignored by baselines.
        sliding: the sliding variant (BHNR, or a shaper labelling slices): each step sees the
            τ_p steps that follow it.
        normalize: rescales every delivered reward (after the terminal reward is applied), e.g.
            :class:`~stlreward.shaping.normalize.ReturnStdRewards`; None delivers them as the
            shaper gives them.
        statistics: fed every recorded step and delivered reward
            (:class:`~stlreward.shaping.statistics.RewardStatistics`, for training logs); the
            attribute of that name can be set later too.

    Raises:
        MissingSignalError: the map lacks a signal the spec reads.
        ShapingError: ``partial_length`` missing or not positive for BHNR, ``sliding`` with a
            baseline, or ``num_envs`` < 1.
        SemanticsError: the shaper's ``terminal_reward="worst"`` under semantics unbounded below.
        UsageError: ``shaper`` lacks a member of the :class:`~stlreward.shaping.Shaper`
            protocol.

    Example:
        A hand-written loop over a Gymnasium vector env (autoreset "next step": the step after
        an episode's end is a reset, not a transition, so it is left out with ``active``)::

            recorder = PartialSignalRecorder(shaper, {"x": 0, "theta": 2}, num_envs=4,
                                             partial_length=15)
            obs, _ = envs.reset(seed=0)
            resetting = np.zeros(4, dtype=bool)
            for _ in range(1000):
                action = envs.action_space.sample()
                next_obs, reward, terminated, truncated, info = envs.step(action)
                for step in recorder.add(next_obs, terminated, truncated, info,
                                         payloads=list(zip(obs, action)), active=~resetting):
                    learner.store(*step.payload, step.reward, step.terminated)
                obs, resetting = next_obs, terminated | truncated

        ``examples/custom_training_loop.py`` runs this on CartPole-v1.
    """

    def __init__(
        self,
        shaper: Shaper,
        signal_map: SignalMap | Mapping[str, SignalSource] | None,
        num_envs: int = 1,
        *,
        partial_length: int | None = None,
        sliding: bool = False,
        normalize: RewardNormalizer | None = None,
        statistics: RewardStatistics | None = None,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) or num_envs < 1:
            raise ShapingError(f"num_envs must be a positive integer, received {num_envs!r}")
        check_shaper(shaper)
        if not isinstance(sliding, bool | np.bool_):
            raise ShapingError(f"sliding must be True or False, received {sliding!r}")
        check_normalizer(normalize, int(num_envs))
        self.shaper = shaper
        self.labeller: Labeller = shaper.labeller(partial_length, bool(sliding))
        self.signal_map = SignalMap({} if signal_map is None else signal_map)
        self.statistics = statistics
        self.num_envs = int(num_envs)
        self.partial_length = partial_length
        self.sliding = bool(sliding)
        self.normalize = normalize
        self.terminal_reward = checked_terminal_reward(shaper)
        # EnvReward hands the environment's rewards on as they are: a NaN there comes from the
        # environment (a diverged agent of a batch), and the other agents go on learning.
        self._passes_env_rewards = isinstance(shaper, EnvReward)
        self.reset()

    def __getstate__(self) -> dict[str, Any]:
        # The user's objects go through the one serialiser (lambdas and closures by value).
        state = self.__dict__.copy()
        for name in ("shaper", "labeller", "normalize", "_statistics"):
            state[name] = by_value(state[name], _PICKLED[name])
        return state

    @property
    def statistics(self) -> RewardStatistics | None:
        """What every recorded step and delivered reward feeds (None: nothing).

        Setting it also extracts the signals its spec reads besides the shaper's (a baseline
        such as ``EnvReward`` reads none, but its episodes may still be judged by a spec).

        Raises:
            MissingSignalError: the signal map lacks a signal the statistics' spec reads.
        """
        return self._statistics

    @statistics.setter
    def statistics(self, statistics: RewardStatistics | None) -> None:
        judged = () if statistics is None else statistics.signals
        names = tuple(dict.fromkeys((*self.shaper.signals, *judged)))
        self.signal_map.require(names)
        self._statistics, self._names = statistics, names
        self._vectors = self.shaper.vector_signals | (
            frozenset() if statistics is None else statistics.vector_signals
        )

    @property
    def max_delay(self) -> int:
        """The most steps a step waits for its reward (τ_p − 1 for BHNR, 0 for baselines)."""
        return self.labeller.max_delay

    @property
    def pending(self) -> NDArray[np.intp]:
        """Steps recorded but not yet delivered, per sub-environment: shape ``(num_envs,)``."""
        return self._history.open.copy()

    def check_observation_shape(
        self, shape: tuple[int, ...] | Mapping[str, tuple[int, ...]]
    ) -> None:
        """Check the signal map's indices against one observation's shape, before any step.

        Args:
            shape: the shape of one sub-environment's observation (a dict of shapes for dict
                observations), e.g. ``observation_space.shape``.

        Raises:
            SignalShapeError: an index or key is outside the observation, or a signal the spec
                uses as a scalar is mapped to several entries (or a vector to one).
        """
        zeros: Any
        if isinstance(shape, Mapping):
            zeros = {key: np.zeros((1, *entry)) for key, entry in shape.items()}
        else:
            zeros = np.zeros((1, *shape))
        sources = self.signal_map.sources
        # Every index of the map, read by the spec or not (a typo is a typo either way).
        indexed = [name for name in sources if not callable(sources[name])]
        read = self.signal_map(zeros, None, indexed)
        self.check_ranks({name: read[name] for name in self._names if name in read}, (1,))
        plan = getattr(self.shaper, "plan", None)
        if isinstance(plan, Plan) and all(name in read for name in plan.signals):
            # Vectors of different lengths, or a component past a vector's end, show in one
            # evaluation on zeros (other errors of zeros, such as 1/x, are no shape's fault).
            try:
                plan({name: read[name][:, None] for name in plan.signals})
            except SignalShapeError as error:
                raise SignalShapeError(
                    f"the signal map's indices do not fit the spec: {error}"
                ) from None
            except STLError:
                pass

    def reset(self) -> None:
        """Forget every partial signal and episode history."""
        if self.statistics is not None:
            self.statistics.abandon()
        self._history = History(self.num_envs, self.labeller.memory)
        self._steps = np.zeros(self.num_envs, dtype=np.int64)  # default payloads

    def add(
        self,
        next_obs: ArrayLike | Mapping[str, ArrayLike],
        terminated: ArrayLike,
        truncated: ArrayLike,
        infos: Any = None,
        *,
        env_rewards: ArrayLike | None = None,
        payloads: Sequence[Any] | Any = None,
        active: ArrayLike | None = None,
    ) -> Delivery:
        """Record one step of every (active) sub-environment; return the steps now complete.

        Args:
            next_obs: the states the actions reached, shape ``(num_envs, *obs_shape)`` (at an
                episode's end, the real terminal observation).
            terminated: ``(num_envs,)`` the step ended its episode by termination.
            truncated: ``(num_envs,)`` the step ended its episode by truncation (time limit).
            infos: passed to the signal map's functions, with ``next_obs``.
            env_rewards: ``(num_envs,)`` the environment's rewards (read by EnvReward only).
            payloads: one object per sub-environment, handed back with the step's reward (e.g.
                ``(obs, action)``), or one object for all; default: each sub-environment's
                step index (0, 1, 2, ...).
            active: ``(num_envs,)`` which sub-environments stepped (False skips one, e.g. the
                reset step of Gymnasium's "next step" autoreset).

        Returns:
            The steps whose rewards became known, oldest first per sub-environment.

        Raises:
            SignalShapeError: the observations or a signal do not have ``num_envs`` rows.
            ShapingError: flags, rewards or payloads do not have ``num_envs`` entries, or
                EnvReward gets no ``env_rewards``.
        """
        one = (1, self.num_envs)
        signals = self._signals(next_obs, infos, (self.num_envs,))
        ids = self._steps if payloads is None else object_array(payloads, self.num_envs)
        return self._extend(
            {name: value[None] for name, value in signals.items()},
            self._per_step(terminated, "terminated", bool, one),
            self._per_step(truncated, "truncated", bool, one),
            env_rewards,
            ids[None],
            None if active is None else self._per_step(active, "active", bool, one),
        )

    def add_steps(
        self,
        next_obs: ArrayLike | Mapping[str, ArrayLike],
        terminated: ArrayLike,
        truncated: ArrayLike,
        infos: Any = None,
        *,
        env_rewards: ArrayLike | None = None,
        payloads: ArrayLike | None = None,
    ) -> Delivery:
        """Record K consecutive steps of every sub-environment at once (the same deliveries as
        K calls of :meth:`add`, in one batch of vectorised work).

        Args:
            next_obs: shape ``(K, num_envs, *obs_shape)`` (or a dict of such arrays).
            terminated, truncated: ``(K, num_envs)``.
            infos: passed to the signal map's functions with ``next_obs`` (e.g. the list of the
                K steps' infos).
            env_rewards: ``(K, num_envs)`` (read by EnvReward only).
            payloads: ``(K, num_envs)``, or ``(K,)`` for one payload per step (e.g. a buffer
                row); default: step indices.

        Raises:
            SignalShapeError, ShapingError: as for :meth:`add`, with ``(K, num_envs)`` shapes.
        """
        shape = (batch_steps(next_obs), self.num_envs)
        return self._extend(
            self._signals(next_obs, infos, shape),
            self._per_step(terminated, "terminated", bool, shape),
            self._per_step(truncated, "truncated", bool, shape),
            env_rewards,
            step_payloads(payloads, self._steps, shape),
            None,
        )

    def flush(self, envs: ArrayLike | None = None, *, end_episodes: bool = False) -> Delivery:
        """Cut the partial signals of ``envs`` (default: all) and deliver their open steps.

        Their slices end here, as at an episode's end but without a termination or truncation
        flag (the SB3 rollout buffer flushes at the end of each rollout).

        Args:
            envs: indices of the sub-environments to cut.
            end_episodes: also forget their episode history (the next step starts a new
                episode), for a stream that jumps (e.g. an environment reset outside the loop).
        """
        history = self._history
        chosen = np.arange(self.num_envs) if envs is None else self._env_indices(envs)
        cut = chosen[history.open[chosen] > 0]  # none but with a labeller that waits
        delivery = self.delivered(history.cut(cut)) if cut.size else self._normalized(joined([]))
        if end_episodes:
            history.length[chosen] = 0
            if self.statistics is not None:
                self.statistics.abandon(chosen)
        return delivery

    def _env_indices(self, envs: ArrayLike) -> NDArray[np.intp]:
        try:
            chosen = np.asarray(envs, dtype=np.intp)
        except (TypeError, ValueError, OverflowError):
            raise ShapingError(f"envs must be sub-environment indices, received {envs!r}") from None
        if chosen.ndim != 1 or ((chosen < 0) | (chosen >= self.num_envs)).any():
            raise ShapingError(
                f"envs must be a sequence of sub-environment indices in 0 … {self.num_envs - 1} "
                f"(num_envs={self.num_envs}), received {envs!r}"
            )
        return chosen

    def _extend(
        self,
        signals: Mapping[str, NDArray[np.float64]],
        terminated: NDArray[np.bool_],
        truncated: NDArray[np.bool_],
        env_rewards: ArrayLike | None,
        payloads: NDArray[Any],
        active: NDArray[np.bool_] | None,
    ) -> Delivery:
        shape = terminated.shape
        stepped = np.ones(shape, dtype=bool) if active is None else active
        check_finite(signals, stepped, self._steps)
        rewards = self.observed(signals, stepped, terminated, truncated, env_rewards)
        batch = self._history.extend(signals, payloads, stepped, terminated, truncated, rewards)
        self._steps += stepped.sum(axis=0)
        return self.delivered(batch)

    def observed(
        self,
        signals: Mapping[str, NDArray[np.float64]],
        stepped: NDArray[np.bool_],
        terminated: NDArray[np.bool_],
        truncated: NDArray[np.bool_],
        env_rewards: ArrayLike | None,
    ) -> NDArray[np.float64]:
        """Feed K checked steps to the statistics; return their environment rewards,
        ``(K, num_envs)`` (zeros for a shaper that does not read them). A
        :class:`~stlreward.shaping.RecorderGroup` calls it with its block's columns."""
        shape = terminated.shape
        if self.shaper.needs_env_rewards:
            if env_rewards is None:
                raise ShapingError(f"{self.shaper!r} needs env_rewards, the environment's rewards")
            rewards = self._per_step(env_rewards, "env_rewards", np.float64, shape)
        else:
            rewards = np.zeros(shape)
        if self.statistics is not None:
            self.statistics.observe(signals, stepped, terminated, truncated)
        return rewards

    def delivered(self, batch: Batch, start: int = 0) -> Delivery:
        """The steps ``batch`` completes, with their final rewards (terminal reward,
        normalisation), counted by the statistics; sub-environments numbered as in the batch's
        history, where this recorder's first is ``start`` (a
        :class:`~stlreward.shaping.RecorderGroup`'s block)."""
        delivery = self._labelled(batch)
        if not start:
            return self._normalized(delivery)
        mine = self._normalized(replace(delivery, envs=delivery.envs - start))
        return replace(mine, envs=mine.envs + start)

    @property
    def signal_names(self) -> tuple[str, ...]:
        """The signals it extracts: the shaper's, then the statistics' others."""
        return self._names

    def _labelled(self, batch: Batch) -> Delivery:
        """The steps the labeller completes at ``batch`` (in its history's sub-environment
        indices), no longer counted as open there."""
        history = batch.history
        try:
            parts = [
                self._part(batch, cells, rewards, back)
                for cells, rewards, back in self.labeller.label(batch)
            ]
        except STLError:
            raise
        except Exception as error:  # the user's labeller, named with its shaper
            raise ShapingError(
                f"{self._who()}: label() raised {type(error).__name__}: {error}"
            ) from error
        for part in parts:
            history.open -= np.bincount(part.envs, minlength=history.n_envs)
        if parts and history.open.min() < 0:
            env = int(np.argmin(history.open))
            raise ShapingError(
                f"{self._who()}: label() rewarded steps of sub-environment {env} that were "
                "already rewarded or never recorded (each step is rewarded once)"
            )
        return joined(parts)

    def _who(self) -> str:
        return f"shaper {self.shaper!r} (labeller {type(self.labeller).__name__})"

    def _normalized(self, delivery: Delivery) -> Delivery:
        if self.normalize is not None and len(delivery):
            rewards = self.normalize(
                delivery.envs, delivery.rewards, delivery.terminated | delivery.truncated
            )
            if not (
                isinstance(rewards, np.ndarray)
                and rewards.shape == delivery.rewards.shape
                and rewards.dtype.kind == "f"
                and math.isfinite(rewards.sum())
            ):
                refuse_rewards(f"normaliser {self.normalize!r}", "its call", rewards, delivery)
            delivery = replace(delivery, rewards=rewards.astype(np.float64, copy=False))
        if self.statistics is not None:  # what the learner receives
            self.statistics.deliver(delivery.rewards, delivery.envs)
        return delivery

    def _part(
        self, batch: Batch, cells: NDArray[np.intp], rewards: NDArray[np.float64], back: int
    ) -> Delivery:
        """The steps ``back`` … ``back - c + 1`` before each cell, with their rewards."""
        history = batch.history
        assert history.payloads is not None  # the recorder's history keeps them
        # The user's labeller returns here: one check of kind, shape and finiteness (a sum is
        # finite iff every entry is, unless it overflowed, which the exact check clears).
        if not (
            type(rewards) is np.ndarray
            and rewards.ndim == 2
            and rewards.dtype.kind == "f"
            and type(cells) is np.ndarray
            and cells.ndim == 1
            and rewards.shape[0] == cells.shape[0]
            and 1 <= rewards.shape[1] <= back + 1
            and (
                self._passes_env_rewards
                or math.isfinite(rewards.sum())
                or np.isfinite(rewards).all()
            )
            and (not cells.size or back <= batch.run[cells].min())
        ):
            refuse_label(self._who(), batch, cells, rewards, back, self._steps)
        envs = batch.env[cells]
        count = rewards.shape[1]
        cols = (batch.column[cells][:, None] - back + np.arange(count)) % history.capacity
        flags = []
        for ends in (batch.terminated[cells], batch.truncated[cells]):
            flag = np.zeros(rewards.shape, dtype=bool)
            if back == count - 1:  # the last labelled step is the cell's
                flag[:, -1] = ends
            flags.append(flag)
        if self.terminal_reward is not None and flags[0].any():
            rewards = np.where(flags[0], self.terminal_reward, rewards)
        return Delivery(
            np.repeat(envs, count),
            history.payloads[envs[:, None], cols].ravel(),
            rewards.ravel().astype(np.float64, copy=False),
            flags[0].ravel(),
            flags[1].ravel(),
        )

    def _signals(
        self, obs: ArrayLike | Mapping[str, ArrayLike], infos: Any, lead: tuple[int, ...]
    ) -> dict[str, NDArray[np.float64]]:
        signals = self.signal_map(obs, infos, self._names)
        self.check_ranks(signals, lead)
        return signals

    def check_ranks(
        self, signals: Mapping[str, NDArray[np.float64]], lead: tuple[int, ...]
    ) -> None:
        """Check that each signal has leading shape ``lead`` and the rank the spec reads it
        with (a vector for ``norm()`` or ``[i]``, else one number per step).

        Raises:
            SignalShapeError: a signal of another leading shape or rank.
        """
        vectors = self._vectors  # the others must be one number per step
        for name, value in signals.items():
            if value.shape[: len(lead)] != lead:
                raise SignalShapeError(
                    f"signal {name!r} has shape {value.shape}; leading shape {lead} (one row "
                    f"per sub-environment, num_envs={self.num_envs}) was expected"
                )
            source = self.signal_map.sources[name]
            if name in vectors and value.ndim == len(lead):
                raise SignalShapeError(
                    f"signal {name!r} is used as a vector by the spec (norm() or [i]), but the "
                    f"signal map gives it one value per step (source {source!r}); map it to a "
                    "slice or a list of indices"
                )
            if name not in vectors and value.ndim > len(lead):
                raise SignalShapeError(
                    f"signal {name!r} is used as a scalar by the spec, but the signal map gives "
                    f"it {value.shape[-1]} components per step (source {source!r}); map it to "
                    "one index, or use it as a vector in the spec (norm() or [i])"
                )

    def _per_step(
        self, value: ArrayLike, name: str, dtype: Any, shape: tuple[int, ...]
    ) -> NDArray[Any]:
        array = np.asarray(value, dtype=dtype)
        if array.shape == shape:
            return array
        if array.size == int(np.prod(shape)) and array.ndim <= 1:
            return array.reshape(shape)
        raise ShapingError(
            f"{name} needs one entry per sub-environment (num_envs={self.num_envs}) and step, "
            f"shape {shape}; received shape {np.shape(value)}"
        )


_PICKLED = {
    "shaper": "the shaper",
    "labeller": "the shaper's labeller",
    "normalize": "the normaliser",
    "_statistics": "the statistics",
}
