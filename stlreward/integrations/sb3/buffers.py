"""Stable-Baselines3 buffers that hand learners BHNR reward vectors (or a baseline's rewards).

Off-policy (DQN, SAC, TD3, QR-DQN)::

    model = DQN("MlpPolicy", env, replay_buffer_class=STLReplayBuffer,
                replay_buffer_kwargs=dict(shaper=shaper, signal_map={"x": 0, "theta": 2},
                                          partial_length=15))

On-policy (PPO, A2C): the rollout buffer relabels rewards before advantages are computed, and
a callback feeds it what ``RolloutBuffer.add`` never sees (the next observation, the terminal
observation, the infos)::

    model = PPO("MlpPolicy", env, rollout_buffer_class=STLRolloutBuffer,
                rollout_buffer_kwargs=dict(shaper=shaper, signal_map=..., partial_length=100))
    model.learn(100_000, callback=STLRolloutCallback())

Both deliver exactly what :class:`~stlreward.shaping.PartialSignalRecorder` delivers: a step's
sample is the state its action reached (SB3's ``next_obs``, the real terminal observation at an
episode's end); slices of ``partial_length`` steps end early at episode ends; terminated and
truncated steps stay distinct (truncations keep bootstrapping); the shaper's
``terminal_reward`` applies to terminating steps.
"""

from __future__ import annotations

import pickle
from collections.abc import Mapping
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from numpy.typing import NDArray
from stable_baselines3.common.buffers import (
    DictReplayBuffer,
    DictRolloutBuffer,
    ReplayBuffer,
    RolloutBuffer,
)
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.type_aliases import DictReplayBufferSamples, ReplayBufferSamples
from stable_baselines3.common.vec_env import VecNormalize

from stlreward.errors import CallOrderError, SerializationError, ShapingError, UsageError
from stlreward.shaping import Delivery, PartialSignalRecorder, Shaper, SignalMap, SignalSource
from stlreward.shaping.normalize import RewardNormalizer

__all__ = [
    "STLDictReplayBuffer",
    "STLDictRolloutBuffer",
    "STLReplayBuffer",
    "STLRolloutBuffer",
    "STLRolloutCallback",
]


