"""Deliver a shaper's per-step rewards to any learner, once each step's partial signal is complete.

A :class:`PartialSignalRecorder` is fed one transition per sub-environment per step and hands
back the transitions whose rewards are now known. It keeps one partial signal per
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

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stlreward.errors import SignalShapeError
from stlreward.shaping._history import History, Labeller, Labels, by_length
from stlreward.shaping.baselines import CausalShaper
from stlreward.shaping.bhnr import BHNR
from stlreward.shaping.signals import SignalMap, SignalSource

__all__ = ["Delivery", "PartialSignalRecorder", "ShapedStep"]

Shaper = BHNR | CausalShaper


class ShapedStep(NamedTuple):
    """One delivered step: its sub-environment, the caller's payload, its reward and flags."""

    env: int
    payload: Any
    reward: float
    terminated: bool
    truncated: bool


@dataclass(frozen=True)
class Delivery:
    """Steps whose rewards became known, as arrays of one entry per step (iterate for
    :class:`ShapedStep` tuples). Steps of one sub-environment come oldest first."""

    envs: NDArray[np.intp]
    payloads: NDArray[np.object_]
    rewards: NDArray[np.float64]
    terminated: NDArray[np.bool_]
    truncated: NDArray[np.bool_]

    def __len__(self) -> int:
        return len(self.envs)

    def __iter__(self) -> Iterator[ShapedStep]:
        for i in range(len(self.envs)):
            yield ShapedStep(
                int(self.envs[i]),
                self.payloads[i],
                float(self.rewards[i]),
                bool(self.terminated[i]),
                bool(self.truncated[i]),
            )


class PartialSignalRecorder:
    """Per-step rewards of ``shaper``, delivered once each step's partial signal is complete.

    Args:
        shaper: a :class:`~stlreward.shaping.BHNR`, or a baseline from
            :mod:`stlreward.shaping.baselines`.
        signal_map: a :class:`~stlreward.shaping.SignalMap` or the mapping to build one from
            (None for shapers that read no signal, such as EnvReward).
        num_envs: sub-environments; each keeps its own partial signal.
        partial_length: τ_p, the steps of a partial signal (BHNR only; the paper's cart-pole
            uses 15). Ignored by baselines.
        sliding: the sliding variant (BHNR only): each step sees the τ_p steps that follow it.

    Raises:
        MissingSignalError: the map lacks a signal the spec reads.
        ValueError: ``partial_length`` missing or not positive for BHNR, ``sliding`` with a
            baseline, or ``num_envs`` < 1.
        SemanticsError: the shaper's ``terminal_reward="worst"`` under semantics unbounded below.
        TypeError: ``shaper`` is not a shaper.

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
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, received {num_envs!r}")
        self.shaper = shaper
        self.labeller: Labeller = _labeller(shaper, partial_length, sliding)
        self.signal_map = SignalMap({} if signal_map is None else signal_map)
        self.signal_map.require(shaper.signals)
        self.num_envs = int(num_envs)
        self.partial_length = partial_length
        self.sliding = sliding
        self.terminal_reward = shaper.resolve_terminal_reward()
        self.reset()

    @property
    def max_delay(self) -> int:
        """The most steps a step waits for its reward (τ_p − 1 for BHNR, 0 for baselines)."""
        return self.labeller.max_delay

    @property
    def pending(self) -> NDArray[np.intp]:
        """Steps recorded but not yet delivered, per sub-environment: shape ``(num_envs,)``."""
        return self._history.open.copy()

    def reset(self) -> None:
        """Forget every partial signal and episode history."""
        self._history = History(self.num_envs, self.labeller.memory)
        self._steps = np.zeros(self.num_envs, dtype=np.int64)

    def add(
        self,
        next_obs: ArrayLike,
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
            infos: passed to the signal map's functions.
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
            ValueError: flags or rewards do not have ``num_envs`` entries, or EnvReward gets no
                ``env_rewards``.
        """
        history = self._history
        done_term = self._per_env(terminated, "terminated", bool)
        done_trunc = self._per_env(truncated, "truncated", bool)
        samples = self.signal_map(next_obs, infos, self.shaper.signals)
        for name, sample in samples.items():
            if sample.shape[:1] != (self.num_envs,):
                raise SignalShapeError(
                    f"signal {name!r} has shape {sample.shape}; one row per sub-environment "
                    f"(num_envs={self.num_envs}) was expected"
                )
        if getattr(self.shaper, "needs_env_rewards", False):
            if env_rewards is None:
                raise ValueError(f"{self.shaper!r} needs env_rewards, the environment's rewards")
            history.env_rewards = self._per_env(env_rewards, "env_rewards", np.float64)
        ended = done_term | done_trunc
        envs = None
        if active is not None:
            stepped = self._per_env(active, "active", bool)
            envs = np.flatnonzero(stepped)
            ended &= stepped
        history.append(envs, samples, self._payloads(payloads))
        self._steps[slice(None) if envs is None else envs] += 1
        if not ended.any():
            return self._deliver()
        history.cut[:] = history.episode_end[:] = ended
        history.any_cut = True
        delivery = self._deliver(done_term & ended, done_trunc & ended)
        history.end_episodes(np.flatnonzero(ended))
        history.cut[:] = history.episode_end[:] = False
        history.any_cut = False
        return delivery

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
        mask = np.zeros(self.num_envs, dtype=bool)
        mask[slice(None) if envs is None else np.asarray(envs, dtype=np.intp)] = True
        history.cut[:] = mask
        history.any_cut = True
        delivery = self._deliver()
        if end_episodes:
            history.end_episodes(np.flatnonzero(mask))
        history.cut[:] = False
        history.any_cut = False
        return delivery

    def _deliver(
        self,
        terminated: NDArray[np.bool_] | None = None,
        truncated: NDArray[np.bool_] | None = None,
    ) -> Delivery:
        """Reward the complete steps; ``terminated``/``truncated`` flag newest steps that end
        their episodes (only the newest step of a sub-environment can)."""
        history = self._history
        # Collect every label before moving the open counts the labeller reads.
        labels = list(self.labeller.label(history))
        if not labels:
            return _EMPTY
        parts = []
        for envs, rewards in labels:
            count = rewards.shape[1]
            cols = history.columns(envs, history.open[envs], count)
            flags = []
            for ends in (terminated, truncated):
                flag = np.zeros(rewards.shape, dtype=bool)
                if ends is not None:  # the last step of a group is the newest if none stays open
                    flag[:, -1] = ends[envs] & (history.open[envs] == count)
                flags.append(flag)
            if self.terminal_reward is not None and flags[0].any():
                rewards = np.where(flags[0], self.terminal_reward, rewards)
            parts.append((
                np.repeat(envs, count),
                history.payloads[envs[:, None], cols].ravel(),
                rewards.ravel().astype(np.float64, copy=False),
                flags[0].ravel(),
                flags[1].ravel(),
            ))  # fmt: skip
            history.open[envs] -= count
        assert not (history.any_cut and history.open[history.cut].any()), "a cut left steps open"
        if len(parts) == 1:
            return Delivery(*parts[0])
        return Delivery(*(np.concatenate(column) for column in zip(*parts, strict=True)))

    def _per_env(self, value: ArrayLike, name: str, dtype: Any) -> NDArray[Any]:
        array = np.asarray(value, dtype=dtype)
        if array.shape == (self.num_envs,):
            return array
        array = array.reshape(-1)
        if array.shape != (self.num_envs,):
            raise ValueError(
                f"{name} needs one entry per sub-environment (num_envs={self.num_envs}), "
                f"received shape {np.shape(value)}"
            )
        return array

    def _payloads(self, payloads: Sequence[Any] | Any) -> NDArray[np.object_] | Any:
        """An object array of one payload per sub-environment, or one payload for all."""
        if payloads is None:
            payloads = self._steps.tolist()
        elif not isinstance(payloads, Sequence | np.ndarray) or isinstance(payloads, str):
            return payloads
        if len(payloads) != self.num_envs:
            raise ValueError(
                f"payloads needs one entry per sub-environment (num_envs={self.num_envs}), "
                f"received {len(payloads)}"
            )
        out = np.empty(self.num_envs, dtype=object)
        for i, payload in enumerate(payloads):  # element-wise: tuples must stay objects
            out[i] = payload
        return out


