"""PPO on CartPole-v1 with BHNR rewards through the recorder (CleanRL style).

BHNR's reward of a step is the robustness of the spec's φ on the rest of its partial signal, so
it is known only once the partial signal is complete: no wrapper can hand it out at step time.
``sr.PartialSignalRecorder`` takes every step and hands back the steps whose rewards became
known; each carries a payload (here its row of the rollout) so its reward lands in the right
cell. At the end of a rollout the open partial signals are cut (``flush``), as SB3's rollout
buffer does, so that every step of the rollout has its reward before advantages are computed.

Run: ``python examples/cleanrl_ppo_bhnr.py --total-timesteps 100000``.
"""

from __future__ import annotations

import argparse
import random
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from torch import nn
from torch.distributions.categorical import Categorical

import stlreward as sr

SPEC = "G(F(abs(x_dot) < 0.01) & abs(theta) < 2 deg & abs(x) < 0.5)"  # the paper's (5)
SIGNALS = {"x": 0, "x_dot": 1, "theta": 2}


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--total-timesteps", type=int, default=100_000)
    parser.add_argument("--num-envs", type=int, default=4)
    parser.add_argument("--num-steps", type=int, default=128, help="rollout steps per env")
    parser.add_argument("--partial-length", type=int, default=16, help="τ_p")
    parser.add_argument("--learning-rate", type=float, default=2.5e-4)
    parser.add_argument("--gamma", type=float, default=0.99)
    parser.add_argument("--gae-lambda", type=float, default=0.95)
    parser.add_argument("--num-minibatches", type=int, default=4)
    parser.add_argument("--update-epochs", type=int, default=4)
    parser.add_argument("--clip-coef", type=float, default=0.2)
    parser.add_argument("--ent-coef", type=float, default=0.01)
    parser.add_argument("--vf-coef", type=float, default=0.5)
    return parser.parse_args(argv)


def layer(inputs: int, outputs: int, std: float = float(np.sqrt(2))) -> nn.Linear:
    linear = nn.Linear(inputs, outputs)
    nn.init.orthogonal_(linear.weight, std)
    nn.init.constant_(linear.bias, 0.0)
    return linear