class STLReplayBuffer(ReplayBuffer):
    """A replay buffer whose transitions carry a shaper's rewards and are sampled once complete.

    Each added transition first holds a NaN reward and is never sampled; once its partial
    signal is complete (``partial_length`` steps, or its episode's end) every transition of the
    slice gets its own BHNR reward and can be sampled. The constructor keeps the signature
    ``OffPolicyAlgorithm._setup_model`` calls; the options come through
    ``replay_buffer_kwargs``. Given a ``Dict`` observation space (``MultiInputPolicy``) it
    builds a :class:`STLDictReplayBuffer`.

    Args:
        buffer_size, observation_space, action_space, device, n_envs, optimize_memory_usage,
            handle_timeout_termination: as for SB3's ``ReplayBuffer``.
        shaper: a :class:`~stlreward.shaping.BHNR`, a baseline of
            :mod:`stlreward.shaping.baselines`, or any :class:`~stlreward.shaping.Shaper`
            (docs/shaping.md, "Your own shaper").
        signal_map: signal names to observation indices, slices, ``(key, index)`` pairs of a
            dict observation, or ``f(obs, infos)``; signals are computed in batches of K steps,
            so a function receives observations of shape ``(K, n_envs, *obs_shape)`` and the
            list of the K steps' SB3 info lists. A ``Discrete`` observation is an array of
            shape ``(1,)``: index 0.
        partial_length: τ_p, the steps of a partial signal (BHNR, or a shaper labelling
            slices).
        sliding: the sliding variant of BHNR (or of a shaper labelling slices).
        normalize: rescales the shaper's rewards as they are delivered
            (:mod:`stlreward.shaping.normalize`).

    Raises:
        ShapingError: the buffer (per env) holds fewer than ``partial_length`` steps, a
            recorder option is invalid (see :class:`~stlreward.shaping.PartialSignalRecorder`),
            or the shaper or signal map cannot be pickled (``save_replay_buffer`` would fail).
        SignalShapeError: a signal map index or key is outside ``observation_space``, or a
            signal the spec uses as a scalar is mapped to a vector (or the reverse).

    Note:
        * Rewards are computed lazily, in vectorised batches: when a sample is drawn and at
          least ``partial_length`` transitions wait, when ``4 * partial_length`` wait, or on
          :meth:`update_rewards`. A transition becomes sampleable a few partial signals'
          lengths after it was added at most, and never before its slice ends.
        * A slice also ends where an environment's observations jump (the observation of a
          step is not the previous next observation, as when a new ``learn()`` resets the
          environment): its open transitions are rewarded then, as at a truncation. NaN entries
          equal NaN entries there, so a NaN the spec never reads is not a jump.
        * Sampled rewards are not normalised by a ``VecNormalize`` env: its statistics
          describe the environment's rewards, not the shaper's.
        * Sampling draws from NumPy's global generator, as SB3's buffers do, so
          ``model.set_random_seed`` keeps runs reproducible.

    Example:
        >>> import stlreward as sr
        >>> from stable_baselines3 import DQN
        >>> shaper = sr.BHNR("G(F(abs(x_dot) < 0.01) & abs(theta) < 2 deg & abs(x) < 0.5)",
        ...                  dt=0.02)
        >>> model = DQN("MlpPolicy", "CartPole-v1", learning_starts=50, buffer_size=1000,
        ...             policy_kwargs=dict(net_arch=[16]), replay_buffer_class=STLReplayBuffer,
        ...             replay_buffer_kwargs=dict(shaper=shaper, partial_length=15,
        ...                 signal_map={"x": 0, "x_dot": 1, "theta": 2}))
        >>> model = model.learn(100)
        >>> model.replay_buffer.size() == 100 and bool((model.replay_buffer.pending <= 14).all())
        True
    """

    def __new__(cls, *args: Any, **kwargs: Any) -> STLReplayBuffer:
        # SB3 passes the space second; pickle calls __new__ with no arguments at all.
        space = args[1] if len(args) > 1 else kwargs.get("observation_space")
        if cls is STLReplayBuffer and isinstance(space, spaces.Dict):
            cls = STLDictReplayBuffer
        return super().__new__(cls)

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Space[Any],
        action_space: spaces.Space[Any],
        device: th.device | str = "auto",
        n_envs: int = 1,
        optimize_memory_usage: bool = False,
        handle_timeout_termination: bool = True,
        *,
        shaper: Shaper,
        signal_map: SignalMap | Mapping[str, SignalSource] | None = None,
        partial_length: int | None = None,
        sliding: bool = False,
        normalize: RewardNormalizer | None = None,
    ) -> None:
        super().__init__(
            buffer_size,
            observation_space,
            action_space,
            device=device,
            n_envs=n_envs,
            optimize_memory_usage=optimize_memory_usage,
            handle_timeout_termination=handle_timeout_termination,
        )
        self.recorder = PartialSignalRecorder(
            shaper,
            signal_map,
            n_envs,
            partial_length=partial_length,
            sliding=sliding,
            normalize=normalize,
        )
        self.recorder.check_observation_shape(self.obs_shape)
        _check_picklable(self.recorder)
        if self.buffer_size <= self.recorder.max_delay:
            raise ShapingError(
                f"the replay buffer holds {self.buffer_size} steps per env, fewer than a "
                f"partial signal ({self.recorder.max_delay + 1}); raise buffer_size"
            )
        self.complete = np.zeros((self.buffer_size, self.n_envs), dtype=bool)
        # Transitions added but not yet handed to the recorder: (row, obs, next_obs, reward,
        # done, infos). They are rewarded in batches of at least a partial signal's length,
        # whose vectorised cost hardly depends on their size.
        self._waiting: list[tuple[Any, ...]] = []
        self._batch = self.recorder.max_delay + 1
        # Rewarded at the latest then, so that no row is overwritten before it has a reward.
        self._most_waiting = min(4 * self._batch, self.buffer_size - self.recorder.max_delay)
        self._any_complete = False
        self._last_next_obs: Any = None
        self._last_done = np.ones(self.n_envs, dtype=bool)

    @property
    def pending(self) -> NDArray[np.intp]:
        """Transitions per env whose partial signal is still open: shape ``(n_envs,)``."""
        self.update_rewards()
        return self.recorder.pending

    @property
    def ready(self) -> bool:
        """Whether any transition is complete, so that :meth:`sample` can draw a batch."""
        if not self._any_complete:
            self.update_rewards()
        return self._any_complete

    def add(
        self,
        obs: Any,
        next_obs: Any,
        action: NDArray[Any],
        reward: NDArray[Any],
        done: NDArray[Any],
        infos: list[dict[str, Any]],
    ) -> None:
        """Store a transition per env, as SB3 does; it is rewarded by :meth:`update_rewards`."""
        row = self.pos
        # Copies in SB3's per-env shape (a Discrete observation is (n_envs,): SB3 stores
        # (n_envs, 1)), taken first: DictReplayBuffer.add reshapes the caller's arrays.
        observed, reached = _per_env(obs, self.obs_shape), _per_env(next_obs, self.obs_shape)
        super().add(obs, next_obs, action, reward, done, infos)
        self.rewards[row] = np.nan  # a placeholder that shows if it is ever learned from
        self.complete[row] = False
        self._waiting.append((row, observed, reached, np.array(reward), np.array(done), infos))
        self._forget_overwritten()
        if len(self._waiting) >= self._most_waiting:
            self.update_rewards()

    def update_rewards(self) -> None:
        """Hand the transitions added since the last call to the recorder, in one batch, and
        store the rewards of every slice they complete (:meth:`sample` calls it)."""
        if not self._waiting:
            return
        rows, observed, reached, rewards, ended, infos = map(list, zip(*self._waiting, strict=True))
        self._waiting.clear()
        obs, next_obs = _stacked(observed), _stacked(reached)  # [K, n_envs, *obs_shape]
        dones = np.stack(ended).astype(bool).reshape(len(rows), self.n_envs)
        timeouts = dones & np.array(
            [[info.get("TimeLimit.truncated", False) for info in step] for step in infos],
            dtype=bool,
        ).reshape(dones.shape)
        # An observation that is not the previous next observation (a reset behind the
        # buffer's back, e.g. by a new learn()) ends the partial signals open before it.
        previous = _previous(next_obs, self._last_next_obs)
        ended_before = np.vstack([self._last_done[None], dones[:-1]])
        jumps = _differs(obs, previous, dones.shape) & ~ended_before
        start = 0
        for step in [*np.flatnonzero(jumps.any(axis=1)), len(rows)]:
            if step > start:
                delivery = self.recorder.add_steps(
                    _steps(next_obs, start, step),
                    (dones & ~timeouts)[start:step],
                    timeouts[start:step],
                    infos[start:step],
                    env_rewards=np.stack(rewards[start:step]),
                    payloads=np.array(rows[start:step]),
                )
                self._store(delivery)
            if step < len(rows):
                self._store(self.recorder.flush(np.flatnonzero(jumps[step]), end_episodes=True))
            start = step
        self._last_next_obs, self._last_done = _steps(next_obs, -1), dones[-1]

    def sample(self, batch_size: int, env: VecNormalize | None = None) -> Any:
        """A uniform batch of complete transitions.

        Raises:
            ShapingError: no transition is complete yet (the message says how late to start
                learning).
        """
        if len(self._waiting) >= self._batch or not self._any_complete:
            self.update_rewards()
        rows, envs = self._complete_indices(batch_size)
        return self._get_samples(rows, env, env_indices=envs)

    def _get_samples(
        self,
        batch_inds: NDArray[np.intp],
        env: VecNormalize | None = None,
        env_indices: NDArray[np.intp] | None = None,
    ) -> Any:
        # SB3's _get_samples draws the env of each row itself; ours must pick complete pairs.
        if env_indices is None:
            env_indices = np.random.randint(0, high=self.n_envs, size=(len(batch_inds),))
        if self.optimize_memory_usage:
            next_obs = self.observations[(batch_inds + 1) % self.buffer_size, env_indices, :]
        else:
            next_obs = self.next_observations[batch_inds, env_indices, :]
        data = (
            self._normalize_obs(self.observations[batch_inds, env_indices, :], env),
            self.actions[batch_inds, env_indices, :],
            self._normalize_obs(next_obs, env),
            *self._dones_and_rewards(batch_inds, env_indices),
        )
        return ReplayBufferSamples(*(self.to_torch(item) for item in data))  # type: ignore[arg-type]

    def _dones_and_rewards(
        self, rows: NDArray[np.intp], envs: NDArray[np.intp]
    ) -> tuple[NDArray[Any], NDArray[Any]]:
        dones = self.dones[rows, envs] * (1 - self.timeouts[rows, envs])
        return dones.reshape(-1, 1), self.rewards[rows, envs].reshape(-1, 1)

    def reset(self) -> None:
        """Empty the buffer and forget every partial signal."""
        super().reset()
        self.complete[:] = False
        self.recorder.reset()
        self._waiting.clear()
        self._any_complete = False
        self._last_next_obs = None
        self._last_done[:] = True

    def _complete_indices(self, batch_size: int) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        upper = self.buffer_size if self.full else self.pos
        rows = np.random.randint(0, max(upper, 1), size=batch_size)
        envs = np.random.randint(0, self.n_envs, size=batch_size)
        # Incomplete transitions are only the newest few partial signals' rows of each env,
        # so redrawing them (rejection sampling keeps the draw uniform) rarely takes long ...
        for _ in range(4):
            redo = ~self.complete[rows, envs]
            if not redo.any():
                return rows, envs
            rows[redo] = np.random.randint(0, max(upper, 1), size=int(redo.sum()))
            envs[redo] = np.random.randint(0, self.n_envs, size=int(redo.sum()))
        # ... except early on, when they can be most of the buffer: draw among complete ones.
        flat = np.flatnonzero(self.complete[:upper])
        if flat.size == 0:
            first = (self.recorder.max_delay + 1) * self.n_envs
            raise ShapingError(
                f"no transition of the {upper * self.n_envs} stored has a complete partial "
                f"signal yet. Start learning later: SB3 counts learning_starts in the steps of "
                f"all {self.n_envs} env(s), and the first partial signal is complete after "
                f"{self.recorder.max_delay + 1} steps of one, so learning_starts >= {first}. "
                "A model reloaded with load() starts from an empty buffer: load_replay_buffer() "
                "too, or use DoubleDQN, which waits for complete transitions"
            )
        rows, envs = np.divmod(flat[np.random.randint(0, flat.size, size=batch_size)], self.n_envs)
        return rows, envs

    def _store(self, delivery: Delivery) -> None:
        if len(delivery):
            rows = delivery.payloads.astype(np.intp)
            self.rewards[rows, delivery.envs] = delivery.rewards
            self.complete[rows, delivery.envs] = True
            self._any_complete = True
            self._forget_overwritten()

    def _forget_overwritten(self) -> None:
        if self.optimize_memory_usage:
            # Row `pos`'s observation slot already holds the newest next observation, so its
            # old transition is corrupt until the next add() replaces it (SB3 never samples
            # it either).
            self.complete[self.pos] = False


