"""What one PPO agent is configured by: :class:`PPOSettings`, checked when it is made.

The field names are those of the run configs and saved agents that hold them
(:meth:`~stlreward.learners.ppo.PPOAgent.save`); renaming one breaks reading those.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass

from stlreward.learners.batched import EnvSeeding, LearnerError

__all__ = ["PPOSettings"]


@dataclass(frozen=True)
class PPOSettings:
    """One agent's PPO hyperparameters; the defaults are SB3's ``PPO`` and ``MlpPolicy``'s."""

    learning_rate: float = 3e-4
    """Adam's step size (at the start, if ``learning_rate_end`` is set)"""
    learning_rate_end: float | None = None
    """None: a constant step size; a value: the step size goes linearly from
    ``learning_rate`` to this over the trainer's ``total_timesteps`` (SB3's linear schedule of
    ``progress_remaining``, read before each update; 0 is CleanRL's ``anneal_lr``)"""
    n_envs: int = 1
    """sub-environments per agent"""
    n_steps: int = 2048
    """rollout length per sub-environment: ``n_envs · n_steps`` steps per update"""
    batch_size: int = 64
    """minibatch size; a rollout not divisible by it ends each epoch with a smaller one"""
    n_epochs: int = 10
    """passes over each rollout"""
    gamma: float = 0.99
    """discount factor"""
    gae_lambda: float = 0.95
    """GAE's λ"""
    clip_range: float = 0.2
    """PPO's ratio clip ε"""
    clip_range_vf: float | None = None
    """clip of the value change per update (None: no clip; depends on the reward scale)"""
    normalize_advantage: bool = True
    """normalise the advantages of each minibatch (of more than one step)"""
    normalize_observations: bool = False
    """what SB3's ``VecNormalize(norm_obs=True, norm_reward=False)`` does: the policy sees
    ``clip((obs − mean) / sqrt(var + 1e-8), ±10)``, with each agent's running mean and variance
    over every observation its sub-environments returned (the shaper still reads the raw
    observations, so STL signals keep their physical units)"""
    ent_coef: float = 0.0
    """entropy coefficient"""
    vf_coef: float = 0.5
    """value loss coefficient"""
    max_grad_norm: float = 0.5
    """each agent's gradient is clipped to this norm"""
    target_kl: float | None = None
    """stop an agent's update once its approximate KL exceeds 1.5 × this (None: never)"""
    log_std_init: float = 0.0
    """initial log standard deviation of the Gaussian policy"""
    pi_arch: tuple[int, ...] = (64, 64)
    """hidden layers of the policy's tanh MLP"""
    vf_arch: tuple[int, ...] = (64, 64)
    """hidden layers of the value's tanh MLP"""
    policy_ignores: tuple[int, ...] = ()
    """observation features (indices) the policy's mean network never sees;
    the value network sees every feature (an asymmetric actor-critic, as in Pinto et al.
    2018, when set). E.g. coordinates a task's dynamics do not depend on, so that the policy
    cannot make its actions depend on them"""
    fixed_scales: tuple[tuple[int, float], ...] = ()
    """``(index, scale)`` pairs: observation features that ``normalize_observations`` divides
    by a fixed scale (mean 0) instead of standardising them by their running statistics. For
    features of a known range that are 0 on most steps (an integral that only runs near a set
    point): their running std would be set by those steps, and the rare non-zero values would
    reach the network at the clip of ± 10"""
    adam_eps: float = 1e-5
    """Adam's ε (SB3 sets 1e-5 for its actor-critic policies)"""
    env_seeding: EnvSeeding = "independent"
    """how agent k's sub-environments are seeded from ``seeds[k]``
    (:func:`~stlreward.learners.batched.sub_env_seeds`): streams of their own, or SB3's
    ``make_vec_env`` offsets ``seeds[k] + j`` (``"offset"``, which nearby seeds share)"""

    def __post_init__(self) -> None:
        counts = {
            name: getattr(self, name) for name in ("n_envs", "n_steps", "batch_size", "n_epochs")
        }
        bad = {
            name: value
            for name, value in counts.items()
            if isinstance(value, bool) or not isinstance(value, int) or value < 1
        }
        if bad:
            raise LearnerError(f"PPOSettings: {bad} must be positive integers")
        optional = ("learning_rate_end", "clip_range_vf", "target_kl")
        reals = (
            *("learning_rate", "gamma", "gae_lambda", "clip_range", "ent_coef", "vf_coef"),
            *("max_grad_norm", "log_std_init", "adam_eps", *optional),
        )
        wrong = {
            name: getattr(self, name)
            for name in reals
            if not (getattr(self, name) is None and name in optional)
            and (
                isinstance(getattr(self, name), bool)
                or not isinstance(getattr(self, name), numbers.Real)
                or not math.isfinite(getattr(self, name))
            )
        }
        if wrong:
            raise LearnerError(f"PPOSettings: {wrong} must be finite numbers")
        if not (self.ent_coef >= 0 and self.vf_coef >= 0):
            raise LearnerError(
                f"PPOSettings: ent_coef and vf_coef must be >= 0, received {self.ent_coef} and "
                f"{self.vf_coef}"
            )
        flags = ("normalize_advantage", "normalize_observations")
        not_flags = {name: getattr(self, name) for name in flags}
        not_flags = {name: v for name, v in not_flags.items() if not isinstance(v, bool)}
        if not_flags:
            raise LearnerError(f"PPOSettings: {not_flags} must be True or False")
        positive = {
            "learning_rate": self.learning_rate,
            "clip_range": self.clip_range,
            "max_grad_norm": self.max_grad_norm,
            "adam_eps": self.adam_eps,
            "clip_range_vf": self.clip_range_vf,
            "target_kl": self.target_kl,
        }
        bad_values = {
            name: value for name, value in positive.items() if value is not None and not value > 0
        }
        if bad_values:
            raise LearnerError(f"PPOSettings: {bad_values} must be positive")
        if not (0 <= self.gamma <= 1 and 0 <= self.gae_lambda <= 1):
            raise LearnerError(
                f"PPOSettings: gamma and gae_lambda must be in [0, 1], received {self.gamma} "
                f"and {self.gae_lambda}"
            )
        if self.learning_rate_end is not None and not self.learning_rate_end >= 0:
            raise LearnerError(
                f"PPOSettings: learning_rate_end must be >= 0 or None, received "
                f"{self.learning_rate_end}"
            )
        ignores = self.policy_ignores
        if not _distinct_indices(ignores):
            raise LearnerError(
                f"PPOSettings: policy_ignores must be distinct indices >= 0, received {ignores}"
            )
        fixed = [index for index, _ in self.fixed_scales]
        if not _distinct_indices(fixed) or not all(scale > 0 for _, scale in self.fixed_scales):
            raise LearnerError(
                "PPOSettings: fixed_scales must be (index, scale) pairs of distinct indices >= 0 "
                f"and scales > 0, received {self.fixed_scales}"
            )
        if self.fixed_scales and not self.normalize_observations:
            raise LearnerError("PPOSettings: fixed_scales needs normalize_observations = True")
        if min((*self.pi_arch, *self.vf_arch), default=1) < 1:
            raise LearnerError(
                f"PPOSettings: layer widths must be positive, received pi_arch {self.pi_arch} "
                f"and vf_arch {self.vf_arch}"
            )


def _distinct_indices(values: Sequence[int]) -> bool:
    """Whether ``values`` are distinct integer indices >= 0 (booleans are not indices)."""
    valid = all(isinstance(i, int) and not isinstance(i, bool) and i >= 0 for i in values)
    return valid and len(set(values)) == len(values)
