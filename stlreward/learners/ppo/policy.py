"""The agents' Gaussian actor-critics (:class:`BatchedActorCritic`) and what they see of an
observation: the log-density of their actions and SB3's ``VecNormalize`` standardisation."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import torch
from numpy.typing import NDArray

from stlreward.learners.batched import BatchedMLP, LearnerError, derived_seeds
from stlreward.learners.ppo.settings import PPOSettings

__all__ = ["BatchedActorCritic", "log_prob", "obs_scale", "standardized"]

_LOG_SQRT_2PI = math.log(math.sqrt(2 * math.pi))


class BatchedActorCritic(torch.nn.Module):
    """S Gaussian actor-critics: SB3's ``ActorCriticPolicy`` (separate networks) per agent.

    Args:
        obs_dim: observation size.
        action_dim: action size.
        seeds: one per agent; agent k's initial weights depend on ``seeds[k]`` only.
        settings: the layer widths and ``log_std_init``.

    Attributes:
        pi: the mean networks, ``(S, B, obs_dim)`` to ``(S, B, action_dim)``.
        vf: the value networks, ``(S, B, obs_dim)`` to ``(S, B, 1)``.
        log_std: shape ``(S, 1, action_dim)``.
    """

    def __init__(
        self, obs_dim: int, action_dim: int, seeds: Sequence[int], settings: PPOSettings
    ) -> None:
        super().__init__()
        pi_seeds, vf_seeds = zip(*(derived_seeds(seed, 2) for seed in seeds), strict=True)
        root2 = math.sqrt(2)
        seen = [i for i in range(obs_dim) if i not in settings.policy_ignores]
        if len(seen) + len(settings.policy_ignores) != obs_dim or not seen:
            raise LearnerError(
                f"policy_ignores {settings.policy_ignores} must name some but not all of the "
                f"observation's {obs_dim} features (indices 0 … {obs_dim - 1})"
            )
        # None when the policy sees everything: the common case skips an index_select.
        self.policy_features = torch.tensor(seen) if settings.policy_ignores else None
        self.pi = BatchedMLP(
            [len(seen), *settings.pi_arch, action_dim],
            pi_seeds,
            torch.tanh,
            gains=[root2] * len(settings.pi_arch) + [0.01],
        )
        self.vf = BatchedMLP(
            [obs_dim, *settings.vf_arch, 1],
            vf_seeds,
            torch.tanh,
            gains=[root2] * len(settings.vf_arch) + [1.0],
        )
        self.log_std = torch.nn.Parameter(
            torch.full((len(seeds), 1, action_dim), float(settings.log_std_init))
        )

    def values(self, obs: torch.Tensor) -> torch.Tensor:
        """V(obs): ``(S, B, obs_dim)`` to ``(S, B)``."""
        values: torch.Tensor = self.vf(obs)[..., 0]
        return values

    def evaluate(
        self, obs: torch.Tensor, actions: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Values ``(S, B)``, log-probabilities of ``actions`` ``(S, B)``, entropies ``(S, 1)``.

        The formulas of ``torch.distributions.Normal`` that SB3's DiagGaussianDistribution uses,
        summed over the action's components.
        """
        mean, std = self.distribution(obs)
        entropy = (0.5 + _LOG_SQRT_2PI + std[:, :1].log()).sum(-1)
        return self.values(obs), log_prob(actions, mean, std), entropy

    def distribution(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The policy's Gaussian at ``obs`` ``(S, B, obs_dim)``: mean and std ``(S, B, A)``."""
        mean = self.pi(self._policy_view(obs))
        return mean, torch.ones_like(mean) * self.log_std.exp()

    def sample(self, obs: torch.Tensor, deterministic: bool) -> torch.Tensor:
        """Actions at ``obs``: the mean, or a draw from torch's global generator of each step's
        Gaussian."""
        if deterministic:
            actions: torch.Tensor = self.pi(self._policy_view(obs))
            return actions
        mean, std = self.distribution(obs)
        return mean + torch.randn_like(mean) * std

    def _policy_view(self, obs: torch.Tensor) -> torch.Tensor:
        """The features of ``obs`` the mean network sees (all but ``policy_ignores``)."""
        if self.policy_features is None:
            return obs
        return obs.index_select(-1, self.policy_features)


def log_prob(actions: torch.Tensor, mean: torch.Tensor, std: torch.Tensor) -> torch.Tensor:
    """Log-density of a diagonal Gaussian, summed over the last axis (``Normal.log_prob``)."""
    log_density = -((actions - mean) ** 2) / (2 * std**2) - std.log() - _LOG_SQRT_2PI
    return log_density.sum(-1)


def obs_scale(
    mean: NDArray[np.float64],
    var: NDArray[np.float64],
    fixed: Sequence[tuple[int, float]] = (),
) -> tuple[torch.Tensor, ...]:
    """Running observation statistics as the ``(mean, std)`` tensors that standardise, with the
    ``fixed`` features' ``(index, scale)`` in place of theirs (features on the last axis)."""
    centre = mean.astype(np.float32)
    std = np.sqrt(var + 1e-8).astype(np.float32)
    for index, scale in fixed:
        centre[..., index], std[..., index] = 0.0, scale
    return torch.from_numpy(centre), torch.from_numpy(std)


def standardized(obs: torch.Tensor, scale: Sequence[torch.Tensor]) -> torch.Tensor:
    """SB3's ``VecNormalize`` of observations: ``clip((obs − mean) / std, ±10)``."""
    mean, std = scale
    return torch.clamp((obs - mean) / std, -10.0, 10.0)