class STLDictReplayBuffer(STLReplayBuffer, DictReplayBuffer):
    """:class:`STLReplayBuffer` for ``Dict`` observation spaces (``MultiInputPolicy``).

    ``STLReplayBuffer`` builds one when given a ``Dict`` space, so ``replay_buffer_class=
    STLReplayBuffer`` serves both. Signal map sources address entries as ``(key, index)``
    pairs, e.g. ``{"pos": ("observation", slice(0, 3)), "goal": ("desired_goal",
    slice(None))}``; functions receive the dict of arrays. SB3's ``HerReplayBuffer`` is not
    supported (docs/shaping.md says why).

    Example:
        >>> import numpy as np, stlreward as sr
        >>> from gymnasium import spaces
        >>> space = spaces.Dict({"observation": spaces.Box(-1, 1, (3,)),
        ...                      "desired_goal": spaces.Box(-1, 1, (3,))})
        >>> buffer = STLReplayBuffer(
        ...     50, space, spaces.Discrete(2), partial_length=5,
        ...     shaper=sr.BHNR("G(norm(pos - goal) < 0.5)", "classical", terminal_reward=None),
        ...     signal_map={"pos": ("observation", slice(0, 3)),
        ...                 "goal": ("desired_goal", slice(None))})
        >>> type(buffer).__name__
        'STLDictReplayBuffer'
    """

    def _get_samples(
        self,
        batch_inds: NDArray[np.intp],
        env: VecNormalize | None = None,
        env_indices: NDArray[np.intp] | None = None,
    ) -> Any:
        if env_indices is None:
            env_indices = np.random.randint(0, high=self.n_envs, size=(len(batch_inds),))

        def tensors(observations: dict[str, NDArray[Any]]) -> dict[str, th.Tensor]:
            picked = {key: obs[batch_inds, env_indices] for key, obs in observations.items()}
            normalized = self._normalize_obs(picked, env)
            assert isinstance(normalized, dict)
            return {key: self.to_torch(obs) for key, obs in normalized.items()}

        dones, rewards = self._dones_and_rewards(batch_inds, env_indices)
        return DictReplayBufferSamples(
            observations=tensors(self.observations),
            actions=self.to_torch(self.actions[batch_inds, env_indices]),
            next_observations=tensors(self.next_observations),
            dones=self.to_torch(dones),
            rewards=self.to_torch(rewards),
        )


