"""The PPO algorithm of S agents at once, top to bottom: :class:`PPOTrainer` sets the agents up,
collects a rollout of every sub-environment (:meth:`~PPOTrainer.collect_rollout`: act, step,
shape the rewards, GAE), updates every agent on its own data (:meth:`~PPOTrainer.update`, the
clipped loss in :meth:`~PPOTrainer._losses`) and alternates the two (:meth:`~PPOTrainer.learn`);
:func:`train_ppo_batch` builds the environment and runs it. The algorithm and its SB3
equivalence are described in :mod:`stlreward.learners.ppo`."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from gymnasium.wrappers.utils import RunningMeanStd
from numpy.typing import NDArray

from stlreward.learners.batched import (
    AgentStreams,
    BatchedAdam,
    LearnerError,
    clip_grad_norm_per_agent,
    derived_seeds,
    sub_env_seeds,
)
from stlreward.learners.ppo.agent import PPOAgent
from stlreward.learners.ppo.env import BatchEnv, check_env
from stlreward.learners.ppo.policy import BatchedActorCritic, log_prob, obs_scale, standardized
from stlreward.learners.ppo.rollout import (
    EpisodeRecord,
    Rollout,
    RolloutRecord,
    UpdateStats,
    compute_gae,
)
from stlreward.learners.ppo.settings import PPOSettings
from stlreward.shaping import (
    Delivery,
    PartialSignalRecorder,
    RewardStatistics,
    Shaper,
    SignalMap,
    SignalSource,
)
from stlreward.shaping.normalize import RewardNormalizer

__all__ = ["Callback", "PPOTrainer", "train_ppo_batch"]


Callback = Callable[[int, "PPOTrainer"], "bool | None"]
"""Called after every env step with the agents' env steps so far (SB3's ``num_timesteps``) and
the trainer; returning False stops training (SB3's ``BaseCallback.on_step``)."""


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
        check_env(env, agents * n)
        action_space, observation_space = env.single_action_space, env.single_observation_space
        assert isinstance(action_space, spaces.Box)  # check_env refuses any other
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
        streams = [derived_seeds(seed, 4)[2:] for seed in self.seeds]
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
            stats = obs_scale(self.obs_rms.mean[k], self.obs_rms.var[k], self.settings.fixed_scales)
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
            log_probs = log_prob(actions, mean, std)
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
        scale = obs_scale(
            self.obs_rms.mean[:, None, :], self.obs_rms.var[:, None, :], self.settings.fixed_scales
        )
        return standardized(obs, scale)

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


def _agent_major(x: torch.Tensor) -> torch.Tensor:
    """``(T, S, n, ...)`` to ``(S, n · T, ...)``, row ``env · T + step`` (SB3's order)."""
    steps, agents, envs = x.shape[:3]
    return x.transpose(0, 1).transpose(1, 2).reshape(agents, envs * steps, *x.shape[3:])
