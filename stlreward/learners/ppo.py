"""PPO for S independent agents in lock-step: each agent is Stable-Baselines3's ``PPO``.

One process trains S agents (one per seed) on one batched environment of ``S · n_envs``
sub-environments, agent k owning sub-environments ``k · n_envs … (k + 1) · n_envs - 1``. Every
agent runs SB3's algorithm with SB3's defaults (``MlpPolicy`` on a ``Box`` action space):

* **Policy**: separate tanh MLPs for the Gaussian mean (``pi_arch``) and the value
  (``vf_arch``), orthogonal initialisation with gains √2 (hidden layers), 0.01 (mean) and 1
  (value), a state-independent ``log_std`` initialised to ``log_std_init``; Adam with
  ``eps = 1e-5`` (what SB3 sets for ``ActorCriticPolicy``). With ``policy_ignores``, the mean
  network reads only the other observation features while the value network reads them all (an
  asymmetric actor-critic; not in SB3).
* **Rollouts**: ``n_steps`` steps of each agent's ``n_envs`` sub-environments; the unclipped
  Gaussian sample is stored and its clip to the action bounds is what the environment gets.
  Rewards are the shaper's, from one :class:`~stlreward.shaping.PartialSignalRecorder` over
  all ``S · n_envs`` sub-environments, flushed at each rollout's end exactly as
  :class:`~stlreward.integrations.sb3.STLRolloutBuffer` does; a truncated (not terminated)
  step's reward gets ``γ · V(terminal observation)`` on top, as SB3 adds it.
* **GAE(λ)** with SB3's handling of episode starts (:func:`compute_gae`).
* **Update**: ``n_epochs`` passes over the rollout in minibatches of ``batch_size`` drawn from
  a per-agent permutation; advantages normalised per minibatch; clipped ratio; value loss
  (MSE, optionally clipped by ``clip_range_vf``); entropy term; gradient-norm clipping per agent
  (:func:`~stlreward.learners.batched.clip_grad_norm_per_agent`); ``target_kl`` stops an agent
  for the rest of the update, as SB3's early stop does, while the others go on.

Agents are independent: each has its own network seeds, environment seeds (agent k's sub-envs
are first reset with :func:`~stlreward.learners.batched.sub_env_seeds` of ``seeds[k]``: streams
of their own, or with ``env_seeding = "offset"`` SB3's ``seeds[k] + j``), action noise
and minibatch order (:class:`~stlreward.learners.batched.AgentStreams`), and the optimizer is
elementwise per agent (:class:`BatchedAdam`), so agent k's run does not depend on the others,
and a NaN in one agent never reaches another.

The environment is anything with the small :class:`BatchEnv` protocol, Gymnasium's vector API
with ``SAME_STEP`` autoreset (the terminal observation of an ending sub-environment comes in
``infos["final_obs"]``, as SB3's ``DummyVecEnv`` gives it in ``terminal_observation``): the
project's :class:`~stlreward.envs.QuadrotorVectorEnv` or a Gymnasium ``SyncVectorEnv``.

Example:
    >>> import gymnasium as gym
    >>> from gymnasium.vector import AutoresetMode
    >>> from stlreward.shaping import EnvReward
    >>> def make_env(num_envs):
    ...     return gym.make_vec("Pendulum-v1", num_envs, vectorization_mode="sync",
    ...                         vector_kwargs={"autoreset_mode": AutoresetMode.SAME_STEP})
    >>> settings = PPOSettings(n_envs=2, n_steps=32, batch_size=16, n_epochs=2)
    >>> trainer = train_ppo_batch([0, 1, 2], make_env, EnvReward(), settings, steps=128)
    >>> trainer.num_timesteps, trainer.act(np.zeros((3, 5, 3)), deterministic=True).shape
    (128, (3, 5, 1))
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import os
import pickle
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple, Protocol

import numpy as np
import torch
from gymnasium import spaces
from gymnasium.vector import AutoresetMode
from gymnasium.wrappers.utils import RunningMeanStd
from numpy.typing import NDArray

from stlreward.learners.batched import (
    AgentStreams,
    BatchedMLP,
    EnvSeeding,
    LearnerError,
    clip_grad_norm_per_agent,
    sub_env_seeds,
)
from stlreward.shaping import PartialSignalRecorder, RewardStatistics, SignalMap, SignalSource
from stlreward.shaping.normalize import RewardNormalizer
from stlreward.shaping.recorder import Delivery, Shaper

__all__ = [
    "BatchEnv",
    "BatchedActorCritic",
    "BatchedAdam",
    "EpisodeRecord",
    "PPOAgent",
    "PPOSettings",
    "PPOTrainer",
    "Rollout",
    "RolloutRecord",
    "UpdateStats",
    "compute_gae",
    "train_ppo_batch",
]


# ----------------------------------------------------------------------------------------------
# Settings and the environment protocol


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


class BatchEnv(Protocol):
    """The vector environment the trainer drives (Gymnasium's ``VectorEnv`` API).

    ``metadata["autoreset_mode"]`` must be ``AutoresetMode.SAME_STEP``: a sub-environment that
    ends is reset within the step, its last observation in ``infos["final_obs"][i]``.
    """

    num_envs: int
    single_observation_space: spaces.Space[Any]
    single_action_space: spaces.Space[Any]
    metadata: dict[str, Any]

    def reset(
        self,
        *,
        seed: Sequence[int | None] | int | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[Any, dict[str, Any]]:
        """Reset every sub-environment, sub-environment i with ``seed[i]``."""
        ...

    def step(self, actions: Any) -> tuple[Any, Any, Any, Any, dict[str, Any]]:
        """``(obs, rewards, terminated, truncated, infos)`` of one step of every sub-env."""
        ...


# ----------------------------------------------------------------------------------------------
# The agents' networks and optimizer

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
        pi_seeds, vf_seeds = zip(*(_derived_seeds(seed, 2) for seed in seeds), strict=True)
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
        return self.values(obs), _log_prob(actions, mean, std), entropy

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


def _log_prob(actions: torch.Tensor, mean: torch.Tensor, std: torch.Tensor) -> torch.Tensor:
    """Log-density of a diagonal Gaussian, summed over the last axis (``Normal.log_prob``)."""
    log_density = -((actions - mean) ** 2) / (2 * std**2) - std.log() - _LOG_SQRT_2PI
    return log_density.sum(-1)


class BatchedAdam:
    """``torch.optim.Adam`` for parameters stacked on a first axis of S agents, agent by agent.

    The same arithmetic as torch's Adam (single-tensor path) with one step count per agent, so
    that :meth:`step` can leave some agents out (an agent stopped by ``target_kl`` keeps its
    parameters, moments and step count, as if it had not been asked).

    Args:
        parameters: tensors of shape ``(S, ...)``.
        lr: step size.
        betas: moment decay rates.
        eps: added to the denominator.
    """

    def __init__(
        self,
        parameters: Sequence[torch.nn.Parameter],
        lr: float,
        betas: tuple[float, float] = (0.9, 0.999),
        eps: float = 1e-8,
    ) -> None:
        self.parameters = list(parameters)
        self.lr, self.betas, self.eps = lr, betas, eps
        agents = self.parameters[0].shape[0]
        self.steps = torch.zeros(agents, dtype=torch.float64)
        self.exp_avg = [torch.zeros_like(p) for p in self.parameters]
        self.exp_avg_sq = [torch.zeros_like(p) for p in self.parameters]

    def zero_grad(self) -> None:
        """Forget the parameters' gradients."""
        for p in self.parameters:
            p.grad = None

    @torch.no_grad()
    def step(self, active: torch.Tensor | None = None) -> None:
        """One Adam step for the ``active`` agents (boolean ``(S,)``; default: all)."""
        beta1, beta2 = self.betas
        steps = self.steps + (1 if active is None else active.to(torch.float64))
        # Per agent, in float64 as torch computes them from its Python-float step count.
        step_size = (self.lr / (1 - beta1**steps)).to(torch.float32)
        correction2_sqrt = ((1 - beta2**steps) ** 0.5).to(torch.float32)
        params: list[torch.Tensor] = [p for p in self.parameters if p.grad is not None]
        grads = [p.grad for p in params if p.grad is not None]
        index = [i for i, p in enumerate(self.parameters) if p.grad is not None]
        exp_avg, exp_avg_sq = [self.exp_avg[i] for i in index], [self.exp_avg_sq[i] for i in index]
        frozen = None if active is None else [t.clone() for t in (*params, *exp_avg, *exp_avg_sq)]
        # torch's Adam, one fused call per operation over all parameters (Python overhead,
        # not arithmetic, is the cost of networks this small).
        shapes = [(-1,) + (1,) * (p.dim() - 1) for p in params]
        torch._foreach_lerp_(exp_avg, grads, 1 - beta1)
        torch._foreach_mul_(exp_avg_sq, beta2)
        torch._foreach_addcmul_(exp_avg_sq, grads, grads, value=1 - beta2)
        denom = torch._foreach_sqrt(exp_avg_sq)
        torch._foreach_div_(denom, [correction2_sqrt.view(shape) for shape in shapes])
        torch._foreach_add_(denom, self.eps)
        update = list(torch._foreach_div(exp_avg, denom))
        torch._foreach_mul_(update, [step_size.view(shape) for shape in shapes])
        torch._foreach_sub_(params, update)
        if active is not None and frozen is not None:  # the others keep what they had
            for tensor, old, shape in zip(
                (*params, *exp_avg, *exp_avg_sq), frozen, shapes * 3, strict=True
            ):
                tensor.copy_(torch.where(active.view(shape), tensor, old))
        self.steps = steps


def _distinct_indices(values: Sequence[int]) -> bool:
    """Whether ``values`` are distinct integer indices >= 0 (booleans are not indices)."""
    valid = all(isinstance(i, int) and not isinstance(i, bool) and i >= 0 for i in values)
    return valid and len(set(values)) == len(values)


def _obs_scale(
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


def _standardized(obs: torch.Tensor, scale: Sequence[torch.Tensor]) -> torch.Tensor:
    """SB3's ``VecNormalize`` of observations: ``clip((obs − mean) / std, ±10)``."""
    mean, std = scale
    return torch.clamp((obs - mean) / std, -10.0, 10.0)


class PPOAgent:
    """One agent of a :class:`PPOTrainer`, on its own: its policy, to act, save and load.

    What it keeps: the agent's actor-critic (acting uses its mean network and ``log_std``), the
    observation statistics frozen when it was taken (if the agent normalised observations) and
    the action bounds. The file
    :meth:`save` writes holds tensors, numbers and strings only, so :meth:`load` reads it with
    ``torch.load(weights_only=True)``, which runs no code from the file.

    Example:
        >>> import gymnasium
        >>> from stlreward.shaping import EnvReward
        >>> env = gymnasium.make_vec("Pendulum-v1", num_envs=2, vectorization_mode="sync",
        ...     vector_kwargs={"autoreset_mode": gymnasium.vector.AutoresetMode.SAME_STEP})
        >>> trainer = PPOTrainer(env, [0, 1], EnvReward(), PPOSettings())
        >>> agent = trainer.agent(1)
        >>> action, _ = agent.predict(np.zeros(3, np.float32))
        >>> action.shape
        (1,)
    """

    FORMAT = "stlreward.PPOAgent/1"

    def __init__(
        self,
        settings: PPOSettings,
        policy: BatchedActorCritic,
        obs_stats: Sequence[torch.Tensor] | None,
        low: NDArray[np.float32],
        high: NDArray[np.float32],
    ) -> None:
        self.settings, self.policy, self.obs_stats = settings, policy, obs_stats
        self.low, self.high = low, high
        self.obs_dim = int(policy.vf.sizes[0])

    @torch.no_grad()
    def predict(
        self, obs: NDArray[Any], deterministic: bool = True
    ) -> tuple[NDArray[np.float32], None]:
        """SB3's ``predict``: actions for observations ``(obs_dim,)`` or ``(B, obs_dim)``,
        clipped to the action bounds; a sample from torch's global generator unless
        ``deterministic``."""
        x = torch.as_tensor(np.asarray(obs, dtype=np.float32))
        single = x.dim() == 1
        if x.shape[-1] != self.obs_dim or x.dim() not in (1, 2):
            raise LearnerError(
                f"predict needs observations of shape ({self.obs_dim},) or (B, {self.obs_dim}), "
                f"received {tuple(x.shape)}"
            )
        x = x.reshape(1, -1, self.obs_dim)
        if self.obs_stats is not None:
            x = _standardized(x, self.obs_stats)
        actions = self.policy.sample(x, deterministic)
        clipped: NDArray[np.float32] = np.clip(actions[0].numpy(), self.low, self.high)
        return (clipped[0] if single else clipped), None

    def save(self, path: str | Path) -> None:
        """Write the agent to ``path`` atomically (a file :meth:`load` reads)."""
        target = Path(path)
        data = {
            "format": self.FORMAT,
            "settings": dataclasses.asdict(self.settings),
            "action_dim": int(self.policy.log_std.shape[-1]),
            "state": self.policy.state_dict(),
            "obs_stats": None if self.obs_stats is None else list(self.obs_stats),
            "low": torch.from_numpy(np.asarray(self.low)),
            "high": torch.from_numpy(np.asarray(self.high)),
        }
        tmp = target.with_name(f".{target.name}.{os.getpid()}.tmp")
        torch.save(data, tmp)
        os.replace(tmp, target)

    @classmethod
    def load(cls, path: str | Path) -> PPOAgent:
        """The agent :meth:`save` wrote to ``path``.

        Raises:
            LearnerError: the file is not such an agent, or is one trained with gSDE.
        """
        try:
            data = torch.load(path, weights_only=True)
        except (RuntimeError, pickle.UnpicklingError) as error:
            raise LearnerError(f"{path} holds no saved PPOAgent ({error})") from error
        if not isinstance(data, dict) or data.get("format") != cls.FORMAT:
            raise LearnerError(f"{path} holds no saved PPOAgent (its format is not {cls.FORMAT})")
        try:
            values = dict(data["settings"])
            values.setdefault("policy_ignores", ())  # agents saved before the options
            values.setdefault("fixed_scales", ())
            # gSDE's settings, which agents saved by earlier versions hold: off, they changed
            # nothing; on, the saved log_std has a shape this policy cannot take.
            if values.pop("use_sde", False):
                raise LearnerError(
                    f"{path} holds a PPOAgent trained with gSDE (use_sde), which was removed"
                )
            values.pop("sde_sample_freq", None)
            for name in ("pi_arch", "vf_arch", "policy_ignores"):
                values[name] = tuple(values[name])
            values["fixed_scales"] = tuple(
                (int(index), float(scale)) for index, scale in values["fixed_scales"]
            )
            settings = PPOSettings(**values)
            state = data["state"]
            obs_dim = int(state["vf.weights.0"].shape[1])
            policy = BatchedActorCritic(obs_dim, int(data["action_dim"]), [0], settings)
            policy.load_state_dict(state)
        except (KeyError, TypeError, RuntimeError) as error:
            raise LearnerError(f"{path} holds no saved PPOAgent ({error})") from error
        stats = data["obs_stats"]
        return cls(
            settings,
            policy,
            None if stats is None else (stats[0], stats[1]),
            data["low"].numpy(),
            data["high"].numpy(),
        )


# ----------------------------------------------------------------------------------------------
# Rollouts and GAE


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


Callback = Callable[[int, "PPOTrainer"], "bool | None"]
"""Called after every env step with the agents' env steps so far (SB3's ``num_timesteps``) and
the trainer; returning False stops training (SB3's ``BaseCallback.on_step``)."""


# ----------------------------------------------------------------------------------------------
# The trainer


class PPOTrainer:
    """S PPO agents, one per seed, trained in lock-step on one batched environment.

    Args:
        env: the vector environment, ``len(seeds) · settings.n_envs`` sub-environments with
            ``SAME_STEP`` autoreset and a ``Box`` action space.
        seeds: one per agent.
        shaper: the arm's reward (:class:`~stlreward.shaping.BHNR` or a baseline, e.g.
            :class:`~stlreward.shaping.EnvReward` for the environment's own).
        settings: the agents' hyperparameters.
        signal_map: signal names to observation indices, slices or ``f(obs, infos)``; a
            function receives observations ``(T, S · n_envs, obs_dim)`` and the list of the T
            steps' vector-env infos.
        partial_length: τ_p (BHNR only).
        sliding: the sliding variant of BHNR.
        normalize: rescales the delivered rewards (e.g.
            :class:`~stlreward.shaping.normalize.ReturnStdRewards` over the ``S · n_envs``
            sub-environments), as the recorder's option of that name.
        statistics: fed every recorded step and delivered reward (the recorder's option of
            that name; agent k's sub-environments are ``k · n_envs`` … ``(k + 1) · n_envs − 1``),
            for training logs.
        total_timesteps: the training budget per agent, which ``settings.learning_rate_end``
            needs (the schedule's end).

    Raises:
        LearnerError: no seeds, the env's size, autoreset mode or spaces do not fit, or a
            learning-rate schedule without ``total_timesteps``.

    Attributes:
        num_timesteps: env steps so far per agent (summed over its ``n_envs``), as SB3 counts.
        episodes: the finished training episodes, in order.
        rollouts: one record per rollout.
        last_update: the statistics of the last update (None before the first).
    """

    def __init__(
        self,
        env: BatchEnv,
        seeds: Sequence[int],
        shaper: Shaper,
        settings: PPOSettings,
        signal_map: SignalMap | Mapping[str, SignalSource] | None = None,
        partial_length: int | None = None,
        sliding: bool = False,
        normalize: RewardNormalizer | None = None,
        statistics: RewardStatistics | None = None,
        total_timesteps: int | None = None,
    ) -> None:
        if not seeds:
            raise LearnerError("PPOTrainer needs at least one seed (one agent per seed)")
        if settings.learning_rate_end is not None and not (total_timesteps or 0) > 0:
            raise LearnerError(
                "PPOSettings.learning_rate_end needs the trainer's total_timesteps (a positive "
                f"budget), received {total_timesteps!r}"
            )
        self.total_timesteps = total_timesteps
        agents, n = len(seeds), settings.n_envs
        _check_env(env, agents * n)
        action_space, observation_space = env.single_action_space, env.single_observation_space
        assert isinstance(action_space, spaces.Box)  # _check_env refuses any other
        assert isinstance(observation_space, spaces.Box)
        self.env, self.settings, self.seeds = env, settings, [int(s) for s in seeds]
        self.agents, self.obs_dim = agents, int(np.prod(observation_space.shape))
        self.action_dim = int(np.prod(action_space.shape))
        self.low, self.high = action_space.low.ravel(), action_space.high.ravel()
        outside = [index for index, _ in settings.fixed_scales if index >= self.obs_dim]
        if outside:
            raise LearnerError(
                f"fixed_scales names features {outside}, outside the observation's "
                f"{self.obs_dim} (indices 0 … {self.obs_dim - 1})"
            )

        # Seeding: each agent's networks, noise and minibatch order from its own seed (four
        # derived seeds: the first two seed its networks, see BatchedActorCritic).
        streams = [_derived_seeds(seed, 4)[2:] for seed in self.seeds]
        self.policy = BatchedActorCritic(self.obs_dim, self.action_dim, self.seeds, settings)
        self.optimizer = BatchedAdam(
            list(self.policy.parameters()), settings.learning_rate, eps=settings.adam_eps
        )
        self.noise = AgentStreams([s[0] for s in streams])
        self.shuffle = AgentStreams([s[1] for s in streams])
        self.recorder = PartialSignalRecorder(
            shaper,
            signal_map,
            agents * n,
            partial_length=partial_length,
            sliding=sliding,
            normalize=normalize,
            statistics=statistics,
        )

        obs, _ = env.reset(
            seed=[
                env_seed
                for seed in self.seeds
                for env_seed in sub_env_seeds(seed, n, settings.env_seeding)
            ]
        )
        self._obs = np.asarray(obs, dtype=np.float32).reshape(agents * n, self.obs_dim)
        # One statistic per agent, shape (S, obs_dim): every agent adds n observations a step,
        # so Gymnasium's batched update of all rows at once is each agent's own update.
        # (Gymnasium's RunningMeanStd has no type hints.)
        self.obs_rms = (
            RunningMeanStd(shape=(agents, self.obs_dim))  # type: ignore[no-untyped-call]
            if settings.normalize_observations
            else None
        )
        self._observe(self._obs)
        self._episode_starts = np.ones(agents * n, dtype=bool)
        self._episode_return = np.zeros(agents * n)
        self._episode_length = np.zeros(agents * n, dtype=np.int64)
        self.num_timesteps = 0
        self.episodes: list[EpisodeRecord] = []
        self.rollouts: list[RolloutRecord] = []
        self.last_update: UpdateStats | None = None

    def learning_rate(self) -> float:
        """The step size of the next update: constant, or on the linear schedule of
        ``settings.learning_rate_end`` at the progress ``num_timesteps / total_timesteps``.

        Example:
            >>> import gymnasium
            >>> from stlreward.shaping import EnvReward
            >>> env = gymnasium.make_vec("Pendulum-v1", num_envs=1, vectorization_mode="sync",
            ...     vector_kwargs={"autoreset_mode": gymnasium.vector.AutoresetMode.SAME_STEP})
            >>> settings = PPOSettings(learning_rate=1e-3, learning_rate_end=0.0)
            >>> trainer = PPOTrainer(env, [0], EnvReward(), settings, total_timesteps=4000)
            >>> trainer.num_timesteps = 1000
            >>> round(trainer.learning_rate(), 6)
            0.00075
        """
        start, end = self.settings.learning_rate, self.settings.learning_rate_end
        if end is None or self.total_timesteps is None:
            return start
        progress = min(1.0, self.num_timesteps / self.total_timesteps)
        return start + (end - start) * progress

    def agent(self, k: int) -> PPOAgent:
        """Agent k's policy on its own (a copy: training on does not change it)."""
        if not 0 <= k < self.agents:
            raise LearnerError(f"agent {k} is not one of the {self.agents} agents")
        policy = BatchedActorCritic(self.obs_dim, self.action_dim, [self.seeds[k]], self.settings)
        policy.load_state_dict(
            {name: value[k : k + 1].clone() for name, value in self.policy.state_dict().items()}
        )
        stats = None
        if self.obs_rms is not None:
            stats = _obs_scale(
                self.obs_rms.mean[k], self.obs_rms.var[k], self.settings.fixed_scales
            )
        return PPOAgent(self.settings, policy, stats, self.low.copy(), self.high.copy())

    # -- acting ------------------------------------------------------------------------------

    @torch.no_grad()
    def act(
        self, obs: NDArray[Any] | torch.Tensor, deterministic: bool = True
    ) -> NDArray[np.float32]:
        """Each agent's actions on its own observations, clipped to the action bounds.

        Args:
            obs: ``(S, B, obs_dim)``, agent k's observations in row k.
            deterministic: the Gaussian's mean (evaluation); else a sample drawn from torch's
                global generator, which leaves the agents' training streams untouched.

        Returns:
            Shape ``(S, B, action_dim)``, float32.
        """
        x = torch.as_tensor(np.asarray(obs, dtype=np.float32))
        if x.dim() != 3 or x.shape[0] != self.agents or x.shape[2] != self.obs_dim:
            raise LearnerError(
                f"act needs observations of shape ({self.agents}, B, {self.obs_dim}), received "
                f"{tuple(x.shape)}"
            )
        actions = self.policy.sample(self._normalized(x), deterministic)
        clipped: NDArray[np.float32] = np.clip(actions.numpy(), self.low, self.high)
        return clipped

    # -- collecting a rollout ---------------------------------------------------------------

    def collect_rollout(self, callback: Callback | None = None) -> Rollout | None:
        """Run ``n_steps`` steps of every sub-environment; reward them and compute GAE.

        Returns:
            The rollout, or None where ``callback`` stopped it (SB3 then does not train).
        """
        settings, agents, n = self.settings, self.agents, self.settings.n_envs
        steps, total = settings.n_steps, agents * n
        obs_buf = torch.empty(steps, agents, n, self.obs_dim)
        action_buf = torch.empty(steps, agents, n, self.action_dim)
        log_prob_buf, value_buf = torch.empty(steps, agents, n), torch.empty(steps, agents, n)
        starts = np.empty((steps, total), dtype=np.float32)
        env_rewards = np.empty((steps, total), dtype=np.float32)
        bootstrap = np.zeros((steps, total), dtype=np.float32)
        reached = np.empty((steps, total, self.obs_dim), dtype=np.float32)
        terminated_buf = np.empty((steps, total), dtype=bool)
        truncated_buf = np.empty((steps, total), dtype=bool)
        infos_buf: list[dict[str, Any]] = []

        for step in range(steps):
            obs = self._normalized(torch.from_numpy(self._obs).view(agents, n, self.obs_dim))
            with torch.no_grad():
                mean, std = self.policy.distribution(obs)
                values = self.policy.values(obs)
                # Normal.rsample: loc + ε · scale, ε from the agent's own stream
                noise = self._normals(n, self.action_dim) * std
            actions = mean + noise
            log_probs = _log_prob(actions, mean, std)
            clipped = np.clip(actions.numpy().reshape(total, -1), self.low, self.high)

            next_obs, rewards, terminated, truncated, infos = self.env.step(clipped)
            next_obs = np.asarray(next_obs, dtype=np.float32).reshape(total, self.obs_dim)
            self._observe(next_obs)  # before normalising anything of this step, as SB3 does
            terminated = np.asarray(terminated, dtype=bool)
            truncated = np.asarray(truncated, dtype=bool)
            done = terminated | truncated
            reached[step] = next_obs
            for i in np.flatnonzero(done):  # the real last states, not the reset ones
                reached[step, i] = np.asarray(infos["final_obs"][i]).reshape(self.obs_dim)
            timeouts = truncated & ~terminated
            if timeouts.any():  # SB3: reward += γ · V(terminal observation) at a truncation
                ends = torch.from_numpy(reached[step]).view(agents, n, self.obs_dim)
                with torch.no_grad():
                    terminal = self.policy.values(self._normalized(ends)).reshape(total).numpy()
                bootstrap[step] = np.where(timeouts, settings.gamma * terminal, 0.0)

            obs_buf[step], action_buf[step] = obs, actions
            log_prob_buf[step], value_buf[step] = log_probs, values
            starts[step] = self._episode_starts
            env_rewards[step] = rewards
            terminated_buf[step], truncated_buf[step] = terminated, timeouts
            infos_buf.append(infos)
            self.num_timesteps += n
            self._log_episodes(env_rewards[step], done)
            self._obs, self._episode_starts = next_obs, done
            if callback is not None and callback(self.num_timesteps, self) is False:
                return None

        shaped = self._shaped_rewards(
            reached, terminated_buf, truncated_buf, infos_buf, env_rewards
        )
        with torch.no_grad():
            last_values = self.policy.values(
                self._normalized(torch.from_numpy(self._obs).view(agents, n, self.obs_dim))
            )
        per_env = (steps, agents, n)
        rewards_gae = (shaped + bootstrap).reshape(per_env)
        advantages, returns = compute_gae(
            rewards_gae,
            value_buf.numpy(),
            starts.reshape(per_env),
            last_values.numpy(),
            self._episode_starts.reshape(agents, n),
            settings.gamma,
            settings.gae_lambda,
        )
        self.rollouts.append(
            RolloutRecord(
                self.num_timesteps,
                shaped.reshape(per_env).mean(axis=(0, 2), dtype=np.float64),
                env_rewards.reshape(per_env).mean(axis=(0, 2), dtype=np.float64),
            )
        )
        return Rollout(
            obs_buf,
            action_buf,
            log_prob_buf,
            value_buf,
            torch.from_numpy(advantages),
            torch.from_numpy(returns),
            torch.from_numpy(rewards_gae),
            torch.from_numpy(shaped.reshape(per_env)),
            torch.from_numpy(env_rewards.reshape(per_env)),
            reached,
            torch.from_numpy(starts.reshape(per_env)),
        )

    def _normals(self, *shape: int) -> torch.Tensor:
        """Standard normal numbers of every agent's own stream: ``(S, *shape)``, float32."""
        count = math.prod(shape)
        drawn = self.noise.normal(count).astype(np.float32)
        return torch.from_numpy(drawn).view(self.agents, *shape)

    def _observe(self, obs: NDArray[np.float32]) -> None:
        """Add the observations the sub-environments returned, ``(S · n, obs_dim)``, to the
        agents' statistics (SB3's VecNormalize updates at reset and at every step)."""
        if self.obs_rms is not None:
            per_agent = obs.reshape(self.agents, self.settings.n_envs, self.obs_dim)
            self.obs_rms.update_from_moments(  # type: ignore[no-untyped-call]
                per_agent.mean(axis=1, dtype=np.float64),
                per_agent.var(axis=1, dtype=np.float64),
                self.settings.n_envs,
            )

    def _normalized(self, obs: torch.Tensor) -> torch.Tensor:
        """What the policy sees of observations ``(S, B, obs_dim)``."""
        if self.obs_rms is None:
            return obs
        scale = _obs_scale(
            self.obs_rms.mean[:, None, :], self.obs_rms.var[:, None, :], self.settings.fixed_scales
        )
        return _standardized(obs, scale)

    def _shaped_rewards(
        self,
        reached: NDArray[np.float32],
        terminated: NDArray[np.bool_],
        truncated: NDArray[np.bool_],
        infos: list[dict[str, Any]],
        env_rewards: NDArray[np.float32],
    ) -> NDArray[np.float32]:
        """The shaper's reward of every step, ``(T, S · n)``: STLRolloutBuffer's rule (all
        steps in one batch, then a flush that rewards the slices still open)."""
        shaped = np.full(env_rewards.shape, np.nan, dtype=np.float32)

        def store(delivery: Delivery) -> None:
            shaped[delivery.payloads.astype(np.intp), delivery.envs] = delivery.rewards

        store(
            self.recorder.add_steps(
                reached,
                terminated,
                truncated,
                infos,
                env_rewards=env_rewards,
                payloads=np.arange(len(reached)),
            )
        )
        store(self.recorder.flush())
        return shaped

    def _log_episodes(self, rewards: NDArray[np.float32], done: NDArray[np.bool_]) -> None:
        self._episode_return += rewards
        self._episode_length += 1
        for i in np.flatnonzero(done):
            agent = int(i) // self.settings.n_envs
            self.episodes.append(
                EpisodeRecord(
                    agent,
                    self.num_timesteps,
                    int(self._episode_length[i]),
                    float(self._episode_return[i]),
                )
            )
        self._episode_return[done] = 0.0
        self._episode_length[done] = 0

    # -- the update --------------------------------------------------------------------------

    def update(self, rollout: Rollout, permutations: torch.Tensor | None = None) -> UpdateStats:
        """``n_epochs`` epochs of minibatch steps on ``rollout``, every agent on its own data.

        Args:
            rollout: from :meth:`collect_rollout` (or built by hand, e.g. from SB3's buffer).
            permutations: ``(n_epochs, S, n_steps · n_envs)`` minibatch orders over each
                agent's steps flattened env-major as SB3's ``swap_and_flatten`` does (row
                ``env · n_steps + step``); default: drawn from each agent's stream.

        Returns:
            Per-agent statistics, also kept in :attr:`last_update`.
        """
        settings, agents = self.settings, self.agents
        self.optimizer.lr = self.learning_rate()
        size = settings.n_steps * settings.n_envs
        data = [
            _agent_major(x)
            for x in (
                rollout.obs,
                rollout.actions,
                rollout.log_probs,
                rollout.values,
                rollout.advantages,
                rollout.returns,
            )
        ]
        rows = torch.arange(agents)[:, None]
        active = torch.ones(agents, dtype=torch.bool)
        sums = torch.zeros(5, agents, dtype=torch.float64)  # the logged terms, over minibatches
        counts = torch.zeros(agents, dtype=torch.int64)
        approx_kl_mean = torch.full((agents,), math.nan, dtype=torch.float64)
        last_loss = torch.full((agents,), math.nan)
        for epoch in range(settings.n_epochs):
            order = (
                torch.from_numpy(self.shuffle.permutations(size))
                if permutations is None
                else permutations[epoch]
            )
            epoch_sums, epoch_counts = torch.zeros_like(sums), torch.zeros_like(counts)
            for start in range(0, size, settings.batch_size):
                index = order[:, start : start + settings.batch_size]
                obs, actions, old_log_probs, old_values, advantages, returns = (
                    x[rows, index] for x in data
                )
                loss, terms, approx_kl = self._losses(
                    obs, actions, old_log_probs, old_values, advantages, returns
                )
                if settings.target_kl is not None:  # SB3 stops before this minibatch's step
                    active &= ~(approx_kl > 1.5 * settings.target_kl)
                    if not active.any():
                        break
                epoch_sums += torch.where(active, terms, 0.0)
                epoch_counts += active
                last_loss = torch.where(active, loss.detach(), last_loss)
                self.optimizer.zero_grad()
                # Each agent's gradient is that of its own loss: d(sum)/d(loss_k) = 1.
                torch.autograd.backward(torch.where(active, loss, 0.0).sum())
                clip_grad_norm_per_agent(self.optimizer.parameters, settings.max_grad_norm)
                self.optimizer.step(None if active.all() else active)
            sums, counts = sums + epoch_sums, counts + epoch_counts
            # SB3 logs the approximate KL of the last epoch only.
            stepped = epoch_counts > 0
            approx_kl_mean[stepped] = (epoch_sums[3] / epoch_counts.clamp(min=1))[stepped]
            if not active.any():
                break
        means = (sums / counts.clamp(min=1)).numpy()
        self.last_update = UpdateStats(
            means[0],
            means[1],
            means[2],
            approx_kl_mean.numpy(),
            means[4],
            last_loss.double().numpy(),
            counts.numpy(),
        )
        return self.last_update

    def _losses(
        self,
        obs: torch.Tensor,
        actions: torch.Tensor,
        old_log_probs: torch.Tensor,
        old_values: torch.Tensor,
        advantages: torch.Tensor,
        returns: torch.Tensor,
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """SB3's PPO loss of each agent's minibatch (tensors ``(S, batch, ...)``).

        Returns:
            The loss ``(S,)``; the logged terms ``(5, S)`` (policy, value and entropy losses,
            approximate KL, clip fraction); the approximate KL ``(S,)``.
        """
        settings = self.settings
        values, log_probs, entropy = self.policy.evaluate(obs, actions)
        if settings.normalize_advantage and advantages.shape[1] > 1:
            advantages = (advantages - advantages.mean(1, keepdim=True)) / (
                advantages.std(1, keepdim=True) + 1e-8
            )
        ratio = torch.exp(log_probs - old_log_probs)
        clipped_ratio = torch.clamp(ratio, 1 - settings.clip_range, 1 + settings.clip_range)
        policy_loss = -torch.min(advantages * ratio, advantages * clipped_ratio).mean(1)
        if settings.clip_range_vf is not None:
            change = values - old_values
            values = old_values + torch.clamp(
                change, -settings.clip_range_vf, settings.clip_range_vf
            )
        value_loss = ((returns - values) ** 2).mean(1)
        entropy_loss = -entropy.mean(1)
        loss = policy_loss + settings.ent_coef * entropy_loss + settings.vf_coef * value_loss
        with torch.no_grad():
            log_ratio = log_probs - old_log_probs
            approx_kl = ((torch.exp(log_ratio) - 1) - log_ratio).mean(1)
            clip_fraction = ((ratio - 1).abs() > settings.clip_range).float().mean(1)
            terms = torch.stack([policy_loss, value_loss, entropy_loss, approx_kl, clip_fraction])
        return loss, terms.double(), approx_kl

    # -- training ----------------------------------------------------------------------------

    def learn(self, steps: int, callback: Callback | None = None) -> PPOTrainer:
        """Alternate rollouts and updates until every agent has ``steps`` env steps (SB3's
        ``learn``: rounded up to whole rollouts), or ``callback`` returns False."""
        target = self.num_timesteps + steps
        while self.num_timesteps < target:
            rollout = self.collect_rollout(callback)
            if rollout is None:
                break
            self.update(rollout)
        return self


def train_ppo_batch(
    seeds: Sequence[int],
    make_env: Callable[[int], BatchEnv],
    shaper: Shaper,
    settings: PPOSettings,
    steps: int,
    *,
    signal_map: SignalMap | Mapping[str, SignalSource] | None = None,
    partial_length: int | None = None,
    sliding: bool = False,
    callback: Callback | None = None,
) -> PPOTrainer:
    """Train one PPO agent per seed, all in one batch, for ``steps`` env steps each.

    Args:
        seeds: one per agent (agent k's run depends on ``seeds[k]`` only).
        make_env: builds the vector environment of a given number of sub-environments, with
            ``SAME_STEP`` autoreset (e.g. ``lambda n: QuadrotorVectorEnv(n,
            autoreset_mode="SameStep")``); it gets ``len(seeds) · settings.n_envs``.
        shaper: the arm's reward, for every agent.
        settings: the agents' hyperparameters.
        steps: env steps per agent, summed over its sub-environments (rounded up to whole
            rollouts, as SB3 does).
        signal_map, partial_length, sliding: the shaper's delivery
            (:class:`~stlreward.shaping.PartialSignalRecorder`).
        callback: ``callback(step, trainer)`` after every env step, e.g. for periodic
            evaluation with ``trainer.act(obs, deterministic=True)`` and progress; False stops.

    Returns:
        The trained agents.

    Raises:
        LearnerError: ``steps`` is not positive, or see :class:`PPOTrainer`.
    """
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
        raise LearnerError(f"steps must be a positive number of env steps, received {steps!r}")
    env = make_env(len(seeds) * settings.n_envs)
    trainer = PPOTrainer(
        env, seeds, shaper, settings, signal_map, partial_length, sliding, total_timesteps=steps
    )
    return trainer.learn(steps, callback)


# ----------------------------------------------------------------------------------------------
# Helpers


def _derived_seeds(seed: int, count: int) -> list[int]:
    """``count`` independent seeds from one (networks, noise, minibatch order, ...)."""
    return [int(s) for s in np.random.SeedSequence(int(seed)).generate_state(count)]


def _agent_major(x: torch.Tensor) -> torch.Tensor:
    """``(T, S, n, ...)`` to ``(S, n · T, ...)``, row ``env · T + step`` (SB3's order)."""
    steps, agents, envs = x.shape[:3]
    return x.transpose(0, 1).transpose(1, 2).reshape(agents, envs * steps, *x.shape[3:])


def _check_env(env: BatchEnv, num_envs: int) -> None:
    """Refuse an environment the trainer cannot drive, naming what does not fit."""
    if env.num_envs != num_envs:
        raise LearnerError(
            f"the environment has {env.num_envs} sub-environments; S · n_envs = {num_envs} "
            "were expected"
        )
    mode = env.metadata.get("autoreset_mode")
    if mode != AutoresetMode.SAME_STEP:
        raise LearnerError(
            f"the environment's autoreset mode is {mode!r}; PPOTrainer needs "
            "AutoresetMode.SAME_STEP (terminal observations in infos['final_obs'])"
        )
    if not isinstance(env.single_action_space, spaces.Box):
        raise LearnerError(
            "PPOTrainer supports Box action spaces (a Gaussian policy), received "
            f"{env.single_action_space}"
        )
    if not isinstance(env.single_observation_space, spaces.Box):
        raise LearnerError(
            "PPOTrainer supports Box observation spaces (an MLP policy), received "
            f"{env.single_observation_space}"
        )