def _copied(obs: Any) -> Any:
    if isinstance(obs, dict):
        return {key: np.array(value) for key, value in obs.items()}
    return np.array(obs)


def _per_env(obs: Any, shape: Any) -> Any:
    """A copy of one step's observations in SB3's stored shape ``(n_envs, *obs_shape)``."""
    if isinstance(shape, dict):
        return {key: _per_env(obs[key], entry) for key, entry in shape.items()}
    array = np.array(obs)
    return array.reshape(-1, *shape)


def _stacked(items: list[Any]) -> Any:
    if isinstance(items[0], dict):
        return {key: np.stack([item[key] for item in items]) for key in items[0]}
    return np.stack(items)


def _steps(obs: Any, start: int, stop: int | None = None) -> Any:
    """Steps ``start:stop`` of a stack of observations (a dict: of each entry); with no
    ``stop``, step ``start`` alone."""
    where = start if stop is None else slice(start, stop)
    if isinstance(obs, dict):
        return {key: value[where] for key, value in obs.items()}
    return obs[where]


def _previous(next_obs: Any, last: Any) -> Any:
    """For each step of a stack, the next observation of the step before it."""
    if isinstance(next_obs, dict):
        lasts = dict.fromkeys(next_obs) if last is None else last
        return {key: _previous(value, lasts[key]) for key, value in next_obs.items()}
    first = next_obs[:1] if last is None else last[None]
    return np.concatenate([first, next_obs[:-1]])


