"""DQN on CartPole-v1 with a step-time STL reward from a Gymnasium wrapper (CleanRL style).

The env's reward is replaced by the robustness of a past-time spec at each step, computed
online by ``stlreward.wrappers.vector.STLReward`` (an ``sr.Monitor`` underneath): the pole has
stayed within 0.2 rad for the last 10 steps, and the cart is within 1 m of the centre. Any RL
code that reads a Gymnasium vector env gets the STL reward this way; nothing else changes.

Run: ``python examples/cleanrl_dqn_stl_reward.py --total-timesteps 50000``.
"""

from __future__ import annotations

import argparse
import random
from typing import Any

import gymnasium as gym
import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from stlreward.wrappers.vector import STLReward

SPEC = "historically[0:10](abs(theta) < 0.2) and abs(x) < 1"
SIGNALS = {"x": 0, "theta": 2}


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--total-timesteps", type=int, default=50_000)
    parser.add_argument("--num-envs", type=int, default=4)
    parser.add_argument("--learning-rate", type=float, default=2.5e-4)
    parser.add_argument("--buffer-size", type=int, default=10_000)
    parser.add_argument("--gamma", type=float, default=0.99)
    parser.add_argument("--target-network-frequency", type=int, default=500)
    parser.add_argument("--batch-size", type=int, default=128)
    parser.add_argument("--start-e", type=float, default=1.0)
    parser.add_argument("--end-e", type=float, default=0.05)
    parser.add_argument("--exploration-fraction", type=float, default=0.5)
    parser.add_argument("--learning-starts", type=int, default=1_000)
    parser.add_argument("--train-frequency", type=int, default=10)
    return parser.parse_args(argv)


class QNetwork(nn.Module):
    def __init__(self, obs_dim: int, actions: int) -> None:
        super().__init__()
        self.network = nn.Sequential(
            nn.Linear(obs_dim, 120),
            nn.ReLU(),
            nn.Linear(120, 84),
            nn.ReLU(),
            nn.Linear(84, actions),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.network(x)  # type: ignore[no-any-return]


def linear_schedule(start: float, end: float, duration: float, t: int) -> float:
    return max(end, start + (end - start) * t / duration)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Train; return the first sub-env's episodes (states reached, STL rewards) and returns."""
    args = parse_args(argv)
    random.seed(args.seed)
    np.random.seed(args.seed)
    torch.manual_seed(args.seed)

    envs = gym.make_vec("CartPole-v1", num_envs=args.num_envs, vectorization_mode="sync")
    envs = STLReward(envs, SPEC, SIGNALS)  # the one line that puts the STL reward on
    envs = gym.wrappers.vector.RecordEpisodeStatistics(envs)
    obs_dim, actions = envs.single_observation_space.shape[0], int(envs.single_action_space.n)

    q_network = QNetwork(obs_dim, actions)
    optimizer = torch.optim.Adam(q_network.parameters(), lr=args.learning_rate)
    target_network = QNetwork(obs_dim, actions)
    target_network.load_state_dict(q_network.state_dict())

    # A plain ring buffer of transitions.
    size, filled, cursor = args.buffer_size, 0, 0
    buffer_obs = np.zeros((size, obs_dim), dtype=np.float32)
    buffer_next = np.zeros((size, obs_dim), dtype=np.float32)
    buffer_action = np.zeros(size, dtype=np.int64)
    buffer_reward = np.zeros(size, dtype=np.float32)
    buffer_done = np.zeros(size, dtype=np.float32)

    watched: list[tuple[list[np.ndarray], list[float]]] = [([], [])]  # sub-env 0, for checks
    returns: list[float] = []
    obs, _ = envs.reset(seed=args.seed)
    # Gymnasium's default autoreset: the step after an episode's end only resets that sub-env
    # (the wrapper gives it reward 0); it is no transition, so it is not stored.
    resetting = np.zeros(args.num_envs, dtype=bool)
    for global_step in range(0, args.total_timesteps, args.num_envs):
        epsilon = linear_schedule(
            args.start_e, args.end_e, args.exploration_fraction * args.total_timesteps, global_step
        )
        if random.random() < epsilon:
            action = envs.action_space.sample()
        else:
            with torch.no_grad():
                action = q_network(torch.as_tensor(obs)).argmax(dim=1).numpy()

        next_obs, rewards, terminations, truncations, infos = envs.step(action)
        ended = terminations | truncations
        if "episode" in infos:
            returns.extend(float(r) for r in infos["episode"]["r"][infos["_episode"]])

        for env in np.flatnonzero(~resetting):
            buffer_obs[cursor], buffer_next[cursor] = obs[env], next_obs[env]
            buffer_action[cursor], buffer_reward[cursor] = action[env], rewards[env]
            buffer_done[cursor] = terminations[env]
            cursor, filled = (cursor + 1) % size, min(filled + 1, size)
        if not resetting[0]:
            watched[-1][0].append(next_obs[0].copy())
            watched[-1][1].append(float(rewards[0]))
            if ended[0]:
                watched.append(([], []))
        obs, resetting = next_obs, ended

        if (
            global_step > args.learning_starts
            and global_step % args.train_frequency < args.num_envs
        ):
            batch = np.random.randint(0, filled, args.batch_size)
            with torch.no_grad():
                target_max = target_network(torch.as_tensor(buffer_next[batch])).max(dim=1).values
                td_target = torch.as_tensor(buffer_reward[batch]) + args.gamma * target_max * (
                    1 - torch.as_tensor(buffer_done[batch])
                )
            q = q_network(torch.as_tensor(buffer_obs[batch]))
            old_val = q.gather(1, torch.as_tensor(buffer_action[batch])[:, None]).squeeze(1)
            loss = F.mse_loss(td_target, old_val)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
        if global_step % args.target_network_frequency < args.num_envs:
            target_network.load_state_dict(q_network.state_dict())

    envs.close()
    episodes = [(np.array(s), np.array(r)) for s, r in watched if s]
    if returns:
        print(
            f"{len(returns)} episodes, mean STL return of the last 10: {np.mean(returns[-10:]):.2f}"
        )
    return {"episodes": episodes, "returns": returns}


if __name__ == "__main__":
    main()
