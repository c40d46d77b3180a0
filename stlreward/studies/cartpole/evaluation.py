"""The cart-pole envs (the paper's eq. (4) reward) and the greedy evaluation of trained policies on
held-out episodes."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from stlreward.envs.cartpole_agents import RESET_BOUND, SeededCartPoles
from stlreward.semantics import robustness
from stlreward.studies.cartpole.config import DT, ENV_ID, SIGNALS, SPEC, EvaluationConfig

# ----------------------------------------------------------------------------------------------
# The env


class VanillaReward(gym.Wrapper[Any, Any, Any, Any]):
    """Eq. (4): +1 per step, −10 when the episode terminates (not when it is truncated)."""

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        obs, _, terminated, truncated, info = self.env.step(action)
        return obs, (-10.0 if terminated else 1.0), terminated, truncated, info


def make_env(seed: int) -> gym.Env[Any, Any]:
    """CartPole-v1 with the vanilla reward (4), the same for every arm: the STL arms' buffers
    replace the reward, and SB3's Monitor logs the vanilla return for all of them."""
    env = VanillaReward(gym.make(ENV_ID))
    env.reset(seed=seed)
    env.action_space.seed(seed)
    return env


# ----------------------------------------------------------------------------------------------
# Evaluation


def evaluate(model: Any, evaluation: EvaluationConfig) -> dict[str, np.ndarray]:
    """Run the greedy policy on the fixed evaluation episodes; per-episode metrics.

    Returns:
        Arrays of shape ``(episodes,)``: ``length``; ``satisfied`` (1 where spec (5) holds under
        classical semantics, ρ > 0); ``drift_x`` and ``drift_x_dot`` (mean |x| and |ẋ| over the
        last 100 steps); ``inside`` (share of steps with |θ| < 2° and |x| < 0.5).
    """
    envs = [gym.make(ENV_ID) for _ in range(evaluation.episodes)]
    obs = np.stack([env.reset(seed=evaluation.seed + i)[0] for i, env in enumerate(envs)])
    traces: list[list[np.ndarray]] = [[] for _ in envs]
    active = np.ones(len(envs), dtype=bool)
    while active.any():
        # One batched forward pass for all episodes still running.
        actions, _ = model.predict(obs[active], deterministic=True)
        for i, action in zip(np.flatnonzero(active), actions, strict=True):
            obs[i], _, terminated, truncated, _ = envs[i].step(int(action))
            traces[i].append(obs[i].copy())  # a step's sample is the state its action reached
            active[i] = not (terminated or truncated)
    metrics = [_episode_metrics(np.asarray(trace, dtype=np.float64)) for trace in traces]
    return {key: np.array([m[key] for m in metrics]) for key in metrics[0]}


def evaluate_agents(
    greedy: Callable[[NDArray[np.float32]], NDArray[np.int64]],
    agents: int,
    evaluation: EvaluationConfig,
) -> list[dict[str, np.ndarray]]:
    """:func:`evaluate` for S agents at once: ``greedy`` maps ``(S, episodes, 4)`` observations
    to ``(S, episodes)`` actions. The episodes are the same fixed ones (``CartPole-v1`` reset
    with seeds ``evaluation.seed + i``), stepped together; one metrics dict per agent."""
    episodes = evaluation.episodes
    starts = np.stack(
        [  # CartPole-v1's reset(seed=s): uniform in [-0.05, 0.05] from default_rng(s)
            np.random.default_rng(evaluation.seed + i).uniform(-RESET_BOUND, RESET_BOUND, 4)
            for i in range(episodes)
        ]
    )
    envs = SeededCartPoles([0] * (agents * episodes))
    obs = envs.set_states(np.tile(starts, (agents, 1)))
    states, active = [], np.ones(agents * episodes, dtype=bool)
    lengths = np.zeros(agents * episodes, dtype=np.int64)
    while active.any():
        step = envs.step(greedy(obs.reshape(agents, episodes, 4)).reshape(-1))
        states.append(step.next_obs)  # a step's sample is the state its action reached
        lengths += active
        active &= ~(step.terminated | step.truncated)
        obs = step.obs
    trace = np.stack(states, axis=1).astype(np.float64)  # (agents · episodes, T, 4)
    metrics = [_episode_metrics(trace[i, : lengths[i]]) for i in range(agents * episodes)]
    return [
        {
            key: np.array([m[key] for m in metrics[k * episodes : (k + 1) * episodes]])
            for key in metrics[0]
        }
        for k in range(agents)
    ]


def _episode_metrics(states: np.ndarray) -> dict[str, float]:
    signals = {name: states[:, index] for name, index in SIGNALS.items()}
    rho = robustness(SPEC, signals, "classical", DT)[0]
    tail = states[-100:]
    inside = (np.abs(states[:, 2]) < math.radians(2)) & (np.abs(states[:, 0]) < 0.5)
    return {
        "length": float(len(states)),
        "satisfied": float(rho > 0),
        "drift_x": float(np.abs(tail[:, 0]).mean()),
        "drift_x_dot": float(np.abs(tail[:, 1]).mean()),
        "inside": float(inside.mean()),
    }