def _differs(a: Any, b: Any, shape: tuple[int, ...]) -> NDArray[np.bool_]:
    """``(K, n_envs)``: where observations differ, NaN entries counting as equal to NaN."""
    if isinstance(a, dict):
        differs: NDArray[np.bool_] = np.logical_or.reduce(
            [_differs(a[key], b[key], shape) for key in a]
        )
        return differs
    unequal = a != b
    if np.issubdtype(a.dtype, np.inexact):
        unequal &= ~(np.isnan(a) & np.isnan(b))
    return np.asarray(unequal.reshape(*shape, -1).any(axis=-1))


def _check_picklable(recorder: PartialSignalRecorder) -> None:
    """Refuse now what ``save_replay_buffer`` would fail on half-way through its file."""
    try:
        pickle.dumps(recorder)
    except SerializationError as error:  # names the object that does not pickle
        raise ShapingError(
            f"{error}, so save_replay_buffer() would fail (functions, algebras and shapers are "
            "stored by value, lambdas and closures included, but not what they hold that no "
            "pickle stores, such as open files or locks)"
        ) from None
    except Exception as error:  # pickle raises PicklingError, TypeError, AttributeError, ...
        raise ShapingError(
            f"the recorder cannot be pickled ({type(error).__name__}: {error}), so "
            "save_replay_buffer() would fail"
        ) from None


