"""Double DQN for S independent agents at once, each the algorithm of SB3's DQN step for step.

One :class:`VectorDoubleDQN` holds S agents (one per seed) that act in S environments, one each,
and learn in lock-step. Per agent it is what :class:`stlreward.integrations.sb3.DoubleDQN` with
an :class:`~stlreward.integrations.sb3.STLReplayBuffer` does with one environment:

* act: uniformly random actions before ``learning_starts`` env steps, then ε-greedy with ε
  falling linearly from ``exploration_initial_eps`` to ``exploration_final_eps`` over the first
  ``exploration_fraction`` of the budget (SB3's ``LinearSchedule``);
* store every transition in the agent's own replay memory of ``buffer_size`` rows (oldest
  overwritten first); its reward is the shaper's, filled in once its partial signal is complete
  (one :class:`~stlreward.shaping.PartialSignalRecorder` with one sub-environment per agent, so
  the STL rewards of all agents' finished slices are one batched evaluation). ``done`` is the
  termination flag only: time-limit truncations still bootstrap (SB3's
  ``handle_timeout_termination``);
* every ``train_freq`` env steps once past ``learning_starts``: one gradient step on a batch of
  ``batch_size`` complete transitions drawn uniformly with replacement, target
  ``r + γ (1 − done) Q_target(s', argmax_a Q(s', a))`` (``double_q``; else ``max_a Q_target``),
  MSE or Huber loss, gradient norm clipped to ``max_grad_norm`` per agent, Adam;
* copy the online network into the target network every ``target_update`` env steps or episodes.

Agents share nothing but the arithmetic: agent k's initial weights, environment resets, actions
and batches come from its own seed (:class:`~stlreward.learners.batched.AgentStreams`), so its
run does not depend on which other agents share the batch.

Example:
    >>> from stlreward.envs.cartpole_agents import SeededCartPoles
    >>> from stlreward.learners.dqn import DQNSettings, VectorDoubleDQN
    >>> from stlreward.shaping import EnvReward
    >>> agents = VectorDoubleDQN(SeededCartPoles([0, 1]), EnvReward(), None,
    ...                          DQNSettings(learning_starts=50), seeds=[0, 1])
    >>> agents.learn(200, env_reward=lambda step: 1.0 - 11.0 * step.terminated)
    >>> agents.num_timesteps, agents.episodes.shape
    (200, (2,))
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal, NamedTuple, Protocol

import numpy as np
import torch
from numpy.typing import ArrayLike, NDArray

from stlreward.learners.batched import (
    AgentStreams,
    BatchedMLP,
    LearnerError,
    clip_grad_norm_per_agent,
    denormals_flushed,
)
from stlreward.shaping import PartialSignalRecorder, RecorderGroup, RewardStatistics
from stlreward.shaping.normalize import RewardNormalizer
from stlreward.shaping.signals import SignalSource

__all__ = ["AgentEnvs", "DQNSettings", "VectorDoubleDQN"]


class AgentStep(Protocol):
    """What one step of an :class:`AgentEnvs` returns (e.g. a ``CartPoleStep``)."""

    @property
    def next_obs(self) -> NDArray[np.float32]: ...
    @property
    def obs(self) -> NDArray[np.float32]: ...
    @property
    def terminated(self) -> NDArray[np.bool_]: ...
    @property
    def truncated(self) -> NDArray[np.bool_]: ...


class AgentEnvs(Protocol):
    """One discrete-action environment per agent, stepped together and reset apart.

    ``step`` returns the states the actions reached (``next_obs``; at an episode's end the
    terminal state), the observations the next actions see (``obs``; reset states where an
    episode ended), and the flags. :class:`stlreward.envs.cartpole_agents.SeededCartPoles`
    is one.
    """

    num_envs: int

    def reset(self) -> NDArray[np.float32]: ...
    def step(self, actions: ArrayLike) -> AgentStep: ...


@dataclass(frozen=True)
class DQNSettings:
    """One agent's Double DQN; the defaults are SB3's ``DQN`` defaults (Huber loss included)."""

    n_actions: int = 2
    gamma: float = 0.99
    learning_rate: float = 1e-4
    buffer_size: int = 1_000_000
    batch_size: int = 32
    learning_starts: int = 100
    train_freq: int = 4
    exploration_fraction: float = 0.1
    exploration_initial_eps: float = 1.0
    exploration_final_eps: float = 0.05
    max_grad_norm: float = 10.0
    loss: Literal["mse", "huber"] = "huber"
    net_arch: tuple[int, ...] = (64, 64)
    double_q: bool = True
    target_update: int = 10_000
    target_update_unit: Literal["steps", "episodes"] = "steps"

    def __post_init__(self) -> None:
        counts = ("n_actions", "buffer_size", "batch_size", "train_freq", "target_update")
        numbers = (
            "gamma",
            "learning_rate",
            "exploration_fraction",
            "exploration_initial_eps",
            "exploration_final_eps",
            "max_grad_norm",
        )
        wrong = [
            name
            for name in (*counts, "learning_starts")
            if isinstance(getattr(self, name), bool)
            or not isinstance(getattr(self, name), int | np.integer)
        ] + [name for name in numbers if not _real(getattr(self, name))]
        if wrong:
            values = ", ".join(f"{name}={getattr(self, name)!r}" for name in wrong)
            raise LearnerError(f"DQN settings of the wrong type (numbers expected): {values}")
        bad = [name for name in counts if getattr(self, name) < 1]
        if self.learning_starts < 0:
            bad.append("learning_starts")
        if not 0 < self.exploration_fraction <= 1:
            bad.append("exploration_fraction")
        # NaN fails every comparison below, so it is out of range too.
        if not 0 <= self.gamma <= 1:
            bad.append("gamma")
        if not 0 < self.learning_rate < math.inf:
            bad.append("learning_rate")
        for name in ("exploration_initial_eps", "exploration_final_eps"):
            if not 0 <= getattr(self, name) <= 1:
                bad.append(name)
        if not 0 < self.max_grad_norm < math.inf:
            bad.append("max_grad_norm")
        if self.loss not in ("mse", "huber"):
            bad.append("loss")
        if self.target_update_unit not in ("steps", "episodes"):
            bad.append("target_update_unit")
        if not isinstance(self.double_q, bool):
            bad.append("double_q")
        if not all(isinstance(w, int) and not isinstance(w, bool) and w > 0 for w in self.net_arch):
            bad.append("net_arch")
        if bad:
            values = ", ".join(f"{name}={getattr(self, name)!r}" for name in bad)
            raise LearnerError(
                f"DQN settings out of range: {values} (gamma and the exploration rates lie in "
                "[0, 1]; learning_rate and max_grad_norm are positive and finite; counts are "
                "positive integers, learning_starts >= 0)"
            )


def _real(value: object) -> bool:
    return isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool)


class Transition(NamedTuple):
    """The rows of one batch of every agent: ``(S, batch, ...)`` tensors."""

    obs: torch.Tensor
    actions: torch.Tensor
    next_obs: torch.Tensor
    rewards: torch.Tensor
    dones: torch.Tensor


def _columns(obs_dim: int) -> dict[str, int | slice]:
    """Where each field of a transition lies in a row of the replay table."""
    return {
        "obs": slice(0, obs_dim),
        "next_obs": slice(obs_dim, 2 * obs_dim),
        "actions": 2 * obs_dim,
        "rewards": 2 * obs_dim + 1,
        "dones": 2 * obs_dim + 2,
    }


class VectorDoubleDQN:
    """S Double DQN agents, one per seed and environment, trained in lock-step.

    Args:
        envs: one environment per agent (``envs.num_envs == len(seeds)``).
        shaper: the reward every agent learns from (BHNR or a baseline).
        signal_map: names to observation indices or functions, for the shaper.
        settings: the learner, the same for every agent.
        seeds: one per agent: its weights, resets' order of draws, actions and batches.
        partial_length: τ_p, for BHNR.
        sliding: BHNR's sliding variant.
        normalize: rescales the delivered rewards (:mod:`stlreward.shaping.normalize`).
        statistics: fed every recorded step and delivered reward (the recorder's option of
            that name; agent k is sub-environment k), for training logs.
        recorder: instead of ``shaper`` (then None) and the recorder options above, a recorder
            of one sub-environment per agent built by the caller, e.g. a
            :class:`~stlreward.shaping.RecorderGroup` that gives each block of agents its own
            reward (the arms of a study in one batch).

    Raises:
        LearnerError: bad settings, seeds that do not match the environments, or both or
            neither of ``shaper`` and ``recorder``.
    """

    def __init__(
        self,
        envs: AgentEnvs,
        shaper: Any,
        signal_map: Mapping[str, SignalSource] | None,
        settings: DQNSettings,
        seeds: Sequence[int],
        *,
        partial_length: int | None = None,
        sliding: bool = False,
        normalize: RewardNormalizer | None = None,
        statistics: RewardStatistics | None = None,
        recorder: PartialSignalRecorder | RecorderGroup | None = None,
    ) -> None:
        if envs.num_envs != len(seeds):
            raise LearnerError(
                f"one environment per agent: {envs.num_envs} environments, {len(seeds)} seeds"
            )
        if (shaper is None) == (recorder is None):
            raise LearnerError("give a shaper or a recorder (one of the two)")
        if recorder is not None and recorder.num_envs != len(seeds):
            raise LearnerError(
                f"the recorder has {recorder.num_envs} sub-environments for {len(seeds)} agents"
            )
        self.envs, self.settings, self.seeds = envs, settings, list(seeds)
        self.recorder = (
            recorder
            if recorder is not None
            else PartialSignalRecorder(
                shaper,
                signal_map,
                len(seeds),
                partial_length=partial_length,
                sliding=sliding,
                normalize=normalize,
                statistics=statistics,
            )
        )
        if settings.buffer_size <= self.recorder.max_delay:
            raise LearnerError(
                f"buffer_size={settings.buffer_size} holds fewer steps per agent than a partial "
                f"signal ({self.recorder.max_delay + 1}): no transition would ever be complete; "
                "raise buffer_size"
            )
        self._obs = envs.reset()
        agents, obs_dim = self._obs.shape
        sizes = [obs_dim, *settings.net_arch, settings.n_actions]
        self.q_net = BatchedMLP(sizes, self.seeds)
        self.q_net_target = copy.deepcopy(self.q_net)
        # fused: one kernel per parameter for the whole update, about 3x faster than foreach on
        # these small tensors (SB3 uses the per-tensor loop; the arithmetic is the same, tested
        # against it to float tolerance)
        self.optimizer = torch.optim.Adam(
            self.q_net.parameters(), lr=settings.learning_rate, fused=True
        )
        # [seed, 1]: apart from the environments' streams, which a caller may seed with seed
        self._streams = AgentStreams([[seed, 1] for seed in self.seeds])
        rows = settings.buffer_size
        # One float32 table, each field a view of its columns, so that a batch is one gather
        # (actions are small integers, exact in float32).
        self._table = np.zeros((agents, rows, 2 * obs_dim + 3), dtype=np.float32)
        self._columns = _columns(obs_dim)
        self._buffer = self._fields()
        self.complete = np.zeros((agents, rows), dtype=bool)
        self._unrecorded: list[tuple[Any, ...]] = []  # steps not yet handed to the recorder
        self._pos = self._size = 0
        self.num_timesteps = 0
        self.episodes = np.zeros(agents, dtype=np.int64)
        self.losses = np.zeros(agents)

    @property
    def num_agents(self) -> int:
        """S."""
        return len(self.seeds)

    def exploration_rate(self, steps_done: int, total: int) -> float:
        """ε for the action after ``steps_done`` of ``total`` env steps (SB3's linear schedule)."""
        s = self.settings
        elapsed = steps_done / total
        if elapsed > s.exploration_fraction:
            return s.exploration_final_eps
        slope = (s.exploration_final_eps - s.exploration_initial_eps) / s.exploration_fraction
        return s.exploration_initial_eps + elapsed * slope

    def greedy(self, obs: ArrayLike) -> NDArray[np.int64]:
        """Every agent's greedy action for its own observations ``(S, B, obs_dim)``: ``(S, B)``."""
        q = self.q_net.forward_numpy(obs)
        actions: NDArray[np.int64] = q.argmax(axis=-1)
        return actions

    @denormals_flushed()
    def learn(
        self,
        total_timesteps: int,
        *,
        env_reward: Callable[[AgentStep], ArrayLike] | None = None,
        on_step: Callable[[VectorDoubleDQN, AgentStep], None] | None = None,
    ) -> None:
        """Train every agent for ``total_timesteps`` env steps (each), with subnormal floats
        flushed to zero (:func:`~stlreward.learners.batched.denormals_flushed`: they slowed
        Adam's step several-fold).

        Args:
            env_reward: the environment's reward of a step, ``(S,)``, for shapers that read it
                (EnvReward, the vanilla arm).
            on_step: called after every env step (logging, evaluation, progress).
        """
        s = self.settings
        while self.num_timesteps < total_timesteps:
            actions = self._act(self.exploration_rate(self.num_timesteps, total_timesteps))
            step = self.envs.step(actions)
            self.num_timesteps += 1
            self._store(step, actions, None if env_reward is None else env_reward(step))
            self._obs = step.obs
            ended = step.terminated | step.truncated
            self.episodes += ended
            self._sync_targets(ended)
            if on_step is not None:
                on_step(self, step)
            if self.num_timesteps % s.train_freq == 0:
                self.record_steps()
                if self.num_timesteps > s.learning_starts:
                    self.train_step()
        self.record_steps()

    def _act(self, epsilon: float) -> NDArray[np.int64]:
        explore, random_action = self._streams.uniform(2).T
        n_actions = self.settings.n_actions
        randoms: NDArray[np.int64] = np.minimum(
            (random_action * n_actions).astype(np.int64), n_actions - 1
        )
        if self.num_timesteps < self.settings.learning_starts:
            return randoms
        greedy = self.greedy(self._obs[:, None, :])[:, 0]
        chosen: NDArray[np.int64] = np.where(explore < epsilon, randoms, greedy)
        return chosen

    def _store(self, step: AgentStep, actions: NDArray[np.int64], env_rewards: Any) -> None:
        row, buffer = self._pos, self._buffer
        buffer["obs"][:, row] = self._obs
        buffer["next_obs"][:, row] = step.next_obs
        buffer["actions"][:, row] = actions
        buffer["dones"][:, row] = step.terminated
        self.complete[:, row] = False
        self._pos = (row + 1) % self.settings.buffer_size
        self._size = min(self._size + 1, self.settings.buffer_size)
        self._unrecorded.append((step.next_obs, step.terminated, step.truncated, env_rewards, row))

    def record_steps(self) -> None:
        """Hand the steps since the last call to the recorder in one batch, and store the
        rewards it delivers. Called before every gradient step, so that batches are drawn from
        exactly the transitions complete by then (the recorder's ``add_steps`` delivers what
        one ``add`` per step would). Call it before reading the recorder's ``statistics``
        between gradient steps."""
        if not self._unrecorded:
            return
        next_obs, terminated, truncated, env_rewards, rows = zip(*self._unrecorded, strict=True)
        self._unrecorded.clear()
        delivery = self.recorder.add_steps(
            np.stack(next_obs),
            np.stack(terminated),
            np.stack(truncated),
            env_rewards=None if env_rewards[0] is None else np.stack(env_rewards),
            payloads=np.array(rows, dtype=np.int64),
        )
        if len(delivery):
            delivered = delivery.payloads.astype(np.int64)
            self._buffer["rewards"][delivery.envs, delivered] = delivery.rewards
            self.complete[delivery.envs, delivered] = True

    def _sync_targets(self, ended: NDArray[np.bool_]) -> None:
        s = self.settings
        if s.target_update_unit == "steps":
            if self.num_timesteps % s.target_update == 0:
                self.q_net_target.copy_agents_(self.q_net)
            return
        due = np.flatnonzero(ended & (self.episodes % s.target_update == 0))
        if due.size:
            self.q_net_target.copy_agents_(self.q_net, torch.as_tensor(due))

    def __getstate__(self) -> dict[str, Any]:
        # the field views are rebuilt on load: pickled, they would become copies of the table
        return {key: value for key, value in self.__dict__.items() if key != "_buffer"}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._buffer = self._fields()

    def _fields(self) -> dict[str, NDArray[Any]]:
        """Each field of the replay table as a view of its columns."""
        return {name: self._table[..., column] for name, column in self._columns.items()}

    def sample(self) -> Transition:
        """A batch per agent, uniform with replacement over its complete transitions.

        Raises:
            LearnerError: an agent has no complete transition yet (``learning_starts`` below
                the shaper's delay).
        """
        # An agent's incomplete rows are its newest few (its open partial signal): draw among
        # the older ones, oldest first from the row after the newest.
        counts = self._size - self.recorder.pending
        if counts.min() < 1:
            raise LearnerError(
                f"agent {int(counts.argmin())} has no transition with a complete partial signal "
                f"after {self.num_timesteps} steps; set learning_starts >= "
                f"{self.recorder.max_delay + 1}"
            )
        offsets = self._streams.integers(counts, self.settings.batch_size)
        start = (self._pos - self._size) % self.settings.buffer_size
        rows = (start + offsets) % self.settings.buffer_size
        # one gather of whole rows from the flattened table: np.take on one axis is about 3x
        # the speed of the (agents, rows) fancy index that selects the same rows
        flat = self._table.reshape(-1, self._table.shape[-1])
        picked = np.arange(self.num_agents)[:, None] * self.settings.buffer_size + rows
        table = torch.from_numpy(np.take(flat, picked.ravel(), axis=0).reshape(*rows.shape, -1))
        obs, actions, next_obs, rewards, dones = (
            table[..., self._columns[key]]
            for key in ("obs", "actions", "next_obs", "rewards", "dones")
        )
        return Transition(obs, actions.long(), next_obs, rewards, dones)

    def td_target(self, batch: Transition) -> torch.Tensor:
        """``r + γ (1 − done) Q_target(s', a*)``, shape ``(S, batch)``, without gradient."""
        with torch.no_grad():
            next_q_target = self.q_net_target(batch.next_obs)
            if self.settings.double_q:  # the online network selects, the target evaluates
                best = self.q_net(batch.next_obs).argmax(dim=-1, keepdim=True)
                next_q = next_q_target.gather(-1, best)[..., 0]
            else:
                next_q = next_q_target.max(dim=-1).values
            target: torch.Tensor = batch.rewards + (1 - batch.dones) * self.settings.gamma * next_q
            return target

    def train_step(self, batch: Transition | None = None) -> torch.Tensor:
        """One gradient step of every agent on a batch (default: :meth:`sample`).

        Returns:
            Each agent's loss before the step, shape ``(S,)``.
        """
        batch = self.sample() if batch is None else batch
        target = self.td_target(batch)
        current = self.q_net(batch.obs).gather(-1, batch.actions[..., None])[..., 0]
        if self.settings.loss == "mse":
            per_agent = (current - target).pow(2).mean(dim=1)
        else:
            per_agent = torch.nn.functional.smooth_l1_loss(current, target, reduction="none").mean(
                dim=1
            )
        self.optimizer.zero_grad()
        per_agent.sum().backward()
        clip_grad_norm_per_agent(self.q_net.parameters(), self.settings.max_grad_norm)
        self.optimizer.step()
        losses: torch.Tensor = per_agent.detach()
        self.losses = losses.numpy()
        return losses
