"""Do the saved policies sink below their goals because exploration noise is missing?

Thrust grows as the rotor speed squared, so a policy trained with Gaussian noise on its rotor
commands gets E[ω²] > E[ω]² of thrust; flown deterministically it would get less and could sit
lower. This flies each of the first N vanilla policies of a run on the held-out episodes
twice, with its mean action and with its own exploration noise, and prints the last-second
offsets (``offsets.py``) and the hold and success rates of both::

    python docs/results/quadrotor-ablation/noisy.py runs/quadrotor-v5 4
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np
import torch
from offsets import offsets

from stlreward.experiments.config import load_config
from stlreward.learners.ppo import PPOAgent
from stlreward.studies import quadrotor as q


class Noisy:
    """An agent that samples its actions even when asked for the deterministic ones."""

    def __init__(self, agent: PPOAgent) -> None:
        self.agent = agent

    def predict(self, obs: Any, deterministic: bool = True) -> tuple[np.ndarray, None]:
        return self.agent.predict(obs, deterministic=False)


def main() -> None:
    torch.set_num_threads(1)
    torch.manual_seed(0)
    root, count = Path(sys.argv[1]), int(sys.argv[2])
    config = load_config(q.QuadrotorConfig, root / "config.json")
    for seed in range(count):
        agent = PPOAgent.load(root / f"vanilla__seed{seed}" / "policy.pt")
        for name, model in (("mean", agent), ("noisy", Noisy(agent))):
            episodes = q.rollout(model, config.evaluation, config.env, config.learner.gamma)
            metrics = q.episode_metrics(episodes)
            row = " ".join(f"{k} {v:.3f}" for k, v in offsets(episodes.states).items())
            print(
                f"seed {seed} {name:5} {row} hold {np.mean(metrics['hold']):.2f} "
                f"success {np.mean(metrics['success']):.2f}",
                flush=True,
            )


if __name__ == "__main__":
    main()