class STLRolloutBuffer(RolloutBuffer):
    """A rollout buffer whose rewards are a shaper's, relabelled before GAE.

    Needs :class:`STLRolloutCallback` in ``learn(callback=...)``: ``RolloutBuffer.add`` never
    sees the next observation or the infos, so the callback records each step (at
    ``on_step``, which SB3 calls between ``env.step`` and ``add``).

    At ``compute_returns_and_advantage`` every step of the rollout gets its reward, in one
    batch for the whole rollout: slices end at episode ends
    and **at the end of the rollout** (a slice still open there is rewarded as a shorter
    partial signal, since advantages cannot wait for the next rollout; slices restart with
    each rollout, so a ``partial_length`` dividing ``n_steps`` keeps them full length, as the
    paper's PPO does with 100 and 100). SB3 adds ``gamma * V(terminal_obs)`` to the reward of
    truncated steps; that term is kept on top of the shaped reward.

    Args:
        buffer_size, observation_space, action_space, device, gae_lambda, gamma, n_envs: as for
            SB3's ``RolloutBuffer``.
        shaper, signal_map, partial_length, sliding: as for :class:`STLReplayBuffer`.

    Example:
        >>> import stlreward as sr
        >>> from stable_baselines3 import PPO
        >>> shaper = sr.BHNR("G(abs(theta) < 2 deg & abs(x) < 0.5)", dt=0.02)
        >>> model = PPO("MlpPolicy", "CartPole-v1", n_steps=32, batch_size=32, n_epochs=1,
        ...             policy_kwargs=dict(net_arch=[16]), rollout_buffer_class=STLRolloutBuffer,
        ...             rollout_buffer_kwargs=dict(shaper=shaper, partial_length=16,
        ...                                        signal_map={"x": 0, "theta": 2}))
        >>> model = model.learn(64, callback=STLRolloutCallback())
        >>> shaped = model.rollout_buffer.shaped_rewards  # filtering: in [0, 1]
        >>> shaped.shape, bool(((0 <= shaped) & (shaped <= 1)).all())
        ((32, 1), True)
    """

    def __new__(cls, *args: Any, **kwargs: Any) -> STLRolloutBuffer:
        space = args[1] if len(args) > 1 else kwargs.get("observation_space")
        if cls is STLRolloutBuffer and isinstance(space, spaces.Dict):
            cls = STLDictRolloutBuffer
        return super().__new__(cls)

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Space[Any],
        action_space: spaces.Space[Any],
        device: th.device | str = "auto",
        gae_lambda: float = 1,
        gamma: float = 0.99,
        n_envs: int = 1,
        *,
        shaper: Shaper,
        signal_map: SignalMap | Mapping[str, SignalSource] | None = None,
        partial_length: int | None = None,
        sliding: bool = False,
        normalize: RewardNormalizer | None = None,
    ) -> None:
        # Built first: RolloutBuffer.__init__ calls reset().
        self.recorder = PartialSignalRecorder(
            shaper,
            signal_map,
            n_envs,
            partial_length=partial_length,
            sliding=sliding,
            normalize=normalize,
        )
        super().__init__(
            buffer_size,
            observation_space,
            action_space,
            device=device,
            gae_lambda=gae_lambda,
            gamma=gamma,
            n_envs=n_envs,
        )
        self.recorder.check_observation_shape(self.obs_shape)

    def reset(self) -> None:
        super().reset()
        self.env_rewards = np.zeros((self.buffer_size, self.n_envs), dtype=np.float32)
        self.shaped_rewards = np.full((self.buffer_size, self.n_envs), np.nan, dtype=np.float32)
        self._recorded: list[tuple[Any, ...]] = []

    def record(
        self,
        next_obs: NDArray[Any],
        rewards: NDArray[Any],
        terminated: NDArray[np.bool_],
        truncated: NDArray[np.bool_],
        infos: list[dict[str, Any]],
    ) -> None:
        """Record the step about to be added (called by :class:`STLRolloutCallback`).

        Args:
            next_obs: the states the actions reached (terminal observations at episode ends).
            rewards: the environment's rewards, before SB3 adds any bootstrap.
            terminated, truncated: ``(n_envs,)`` how each step ended its episode, if it did.
            infos: SB3's per-env info dicts, for the signal map's functions.
        """
        if len(self._recorded) != self.pos:
            raise CallOrderError(
                f"STLRolloutBuffer recorded {len(self._recorded)} steps but holds {self.pos}: "
                "call record() once per step, before add() (STLRolloutCallback does)"
            )
        reached = _per_env(next_obs, self.obs_shape)
        env_rewards = np.array(rewards, dtype=np.float32)
        self._recorded.append((reached, env_rewards, terminated, truncated, infos))

    def compute_returns_and_advantage(self, last_values: th.Tensor, dones: NDArray[Any]) -> None:
        """Reward every step of the rollout in one batch (closing open slices), then SB3's GAE.

        Raises:
            CallOrderError: steps were added without being recorded (no STLRolloutCallback).
        """
        if len(self._recorded) != self.buffer_size:
            raise CallOrderError(
                f"STLRolloutBuffer recorded {len(self._recorded)} of {self.buffer_size} steps: "
                "pass callback=STLRolloutCallback() to learn()"
            )
        columns = zip(*self._recorded, strict=True)
        next_obs, env_rewards, terminated, truncated, infos = map(list, columns)
        self.env_rewards = np.stack(env_rewards)
        delivery = self.recorder.add_steps(
            _stacked(next_obs),
            np.stack(terminated),
            np.stack(truncated),
            infos,
            env_rewards=self.env_rewards,
            payloads=np.arange(self.buffer_size),
        )
        self._store(delivery)
        self._store(self.recorder.flush())
        # collect_rollouts added gamma * V(terminal_obs) to truncated steps' rewards: keep it.
        self.rewards = self.shaped_rewards + (self.rewards - self.env_rewards)
        super().compute_returns_and_advantage(last_values, dones)

    def _store(self, delivery: Delivery) -> None:
        if len(delivery):
            self.shaped_rewards[delivery.payloads.astype(np.intp), delivery.envs] = delivery.rewards


