"""Does a policy hold its yaw, and does holding it for the policy rescue a seed that misses?

For each seed given, loads ``ROOT/vanilla__seed<N>/policy.pt`` and prints

* its yaw torque command at its goal, at rest with zero rates, for a range of yaws: the
  rotor-speed actions of M2 and M4 (whose drag turns the body about +z) minus those of M1 and
  M3. A policy that holds its yaw commands a torque back towards 0 (negative for a positive
  yaw); one that does not gives about the same command at every yaw;
* its held-out hold as it is, and with the yaw part of its commands replaced by a PD loop on
  the yaw and the yaw rate (the other three combinations of the four commands unchanged)::

    python docs/results/quadrotor-ablation/yaw_probe.py runs/quadrotor-v14 50,52,51
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np
import torch

from stlreward.envs import QuadrotorVectorEnv
from stlreward.envs._dynamics import quaternion_to_euler
from stlreward.experiments.config import load_config
from stlreward.learners.ppo import PPOAgent
from stlreward.studies import quadrotor as q

YAW, YAW_RATE = 5, 11  # observation indices of the yaw angle and the body rate r
TURN = np.array([-1.0, 1.0, -1.0, 1.0])  # M1..M4's share of a torque about +z
YAWS = np.array([-2.5, -1.0, -0.3, 0.0, 0.3, 1.0, 2.5])
PD_GAINS = ((1.5, 0.5), (3.0, 1.0))  # (per rad, per rad/s) in action units


class YawHeld:
    """``agent`` with the yaw part of its commands set by a PD loop on yaw and yaw rate."""

    def __init__(self, agent: PPOAgent, k_yaw: float, k_rate: float) -> None:
        self.agent, self.k_yaw, self.k_rate = agent, k_yaw, k_rate

    def predict(self, obs: np.ndarray, deterministic: bool = True) -> tuple[np.ndarray, Any]:
        actions, state = self.agent.predict(obs, deterministic=deterministic)
        own = actions @ TURN / 4.0
        wanted = -(self.k_yaw * obs[:, YAW] + self.k_rate * obs[:, YAW_RATE]) / 4.0
        return (actions + np.outer(wanted - own, TURN)).astype(np.float32), state


def yaw_torque(agent: PPOAgent, config: q.QuadrotorConfig) -> np.ndarray:
    """The policy's yaw torque command at each of ``YAWS``, at its goal, at rest."""
    envs = QuadrotorVectorEnv(len(YAWS), task=config.env.task(config.learner.gamma))
    envs.reset(seed=0)
    batch = envs._batch
    batch.state[:, :] = 0.0
    batch.state[2, :] = 1.0
    batch.goal[:, :] = batch.state[0:3]
    batch.state[6, :], batch.state[9, :] = np.cos(YAWS / 2), np.sin(YAWS / 2)  # about z
    batch.state[13:17, :] = batch.params.hover_rotor_speed
    batch.euler = quaternion_to_euler(batch.state[6:10])
    batch.error_integral[:] = 0.0
    actions, _ = agent.predict(batch.observations(), deterministic=True)
    return np.asarray(actions @ TURN)


def main() -> None:
    torch.set_num_threads(1)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", type=Path)
    parser.add_argument("seeds", help="comma-separated, e.g. 50,52,51")
    args = parser.parse_args()
    config = load_config(q.QuadrotorConfig, args.root / "config.json")
    for seed in args.seeds.split(","):
        agent = PPOAgent.load(args.root / f"vanilla__seed{seed}" / "policy.pt")
        torque = yaw_torque(agent, config)
        torques = " ".join(f"{y:+.1f}:{t:+.2f}" for y, t in zip(YAWS, torque, strict=True))
        holds = []
        for model, name in [(agent, "as is")] + [
            (YawHeld(agent, kp, kd), f"yaw PD {kp}/{kd}") for kp, kd in PD_GAINS
        ]:
            episodes = q.rollout(model, config.evaluation, config.env, config.learner.gamma)
            holds.append(f"{name} {q.episode_metrics(episodes)['hold'].mean():.2f}")
        print(f"seed {seed}: yaw torque at yaw {torques}; hold {', '.join(holds)}", flush=True)


if __name__ == "__main__":
    main()
