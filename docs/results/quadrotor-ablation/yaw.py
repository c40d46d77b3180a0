"""Hold against heading: do trained policies hold their goals less when their yaw has drifted?

Flies the saved ``policy.pt`` of every run of one arm (``--arm``, vanilla by default) under
each ROOT (with its ``config.json``) on the held-out episodes again and prints, per policy, its
hold, the mean |yaw| over the last second of the episodes it held and of those it missed, and
the median yaw rate |r| after the first second (a policy that spins); then, pooled over every
episode of every policy given, the hold in bands of that |yaw| (rad)::

    python docs/results/quadrotor-ablation/yaw.py runs/quadrotor-v12 runs/quadrotor-v12-s30
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from stlreward.envs.quadrotor_v0 import DT
from stlreward.experiments.config import load_config
from stlreward.learners.ppo import PPOAgent
from stlreward.studies import quadrotor as q

LAST_SECOND = round(q.HOLD_TIME / DT)
YAW, YAW_RATE = 5, 11  # observation indices of the yaw angle and the body rate r
BANDS = (0.0, 0.05, 0.1, 0.15, 0.25, np.inf)


def mean_or_nan(values: np.ndarray) -> float:
    """The mean, NaN for no values (a policy that held, or missed, every episode)."""
    return float(values.mean()) if values.size else float("nan")


def main() -> None:
    torch.set_num_threads(1)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("roots", type=Path, nargs="+")
    parser.add_argument("--arm", default="vanilla")
    args = parser.parse_args()
    yaws, holds = [], []
    for root in args.roots:
        config = load_config(q.QuadrotorConfig, root / "config.json")
        for policy in sorted(root.glob(f"{args.arm}__seed*/policy.pt")):
            episodes = q.rollout(
                PPOAgent.load(policy), config.evaluation, config.env, config.learner.gamma
            )
            hold = q.episode_metrics(episodes)["hold"]
            yaw = np.abs(episodes.states[:, -LAST_SECOND:, YAW].mean(axis=1))
            ran = ~np.isnan(yaw)  # an episode that left the region has no last second
            held, missed = ran & (hold == 1), ran & (hold == 0)
            spin = np.nanmedian(np.abs(episodes.states[:, LAST_SECOND:, YAW_RATE]))
            print(
                f"{root.name}/{policy.parent.name} hold {hold.mean():.2f} |yaw| over the last "
                f"second: held {mean_or_nan(yaw[held]):.3f}, "
                f"missed {mean_or_nan(yaw[missed]):.3f}; median |r| {spin:.3f} rad/s",
                flush=True,
            )
            yaws.append(yaw[ran])
            holds.append(hold[ran])
    yaw, hold = np.concatenate(yaws), np.concatenate(holds)
    for low, high in zip(BANDS[:-1], BANDS[1:], strict=True):
        band = (yaw >= low) & (yaw < high)
        share = mean_or_nan(hold[band])
        print(f"|yaw| in [{low}, {high}): {band.sum()} episodes, hold {share:.2f}")


if __name__ == "__main__":
    main()