class STLDictRolloutBuffer(STLRolloutBuffer, DictRolloutBuffer):
    """:class:`STLRolloutBuffer` for ``Dict`` observation spaces (``MultiInputPolicy``).

    ``STLRolloutBuffer`` builds one when given a ``Dict`` space; signal map sources address
    entries as ``(key, index)`` pairs (see :class:`STLDictReplayBuffer`).
    """


class STLRolloutCallback(BaseCallback):
    """Feeds :class:`STLRolloutBuffer` each step's next observation, rewards, ends and infos.

    Pass it to ``learn(callback=...)`` of an on-policy model built with
    ``rollout_buffer_class=STLRolloutBuffer``. Each ``learn()`` starts new partial signals and
    episode histories (it may reset the environment).

    Raises:
        UsageError: the model's rollout buffer is not an STLRolloutBuffer.
    """

    def _init_callback(self) -> None:
        buffer = getattr(self.model, "rollout_buffer", None)
        if not isinstance(buffer, STLRolloutBuffer):
            raise UsageError(
                "STLRolloutCallback needs a model built with "
                f"rollout_buffer_class=STLRolloutBuffer, received {type(buffer).__name__}"
            )
        self.buffer = buffer

    def _on_training_start(self) -> None:
        self.buffer.recorder.flush(end_episodes=True)

    def _on_step(self) -> bool:
        self.buffer.record(*self._transition())
        return True

    def _transition(self) -> tuple[Any, ...]:
        """(next_obs, rewards, terminated, truncated, infos), as ``record`` takes them."""
        # Reads OnPolicyAlgorithm.collect_rollouts' locals: new_obs, rewards (still without the
        # truncation bootstrap: on_step runs before it is added), dones and infos.
        new_obs, rewards = self.locals["new_obs"], self.locals["rewards"]
        dones, infos = self.locals["dones"], self.locals["infos"]
        normalizer = self.model.get_vec_normalize_env()
        next_obs = _copied(new_obs if normalizer is None else normalizer.get_original_obs())
        for i in np.flatnonzero(dones):
            terminal = infos[i].get("terminal_observation")
            if terminal is not None and normalizer is not None:
                terminal = normalizer.unnormalize_obs(terminal)
            if isinstance(next_obs, dict) and terminal is not None:
                for key, entry in next_obs.items():
                    entry[i] = terminal[key]
            elif terminal is not None:
                next_obs[i] = terminal
        terminated, truncated = _terminations(dones, infos)
        return next_obs, np.array(rewards, dtype=np.float32), terminated, truncated, infos


def _terminations(
    dones: NDArray[Any], infos: list[dict[str, Any]]
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """Split SB3's ``dones`` into terminations and truncations (``TimeLimit.truncated``)."""
    done = np.asarray(dones, dtype=bool).reshape(-1)
    if not done.any():
        return done, done
    truncated = done & np.array([info.get("TimeLimit.truncated", False) for info in infos])
    return done & ~truncated, truncated
