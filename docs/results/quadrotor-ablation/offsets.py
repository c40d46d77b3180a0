"""Where trained policies stop: each run's saved policy flown on the held-out episodes.

For every run folder under RUN_ROOT with a ``policy.pt`` (a vectorised quadrotor run), flies the
evaluation episodes of the folder's resolved ``config.json`` again with that policy and prints,
over the last second of each episode, the mean offset from the goal (its length, its height
part: positive = below the goal, its horizontal part) and the spread of the position about
that mean, as medians over the episodes; then the medians over each arm's seeds::

    python docs/results/quadrotor-ablation/offsets.py runs/quadrotor-v5
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import numpy as np
import torch

from stlreward.experiments import quadrotor as q
from stlreward.experiments.config import load_config
from stlreward.learners.ppo import PPOAgent

LAST_SECOND = 200  # steps at 200 Hz


def offsets(states: np.ndarray) -> dict[str, float]:
    """Median over episodes of the last second's offset (observations ``(E, T, obs)``, whose
    values 16:19 are the goal relative to the position), over the episodes that ran to the
    time limit (one that left the region has no last second)."""
    relative = states[:, -LAST_SECOND:, 16:19]
    relative = relative[~np.isnan(relative).any(axis=(1, 2))]  # episodes that ran to the end
    mean = relative.mean(axis=1)
    spread = np.linalg.norm(relative - mean[:, None], axis=2).mean(axis=1)
    return {
        "offset": float(np.median(np.linalg.norm(mean, axis=1))),
        "below": float(np.median(mean[:, 2])),
        "horizontal": float(np.median(np.linalg.norm(mean[:, :2], axis=1))),
        "spread": float(np.median(spread)),
    }


def main() -> None:
    torch.set_num_threads(1)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", type=Path)
    args = parser.parse_args()
    config = load_config(q.QuadrotorConfig, args.root / "config.json")
    by_arm: dict[str, list[dict[str, float]]] = defaultdict(list)
    for policy in sorted(args.root.glob("*/policy.pt")):
        agent = PPOAgent.load(policy)
        episodes = q.rollout(agent, config.evaluation, config.env, config.learner.gamma)
        row = offsets(episodes.states)
        by_arm[policy.parent.name.split("__")[0]].append(row)
        print(policy.parent.name, " ".join(f"{k} {v:.3f}" for k, v in row.items()), flush=True)
    for arm, rows in by_arm.items():
        medians = {k: float(np.median([r[k] for r in rows])) for k in rows[0]}
        print(
            f"{arm} ({len(rows)} seeds, medians) "
            + " ".join(f"{k} {v:.3f} m" for k, v in medians.items())
        )


if __name__ == "__main__":
    main()