class Agent(nn.Module):
    def __init__(self, obs_dim: int, actions: int) -> None:
        super().__init__()
        self.critic = nn.Sequential(
            layer(obs_dim, 64), nn.Tanh(), layer(64, 64), nn.Tanh(), layer(64, 1, 1.0)
        )
        self.actor = nn.Sequential(
            layer(obs_dim, 64), nn.Tanh(), layer(64, 64), nn.Tanh(), layer(64, actions, 0.01)
        )

    def value(self, x: torch.Tensor) -> torch.Tensor:
        return self.critic(x).squeeze(-1)  # type: ignore[no-any-return]

    def act(self, x: torch.Tensor, action: torch.Tensor | None = None) -> tuple[torch.Tensor, ...]:
        dist = Categorical(logits=self.actor(x))
        if action is None:
            action = dist.sample()
        return action, dist.log_prob(action), dist.entropy(), self.value(x)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Train; return each rollout's states reached, flags, validity and BHNR rewards."""
    args = parse_args(argv)
    random.seed(args.seed)
    np.random.seed(args.seed)
    torch.manual_seed(args.seed)
    n, steps = args.num_envs, args.num_steps

    envs = gym.make_vec("CartPole-v1", num_envs=n, vectorization_mode="sync")
    shaper = sr.BHNR(SPEC, semantics="filtering", dt=0.02)
    recorder = sr.PartialSignalRecorder(shaper, SIGNALS, n, partial_length=args.partial_length)
    obs_dim, actions = envs.single_observation_space.shape[0], int(envs.single_action_space.n)
    agent = Agent(obs_dim, actions)
    optimizer = torch.optim.Adam(agent.parameters(), lr=args.learning_rate, eps=1e-5)

    obs_buf = torch.zeros((steps, n, obs_dim))
    action_buf = torch.zeros((steps, n), dtype=torch.long)
    logprob_buf, value_buf = torch.zeros((steps, n)), torch.zeros((steps, n))
    done_buf = torch.zeros((steps, n))
    rewards = np.zeros((steps, n))
    rollouts: list[dict[str, np.ndarray]] = []

    obs, _ = envs.reset(seed=args.seed)
    next_obs, next_done = torch.as_tensor(obs), torch.zeros(n)
    resetting = np.zeros(n, dtype=bool)  # next-step autoreset: a reset step is no transition
    for _ in range(args.total_timesteps // (n * steps)):
        valid = np.zeros((steps, n), dtype=bool)
        reached = np.zeros((steps, n, obs_dim))
        terminated_buf, truncated_buf = np.zeros((steps, n), bool), np.zeros((steps, n), bool)
        rewards[:] = 0.0

        def store(delivery: sr.shaping.Delivery) -> None:
            for env, row, reward in zip(
                delivery.envs, delivery.payloads, delivery.rewards, strict=True
            ):
                rewards[row, env] = reward

        for t in range(steps):
            obs_buf[t], done_buf[t] = next_obs, next_done
            with torch.no_grad():
                action, logprob, _, value = agent.act(next_obs)
            action_buf[t], logprob_buf[t], value_buf[t] = action, logprob, value
            obs_np, _, terminated, truncated, info = envs.step(action.numpy())
            # The env's own reward is dropped: BHNR's rewards come from the recorder.
            store(
                recorder.add(
                    obs_np, terminated, truncated, info, payloads=[t] * n, active=~resetting
                )
            )
            valid[t], reached[t] = ~resetting, obs_np
            terminated_buf[t], truncated_buf[t] = terminated, truncated
            resetting = terminated | truncated
            next_obs, next_done = (
                torch.as_tensor(obs_np),
                torch.as_tensor(resetting, dtype=torch.float32),
            )
        store(recorder.flush())  # every step of the rollout gets its reward now
        rollouts.append(
            {
                "reached": reached,
                "terminated": terminated_buf,
                "truncated": truncated_buf,
                "valid": valid,
                "rewards": rewards.copy(),
            }
        )

        # Generalised advantage estimation, as CleanRL's PPO.
        reward_t = torch.as_tensor(rewards, dtype=torch.float32)
        with torch.no_grad():
            next_value = agent.value(next_obs)
            advantages, last = torch.zeros((steps, n)), torch.zeros(n)
            for t in reversed(range(steps)):
                nonterminal = 1.0 - (next_done if t == steps - 1 else done_buf[t + 1])
                following = next_value if t == steps - 1 else value_buf[t + 1]
                delta = reward_t[t] + args.gamma * following * nonterminal - value_buf[t]
                last = delta + args.gamma * args.gae_lambda * nonterminal * last
                advantages[t] = last
            returns = advantages + value_buf

        # Reset steps are no transitions: left out of the update.
        rows = torch.as_tensor(np.flatnonzero(valid.reshape(-1)))
        b_obs, b_actions = obs_buf.reshape(-1, obs_dim)[rows], action_buf.reshape(-1)[rows]
        b_logprobs, b_adv = logprob_buf.reshape(-1)[rows], advantages.reshape(-1)[rows]
        b_returns = returns.reshape(-1)[rows]
        size = len(rows)
        minibatch = max(1, size // args.num_minibatches)
        for _ in range(args.update_epochs):
            order = torch.randperm(size)
            for start in range(0, size, minibatch):
                mb = order[start : start + minibatch]
                _, logprob, entropy, value = agent.act(b_obs[mb], b_actions[mb])
                ratio = (logprob - b_logprobs[mb]).exp()
                adv = (b_adv[mb] - b_adv[mb].mean()) / (b_adv[mb].std() + 1e-8)
                policy_loss = torch.max(
                    -adv * ratio, -adv * ratio.clamp(1 - args.clip_coef, 1 + args.clip_coef)
                ).mean()
                value_loss = 0.5 * ((value - b_returns[mb]) ** 2).mean()
                loss = policy_loss - args.ent_coef * entropy.mean() + args.vf_coef * value_loss
                optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(agent.parameters(), 0.5)
                optimizer.step()
        print(f"rollout {len(rollouts)}: mean BHNR reward {rewards[valid].mean():.3f}")

    envs.close()
    return {"rollouts": rollouts, "shaper": shaper, "partial_length": args.partial_length}


if __name__ == "__main__":
    main()
