"""Where trained policies stop: each run's saved policy flown on the held-out episodes.

For every run folder under ROOT with a ``policy.pt`` (a vectorised quadrotor run), or every
``*.pt`` file in ROOT (the policies ``explore.py --policies`` saves), flies the evaluation
episodes of the resolved config (ROOT's ``config.json``, or ``--config``) again with that
policy and prints, over the last second of each episode, as medians over the episodes:

* ``offset``: the mean offset from the goal, its length; ``below`` its height part (positive:
  below the goal) and ``horizontal`` its horizontal length;
* ``spread``: how far the position wanders about that mean;
* ``body_bias``: the horizontal offset turned into the frame of the quadrotor's heading (yaw):
  the part of the offset a policy keeps whatever its heading;
* ``misses_resting_outside`` / ``misses_inside_on_average``: the shares of the episodes
  (not medians) that miss hold with their mean offset outside the 5-cm radius, or with it
  inside (they arrive late or wander out);
* ``closing_10_20cm`` / ``closing_20_50cm``: the median speed towards the goal (m/s) over the
  steps 10-20 cm and 20-50 cm from it, over the whole episodes: how fast the approach ends;
* ``follows_goal``: the correlation over the episodes between the goal's x (and y) and the
  offset's, averaged over the two axes: near 0 when where a policy stops does not depend on
  where the goal is;

then the medians over each arm's seeds::

    python docs/results/quadrotor-ablation/offsets.py runs/quadrotor-v7
    python docs/results/quadrotor-ablation/offsets.py runs/abl/v35s0 \
        --config runs/quadrotor-memory/config.json
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import numpy as np
import torch

from stlreward.envs.quadrotor_v0 import DT
from stlreward.experiments.config import load_config
from stlreward.learners.ppo import PPOAgent
from stlreward.studies import quadrotor as q

LAST_SECOND = round(q.HOLD_TIME / DT)  # the steps over which hold is judged (200 at 200 Hz)
YAW = 5  # observation index of the yaw angle (roll, pitch, yaw at 3, 4, 5)


def offsets(states: np.ndarray) -> dict[str, float]:
    """Medians over episodes of the last second (observations ``(E, T, obs)``), over the
    episodes that ran to the time limit (one that left the region has no last second)."""
    last = states[:, -LAST_SECOND:]
    last = last[~np.isnan(last[:, :, 0:3]).any(axis=(1, 2))]  # episodes that ran to the end
    relative = goal_offset(last)
    mean = relative.mean(axis=1)
    spread = np.linalg.norm(relative - mean[:, None], axis=2).mean(axis=1)
    yaw = last[:, :, YAW].mean(axis=1)
    cos, sin = np.cos(yaw), np.sin(yaw)
    body = np.stack([cos * mean[:, 0] + sin * mean[:, 1], -sin * mean[:, 0] + cos * mean[:, 1]])
    goal = last[:, 0, 12:14]
    follows = [np.corrcoef(goal[:, axis], mean[:, axis])[0, 1] for axis in (0, 1)]
    distance = np.linalg.norm(relative, axis=2)
    closing = approach_speeds(states)
    rests_outside = np.linalg.norm(mean, axis=1) > q.GOAL_RADIUS
    held = (distance <= q.GOAL_RADIUS).all(axis=1)  # episode_metrics' hold
    return {
        "offset": float(np.median(np.linalg.norm(mean, axis=1))),
        "below": float(np.median(mean[:, 2])),
        "horizontal": float(np.median(np.linalg.norm(mean[:, :2], axis=1))),
        "spread": float(np.median(spread)),
        "body_bias": float(np.linalg.norm(np.median(body, axis=1))),
        "follows_goal": float(np.mean(follows)),
        # why the episodes that do not hold miss: at rest outside the radius, or inside it on
        # average but not over the whole last second (arrived late, or wanders out)
        "misses_resting_outside": float(rests_outside.mean()),
        "misses_inside_on_average": float((~held & ~rests_outside).mean()),
        **closing,
    }


def goal_offset(states: np.ndarray) -> np.ndarray:
    """The goal relative to the position in the world frame, from the paper's values (goal
    12:15, position 0:3): the appended ``g - x`` is in the heading frame under
    ``env.heading_frame``."""
    return states[..., 12:15] - states[..., 0:3]


def approach_speeds(states: np.ndarray) -> dict[str, float]:
    """Median speed towards the goal over the steps of all episodes 10-20 cm and 20-50 cm
    from it (values 6:9 of the observation are the world-frame velocity)."""
    relative, velocity = goal_offset(states), states[:, :, 6:9]
    distance = np.linalg.norm(relative, axis=2)
    with np.errstate(invalid="ignore", divide="ignore"):  # NaN: steps after an episode ended
        closing = (velocity * relative).sum(axis=2) / distance
    speeds = {}
    for low, high in ((0.1, 0.2), (0.2, 0.5)):
        band = (distance >= low) & (distance < high)
        median = float(np.median(closing[band])) if band.any() else float("nan")
        speeds[f"closing_{low * 100:.0f}_{high * 100:.0f}cm"] = median
    return speeds


def main() -> None:
    torch.set_num_threads(1)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", type=Path)
    parser.add_argument("--config", type=Path, help="default: ROOT/config.json")
    args = parser.parse_args()
    config = load_config(q.QuadrotorConfig, args.config or args.root / "config.json")
    policies = sorted(args.root.glob("*/policy.pt")) or sorted(args.root.glob("*.pt"))
    by_arm: dict[str, list[dict[str, float]]] = defaultdict(list)
    for policy in policies:
        name = policy.parent.name if policy.name == "policy.pt" else policy.stem
        agent = PPOAgent.load(policy)
        episodes = q.rollout(agent, config.evaluation, config.env, config.learner.gamma)
        row = offsets(episodes.states)
        by_arm[name.split("__")[0] if "__" in name else args.root.name].append(row)
        print(name, " ".join(f"{k} {v:.3f}" for k, v in row.items()), flush=True)
    for arm, rows in by_arm.items():
        medians = {k: float(np.median([r[k] for r in rows])) for k in rows[0]}
        print(
            f"{arm} ({len(rows)} seeds, medians) "
            + " ".join(f"{k} {v:.3f}" for k, v in medians.items())
        )


if __name__ == "__main__":
    main()
