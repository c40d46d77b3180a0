"""Training throughput with BHNR rewards against the environment's reward, DQN and PPO on CartPole.

Each learner is timed on ``learn(steps)`` twice per repeat, once with SB3's own buffer (the
environment's reward) and once with the STL buffer (BHNR of spec (5), filtering, τ_p = 15 for
DQN and 100 for PPO as in the paper's tables), alternating which goes first so that a noisy,
shared machine penalises both alike. Model construction is outside the timed region. One torch
thread. Throughput is printed per second of wall-clock time and per second of the process's
CPU time (steadier on a machine shared with other jobs). The target: shaping costs at most 10 %
of throughput (ratio >= 0.90).

    python benchmarks/bench_shaping_throughput.py --dqn-steps 5000 --ppo-steps 8192 --repeats 3
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings
from collections.abc import Callable
from typing import Any

import torch as th
from stable_baselines3 import DQN, PPO
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.env_util import make_vec_env

import stlreward as sr
from stlreward.integrations.sb3 import STLReplayBuffer, STLRolloutBuffer, STLRolloutCallback

SPEC = "G(F(abs(x_dot) < 0.01) & abs(theta) < 2 deg & abs(x) < 0.5)"
SIGNALS = {"x": 0, "x_dot": 1, "theta": 2}


def _dqn(shaped: bool, seed: int) -> tuple[BaseAlgorithm, dict[str, Any]]:
    kwargs: dict[str, Any] = {}
    if shaped:
        shaping = dict(shaper=sr.BHNR(SPEC, dt=0.02), signal_map=SIGNALS, partial_length=15)
        kwargs = dict(replay_buffer_class=STLReplayBuffer, replay_buffer_kwargs=shaping)
    model = DQN(
        "MlpPolicy",
        "CartPole-v1",
        gamma=0.95,
        learning_rate=1e-3,
        buffer_size=50_000,
        learning_starts=500,
        target_update_interval=15 * 4,
        seed=seed,
        device="cpu",
        **kwargs,
    )
    return model, {}


def _ppo(shaped: bool, seed: int, n_envs: int) -> tuple[BaseAlgorithm, dict[str, Any]]:
    kwargs: dict[str, Any] = {}
    learn: dict[str, Any] = {}
    if shaped:
        shaping = dict(shaper=sr.BHNR(SPEC, dt=0.02), signal_map=SIGNALS, partial_length=100)
        kwargs = dict(rollout_buffer_class=STLRolloutBuffer, rollout_buffer_kwargs=shaping)
        learn = {"callback": STLRolloutCallback()}
    env = make_vec_env("CartPole-v1", n_envs=n_envs, seed=seed)
    model = PPO(
        "MlpPolicy",
        env,
        n_steps=100,
        batch_size=32,
        n_epochs=4,
        gamma=0.95,
        learning_rate=1e-3,
        seed=seed,
        device="cpu",
        **kwargs,
    )
    return model, learn


def _throughput(
    make: Callable[[bool, int], tuple[BaseAlgorithm, dict[str, Any]]],
    shaped: bool,
    steps: int,
    seed: int,
) -> tuple[float, float]:
    """Steps per second of wall-clock time and of this process's CPU time."""
    model, learn = make(shaped, seed)
    wall, cpu = time.perf_counter(), time.process_time()
    model.learn(steps, **learn)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    return model.num_timesteps / wall, model.num_timesteps / cpu


def compare(
    name: str,
    make: Callable[[bool, int], tuple[BaseAlgorithm, dict[str, Any]]],
    steps: int,
    repeats: int,
) -> None:
    runs: dict[bool, list[tuple[float, float]]] = {False: [], True: []}
    for repeat in range(repeats):
        order = (False, True) if repeat % 2 == 0 else (True, False)
        for shaped in order:
            runs[shaped].append(_throughput(make, shaped, steps, seed=repeat))
    for clock, column in (("wall", 0), ("CPU", 1)):
        env = statistics.median(run[column] for run in runs[False])
        bhnr = statistics.median(run[column] for run in runs[True])
        print(
            f"{name:4} {clock:4} env reward {env:7.0f} steps/s   BHNR {bhnr:7.0f} steps/s   "
            f"ratio {bhnr / env:.3f}   (medians of {repeats}; env "
            f"{[round(run[column]) for run in runs[False]]}, BHNR "
            f"{[round(run[column]) for run in runs[True]]})"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dqn-steps", type=int, default=5000, help="env steps per DQN run")
    parser.add_argument("--ppo-steps", type=int, default=8000, help="env steps per PPO run")
    parser.add_argument("--ppo-envs", type=int, default=4, help="PPO sub-environments")
    parser.add_argument("--repeats", type=int, default=3, help="runs per arm, alternating")
    args = parser.parse_args()
    th.set_num_threads(1)
    # The paper's PPO minibatch (32) does not divide its rollout (100 steps x 4 workers).
    warnings.filterwarnings("ignore", message="You have specified a mini-batch size")
    print(f"CartPole-v1, spec {SPEC}, one torch thread")
    if args.dqn_steps > 0:
        compare("DQN", _dqn, args.dqn_steps, args.repeats)
    if args.ppo_steps > 0:
        compare(
            "PPO",
            lambda shaped, seed: _ppo(shaped, seed, args.ppo_envs),
            args.ppo_steps,
            args.repeats,
        )


if __name__ == "__main__":
    main()
