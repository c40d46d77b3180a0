"""BHNR rewards in a hand-written training loop: a Gymnasium vector env and the recorder.

The recorder is fed every step of every sub-environment and hands back the transitions whose
partial signal is complete, each with its own reward, ready for any learner's storage (here a
plain list). Run ``python examples/custom_training_loop.py --steps 500 [--sliding]``.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import stlreward as sr
from stlreward.shaping import PartialSignalRecorder

SPEC = "G(F(abs(x_dot) < 0.01) & abs(theta) < 2 deg & abs(x) < 0.5)"  # the paper's (5)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=500, help="vector-env steps")
    parser.add_argument("--num-envs", type=int, default=4)
    parser.add_argument("--partial-length", type=int, default=15, help="τ_p, the paper's 15")
    parser.add_argument("--sliding", action="store_true", help="each step sees the next τ_p")
    args = parser.parse_args()

    envs = gym.make_vec("CartPole-v1", num_envs=args.num_envs, vectorization_mode="sync")
    # Filtering rewards lie in [0, 1]; terminal_reward="worst" (the default) gives a failing
    # step 0, so ending an episode never beats going on.
    shaper = sr.BHNR(SPEC, semantics="filtering", dt=0.02)
    recorder = PartialSignalRecorder(
        shaper,
        {"x": 0, "x_dot": 1, "theta": 2},
        args.num_envs,
        partial_length=args.partial_length,
        sliding=args.sliding,
    )
    rng = np.random.default_rng(0)
    replay: list[tuple] = []  # (obs, action, reward, next_obs, terminated, truncated)

    obs, _ = envs.reset(seed=0)
    # Gymnasium's default autoreset ("next step"): the step after an episode's end only resets
    # that sub-env, so it is no transition and is left out of the recorder.
    resetting = np.zeros(args.num_envs, dtype=bool)
    for _ in range(args.steps):
        # a pole-balancing heuristic with 20 % random actions
        action = np.where(
            rng.random(args.num_envs) < 0.2,
            rng.integers(0, 2, args.num_envs),
            (obs[:, 2] + 0.3 * obs[:, 3] > 0).astype(np.int64),
        )
        next_obs, _, terminated, truncated, info = envs.step(action)
        # next_obs is the state each action reached; at an episode's end, the terminal state.
        delivery = recorder.add(
            next_obs,
            terminated,
            truncated,
            info,
            payloads=list(zip(obs, action, next_obs, strict=True)),
            active=~resetting,
        )
        for step in delivery:
            o, a, o2 = step.payload
            replay.append((o, a, step.reward, o2, step.terminated, step.truncated))
        obs, resetting = next_obs, terminated | truncated
    envs.close()

    rewards = np.array([t[2] for t in replay])
    print(
        f"{len(replay)} transitions delivered, {int(recorder.pending.sum())} still pending "
        f"(open partial signals); BHNR rewards in [{rewards.min():.3f}, {rewards.max():.3f}], "
        f"mean {rewards.mean():.3f}"
    )


if __name__ == "__main__":
    main()
