"""Off-policy delivery: SB3 replay buffers whose transitions carry a shaper's rewards and are
sampled only once those are known (:class:`STLReplayBuffer`, :class:`STLDictReplayBuffer`).

For DQN, SAC, TD3, QR-DQN::

    model = DQN("MlpPolicy", env, replay_buffer_class=STLReplayBuffer,
                replay_buffer_kwargs=dict(shaper=shaper, signal_map={"x": 0, "theta": 2},
                                          partial_length=15))
"""

from __future__ import annotations

import pickle
from collections.abc import Mapping
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from numpy.typing import NDArray
from stable_baselines3.common.buffers import DictReplayBuffer, ReplayBuffer
from stable_baselines3.common.type_aliases import DictReplayBufferSamples, ReplayBufferSamples
from stable_baselines3.common.vec_env import VecNormalize

from stlreward.errors import SerializationError, ShapingError
from stlreward.integrations.sb3._observations import (
    differs,
    per_env,
    preceding,
    space_argument,
    stacked,
    steps_of,
)
from stlreward.shaping import Delivery, PartialSignalRecorder, Shaper, SignalMap, SignalSource
from stlreward.shaping.normalize import RewardNormalizer

__all__ = ["STLDictReplayBuffer", "STLReplayBuffer"]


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
        if cls is STLReplayBuffer and isinstance(space_argument(args, kwargs), spaces.Dict):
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
        observed, reached = per_env(obs, self.obs_shape), per_env(next_obs, self.obs_shape)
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
        obs, next_obs = stacked(observed), stacked(reached)  # [K, n_envs, *obs_shape]
        dones = np.stack(ended).astype(bool).reshape(len(rows), self.n_envs)
        timeouts = dones & np.array(
            [[info.get("TimeLimit.truncated", False) for info in step] for step in infos],
            dtype=bool,
        ).reshape(dones.shape)
        # An observation that is not the previous next observation (a reset behind the
        # buffer's back, e.g. by a new learn()) ends the partial signals open before it.
        previous = preceding(next_obs, self._last_next_obs)
        ended_before = np.vstack([self._last_done[None], dones[:-1]])
        jumps = differs(obs, previous, dones.shape) & ~ended_before
        start = 0
        for step in [*np.flatnonzero(jumps.any(axis=1)), len(rows)]:
            if step > start:
                delivery = self.recorder.add_steps(
                    steps_of(next_obs, start, step),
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
        self._last_next_obs, self._last_done = steps_of(next_obs, -1), dones[-1]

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
