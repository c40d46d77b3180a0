"""What a :class:`~stlreward.learners.ppo.PPOTrainer` collects and hands out: a rollout of
every agent (:class:`Rollout`) with its GAE(λ) advantages (:func:`compute_gae`), and the records
of rollouts, updates and episodes that training logs read."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch
from numpy.typing import NDArray

__all__ = ["EpisodeRecord", "Rollout", "RolloutRecord", "UpdateStats", "compute_gae"]


class Rollout(NamedTuple):
    """One rollout of every agent; tensors are ``(n_steps, S, n_envs, ...)``.

    Attributes:
        obs: observations the actions were taken in, ``(T, S, n, obs_dim)``.
        actions: the unclipped Gaussian samples, ``(T, S, n, action_dim)``.
        log_probs: their log-probabilities, ``(T, S, n)``.
        values: V(obs), ``(T, S, n)``.
        advantages: GAE(λ), ``(T, S, n)``.
        returns: ``advantages + values``, ``(T, S, n)``.
        rewards: what GAE used: shaped rewards plus the truncation bootstrap, ``(T, S, n)``.
        shaped_rewards: the shaper's rewards, ``(T, S, n)``.
        env_rewards: the environment's rewards, ``(T, S, n)``.
        next_obs: the states the actions reached (terminal observations at episode ends),
            NumPy ``(T, S · n, obs_dim)``, as the recorder got them.
        episode_starts: the step is an episode's first, ``(T, S, n)``.
    """

    obs: torch.Tensor
    actions: torch.Tensor
    log_probs: torch.Tensor
    values: torch.Tensor
    advantages: torch.Tensor
    returns: torch.Tensor
    rewards: torch.Tensor
    shaped_rewards: torch.Tensor
    env_rewards: torch.Tensor
    next_obs: NDArray[np.float32]
    episode_starts: torch.Tensor


def compute_gae(
    rewards: NDArray[np.float32],
    values: NDArray[np.float32],
    episode_starts: NDArray[np.float32],
    last_values: NDArray[np.float32],
    last_dones: NDArray[np.float32],
    gamma: float,
    gae_lambda: float,
) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """GAE(λ) advantages and TD(λ) returns (SB3's ``compute_returns_and_advantage``).

    Arrays are ``(T, *envs)``; an episode start at t + 1 (or a done after the last step) cuts
    the bootstrap from step t. Truncations are cut too: their bootstrap is in their reward.

    Args:
        rewards, values, episode_starts: per step, shape ``(T, *envs)``.
        last_values: V of the observation after the last step, ``(*envs)``.
        last_dones: the last step ended its episode, ``(*envs)``.

    Returns:
        ``(advantages, returns)``, each of shape ``(T, *envs)``, float32.

    Example:
        >>> one = np.ones((2, 1), dtype=np.float32)
        >>> adv, ret = compute_gae(one, 0 * one, 0 * one, one[0], 0 * one[0], 0.5, 1.0)
        >>> ret[:, 0].tolist()   # 1 + 0.5 * (1 + 0.5 * V = 1)
        [1.75, 1.5]
    """
    advantages = np.zeros_like(rewards, dtype=np.float32)
    last_gae = np.zeros_like(last_values, dtype=np.float32)
    for step in reversed(range(len(rewards))):
        if step == len(rewards) - 1:
            not_done, next_values = 1.0 - last_dones.astype(np.float32), last_values
        else:
            not_done, next_values = 1.0 - episode_starts[step + 1], values[step + 1]
        delta = rewards[step] + gamma * next_values * not_done - values[step]
        last_gae = delta + gamma * gae_lambda * not_done * last_gae
        advantages[step] = last_gae
    return advantages, advantages + values


class UpdateStats(NamedTuple):
    """Per-agent means over an update's minibatches (SB3's ``train/*`` logs), each ``(S,)``.

    As SB3 logs them: ``approx_kl`` is the mean over the last epoch, ``loss`` the last
    minibatch's total loss. ``minibatches`` counts the minibatches each agent stepped on (fewer
    where ``target_kl`` stopped it; SB3's logs also count the one that triggered the stop).
    """

    policy_gradient_loss: NDArray[np.float64]
    value_loss: NDArray[np.float64]
    entropy_loss: NDArray[np.float64]
    approx_kl: NDArray[np.float64]
    clip_fraction: NDArray[np.float64]
    loss: NDArray[np.float64]
    minibatches: NDArray[np.int64]


class EpisodeRecord(NamedTuple):
    """A finished training episode: its agent, the agent's env steps then, length, env return."""

    agent: int
    step: int
    length: int
    env_return: float


class RolloutRecord(NamedTuple):
    """A rollout's mean reward per step for each agent, ``(S,)``: the shaper's and the env's."""

    step: int
    reward: NDArray[np.float64]
    env_reward: NDArray[np.float64]
