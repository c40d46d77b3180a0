"""On-policy delivery: an SB3 rollout buffer whose rewards are relabelled with a shaper's before
advantages are computed (:class:`STLRolloutBuffer`, :class:`STLDictRolloutBuffer`), and the
callback that feeds it what ``RolloutBuffer.add`` never sees (:class:`STLRolloutCallback`: the
next observation, the terminal observation, the infos).

For PPO, A2C::

    model = PPO("MlpPolicy", env, rollout_buffer_class=STLRolloutBuffer,
                rollout_buffer_kwargs=dict(shaper=shaper, signal_map=..., partial_length=100))
    model.learn(100_000, callback=STLRolloutCallback())
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from numpy.typing import NDArray
from stable_baselines3.common.buffers import DictRolloutBuffer, RolloutBuffer
from stable_baselines3.common.callbacks import BaseCallback

from stlreward.errors import CallOrderError, UsageError
from stlreward.integrations.sb3._observations import (
    copied,
    per_env,
    space_argument,
    stacked,
)
from stlreward.shaping import Delivery, PartialSignalRecorder, Shaper, SignalMap, SignalSource
from stlreward.shaping.normalize import RewardNormalizer

__all__ = ["STLDictRolloutBuffer", "STLRolloutBuffer", "STLRolloutCallback"]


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
        if cls is STLRolloutBuffer and isinstance(space_argument(args, kwargs), spaces.Dict):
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
        reached = per_env(next_obs, self.obs_shape)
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
            stacked(next_obs),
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
        next_obs = copied(new_obs if normalizer is None else normalizer.get_original_obs())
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
