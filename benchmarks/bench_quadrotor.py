"""Throughput of the quadrotor simulator: env steps per second at N = 1, 16, 256 and 1280.

Run as a plain script from the repository root::

    python benchmarks/bench_quadrotor.py [--seconds 1.0]

For each N it builds a :class:`~stlreward.envs.QuadrotorVectorEnv`, resets it, steps it 200
times to warm up, and then times uniformly random actions (drawn beforehand, outside the timed
region) for about ``--seconds``; construction and reset are not timed. One env step is one
quadrotor advanced by 5 ms, so a vector step of N quadrotors counts N. The peer is the same
work without batching: N = 256 single :class:`~stlreward.envs.QuadrotorEnv` stepped one after
another in a Python loop, in the same process. The NumPy code is single-threaded; BLAS threads
are pinned to 1 all the same so that the numbers are for one core. Last, the study's training
env at the batch it trains (1280 sub-envs: the learning design's wrappers over the same
vector env) against the bare vector env: the wrappers' cost, as a ratio.
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import platform  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

from stlreward.envs import QuadrotorEnv, QuadrotorVectorEnv  # noqa: E402

WARMUP_STEPS = 200
ACTION_BANK = 64
"""Distinct random action batches, cycled through, so that drawing them is not timed."""


def timed_steps_per_second(
    step: Callable[[int], None], envs_per_step: int, seconds: float
) -> float:
    """Env steps per second of ``step(k)``, called with k = 0, 1, ... for about ``seconds``."""
    for k in range(WARMUP_STEPS):
        step(k)
    calls, chunk = 0, 50
    start = time.perf_counter()
    while (elapsed := time.perf_counter() - start) < seconds:
        for k in range(calls, calls + chunk):
            step(k)
        calls += chunk
    return envs_per_step * calls / elapsed


def bench_vector(num_envs: int, seconds: float) -> float:
    envs = QuadrotorVectorEnv(num_envs)
    envs.reset(seed=0)
    rng = np.random.default_rng(0)
    bank = rng.uniform(-1, 1, size=(ACTION_BANK, num_envs, 4)).astype(np.float32)
    return timed_steps_per_second(lambda k: envs.step(bank[k % ACTION_BANK]), num_envs, seconds)


def bench_single(seconds: float) -> float:
    env = QuadrotorEnv()
    env.reset(seed=0)
    bank = np.random.default_rng(0).uniform(-1, 1, size=(ACTION_BANK, 4)).astype(np.float32)
    return timed_steps_per_second(lambda k: env.step(bank[k % ACTION_BANK]), 1, seconds)


def bench_loop(num_envs: int, seconds: float) -> float:
    envs = [QuadrotorEnv() for _ in range(num_envs)]
    for i, env in enumerate(envs):
        env.reset(seed=i)
    bank = np.random.default_rng(0).uniform(-1, 1, size=(ACTION_BANK, num_envs, 4))
    bank = bank.astype(np.float32)

    def step(k: int) -> None:
        actions = bank[k % ACTION_BANK]
        for env, action in zip(envs, actions, strict=True):
            env.step(action)

    return timed_steps_per_second(step, num_envs, seconds)


STUDY_BATCH = 1280
"""Sub-envs of one quadrotor batch as the study trains it: 10 seeds x 128."""


def bench_design_stack(num_envs: int, seconds: float) -> tuple[float, float]:
    """Env steps per second of the bare vector env and of the study's training env (the
    learning design's wrappers over it), both under the same hover-centred actions."""
    from stlreward.studies.quadrotor import learning_design
    from stlreward.studies.quadrotor.evaluation import vector_env

    design = learning_design()
    rng = np.random.default_rng(0)
    bank = rng.uniform(-1, 1, size=(ACTION_BANK, num_envs, 4)).astype(np.float32)

    def rate(envs: Any) -> float:
        envs.reset(seed=0)
        return timed_steps_per_second(lambda k: envs.step(bank[k % ACTION_BANK]), num_envs, seconds)

    return rate(QuadrotorVectorEnv(num_envs)), rate(vector_env(num_envs, design.env, 0.995))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=1.0, help="timed seconds per case")
    args = parser.parse_args()

    print(f"# numpy {np.__version__}, Python {platform.python_version()}, {platform.machine()}")
    print(f"{'case':<44} {'env steps/s':>14}")
    single = bench_single(args.seconds)
    print(f"{'QuadrotorEnv (single env, N=1)':<44} {single:>14,.0f}")
    results = {}
    for num_envs in (1, 16, 256):
        results[num_envs] = bench_vector(num_envs, args.seconds)
        print(f"{f'QuadrotorVectorEnv N={num_envs}':<44} {results[num_envs]:>14,.0f}")
    loop = bench_loop(256, args.seconds)
    print(f"{'256 x QuadrotorEnv in a Python loop':<44} {loop:>14,.0f}")
    print(f"speed-up of QuadrotorVectorEnv N=256 over the loop: {results[256] / loop:.1f}x")
    bare, design = bench_design_stack(STUDY_BATCH, args.seconds)
    print(f"{f'QuadrotorVectorEnv N={STUDY_BATCH}':<44} {bare:>14,.0f}")
    print(f"{f'the learning design, wrapped, N={STUDY_BATCH}':<44} {design:>14,.0f}")
    print(f"cost of the design's wrappers: {bare / design:.2f}x the bare env's step")


if __name__ == "__main__":
    main()