_EMPTY = Delivery(
    np.zeros(0, dtype=np.intp),
    np.zeros(0, dtype=object),
    np.zeros(0),
    np.zeros(0, dtype=bool),
    np.zeros(0, dtype=bool),
)


class _Slices:
    """BHNR on consecutive slices of ``length`` steps: a slice is rewarded when it ends."""

    def __init__(self, shaper: BHNR, length: int) -> None:
        self.shaper = shaper
        self.length = length
        self.memory = length
        self.max_delay = length - 1

    def label(self, history: History) -> Labels:
        open_ = history.open
        if history.any_cut:
            yield from self._whole_open(history, (open_ == self.length) | (history.cut & (open_ > 0)))
        elif open_.max() == self.length:
            yield from self._whole_open(history, open_ == self.length)

    def _whole_open(self, history: History, due: NDArray[np.bool_]) -> Labels:
        """Every open step of the ``due`` sub-environments, from one window of its open steps."""
        envs = np.flatnonzero(due)
        for length, group in by_length(envs, history.open[envs]):
            yield group, self.shaper.rewards(history.window(group, length))


class _Sliding(_Slices):
    """BHNR on a window of ``length`` steps ahead of each step, cut at the episode's end."""

    def label(self, history: History) -> Labels:
        if history.open.max() == self.length:
            full = np.flatnonzero((history.open == self.length) & ~history.cut)
            if full.size:
                yield full, self.shaper.rewards(history.window(full, self.length))[:, :1]
        if history.any_cut:
            yield from self._whole_open(history, history.cut & (history.open > 0))


def _labeller(shaper: Shaper, partial_length: int | None, sliding: bool) -> Labeller:
    if isinstance(shaper, CausalShaper):
        if sliding:
            raise ValueError(
                f"sliding=True is a BHNR option; {shaper!r} rewards each step on arrival"
            )
        return shaper
    if isinstance(shaper, BHNR):
        if (
            isinstance(partial_length, bool)
            or not isinstance(partial_length, int | np.integer)
            or partial_length < 1
        ):
            raise ValueError(
                "BHNR delivery needs partial_length, the paper's τ_p: a positive number of "
                f"steps (its cart-pole uses 15), received {partial_length!r}"
            )
        return (_Sliding if sliding else _Slices)(shaper, int(partial_length))
    raise TypeError(
        "shaper must be a BHNR or a baseline of stlreward.shaping.baselines, received "
        f"{type(shaper).__name__}"
    )
