"""Quadrotor PPO, Table II's hyperparameters: S agents in one batch against one SB3 PPO per seed.

Run from the repository root::

    python benchmarks/bench_vectorized_ppo.py [--quick] [--seeds 10] [--steps 4000]

Both paths train the ``bhnr`` arm of the quadrotor study (spec (7), classical semantics,
τ_p = 100, 4 envs × 100 steps, minibatch 32, 10 epochs; the study's ``LearnerConfig``):

* **SB3 path**: what ``stlreward experiment quadrotor`` runs today, one ``PPO`` with
  ``STLRolloutBuffer`` per seed (its logging and evaluation left out); the seeds are trained one
  after another in this process, so the aggregate is env steps per second of one core.
* **Vectorised**: :func:`stlreward.learners.ppo.train_ppo_batch` with all seeds in one batch on
  one :class:`~stlreward.envs.QuadrotorVectorEnv` of ``seeds × 4`` sub-environments.

Aggregate env steps/s = (agents × env steps per agent) / wall time of training, model and env
construction excluded. The ratio vectorised / SB3 is issue 9's target (≥ 10×). Then the peak
RSS of a fresh process training 20 agents (and, for scale, one SB3 PPO) for two rollouts.
Torch, BLAS and OpenMP are pinned to one thread.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse  # noqa: E402
import resource  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import torch  # noqa: E402
from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.env_util import make_vec_env  # noqa: E402

from stlreward.envs import QuadrotorVectorEnv  # noqa: E402
from stlreward.envs.quadrotor_v0 import DT  # noqa: E402
from stlreward.experiments import arms  # noqa: E402
from stlreward.integrations.sb3 import STLRolloutBuffer, STLRolloutCallback  # noqa: E402
from stlreward.learners.ppo import train_ppo_batch  # noqa: E402
from stlreward.studies.quadrotor import (  # noqa: E402
    ENV_ID,
    SIGNALS,
    LearnerConfig,
    paper_shaping,
)

LEARNER = LearnerConfig()
SHAPING = paper_shaping()
SETTINGS = LEARNER.ppo_settings()


def sb3_seconds(seed: int, steps: int) -> float:
    """Seconds of ``learn(steps)`` of the SB3 path for one seed (construction not timed)."""
    envs = make_vec_env(
        ENV_ID, n_envs=LEARNER.ppo.n_envs, seed=seed, env_kwargs={"render_mode": None}
    )
    model = PPO(
        "MlpPolicy",
        envs,
        gamma=LEARNER.ppo.gamma,
        learning_rate=LEARNER.ppo.learning_rate,
        vf_coef=LEARNER.ppo.vf_coef,
        ent_coef=LEARNER.ppo.ent_coef,
        max_grad_norm=LEARNER.ppo.max_grad_norm,
        n_steps=LEARNER.ppo.n_steps,
        batch_size=LEARNER.ppo.batch_size,
        clip_range=LEARNER.ppo.clip_range,
        n_epochs=LEARNER.ppo.n_epochs,
        gae_lambda=LEARNER.ppo.gae_lambda,
        policy_kwargs={"net_arch": list(LEARNER.net_arch)},
        rollout_buffer_class=STLRolloutBuffer,
        rollout_buffer_kwargs={
            "shaper": arms.make_shaper("bhnr", SHAPING, DT),
            "signal_map": SIGNALS,
            "partial_length": SHAPING.partial_length,
        },
        seed=seed,
        device="cpu",
        verbose=0,
    )
    start = time.perf_counter()
    model.learn(steps, callback=STLRolloutCallback())
    return time.perf_counter() - start


def vectorised_seconds(agents: int, steps: int) -> float:
    """Seconds of training ``agents`` agents for ``steps`` env steps each, in one batch."""
    built: list[float] = []

    def make_env(num_envs: int) -> QuadrotorVectorEnv:
        return QuadrotorVectorEnv(num_envs, autoreset_mode="SameStep")

    def first_step(step: int, _: object) -> None:
        if not built:  # time from the first env step on, as SB3's learn() is timed
            built.append(time.perf_counter())

    start = time.perf_counter()
    trainer = train_ppo_batch(
        list(range(agents)),
        make_env,
        arms.make_shaper("bhnr", SHAPING, DT),
        SETTINGS,
        steps,
        signal_map=SIGNALS,
        partial_length=SHAPING.partial_length,
        callback=first_step,
    )
    assert trainer.num_timesteps >= steps
    return time.perf_counter() - (built[0] if built else start)


def peak_rss_mib(path: str, agents: int) -> float:
    """Peak RSS of a fresh process training ``agents`` agents (or one SB3 PPO) two rollouts."""
    steps = 2 * LEARNER.ppo.n_envs * LEARNER.ppo.n_steps
    out = subprocess.run(
        [sys.executable, __file__, "--child", path, str(agents), str(steps)],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return float(out.split()[-1])


def child(path: str, agents: int, steps: int) -> None:
    """Train, then print the peak RSS in MiB (Linux reports ru_maxrss in KiB)."""
    torch.set_num_threads(1)
    if path == "sb3":
        sb3_seconds(0, steps)
    else:
        vectorised_seconds(agents, steps)
    print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a smoke run: 3 rollouts")
    parser.add_argument("--seeds", type=int, default=10, help="agents of the batch")
    parser.add_argument("--steps", type=int, default=4000, help="env steps per agent")
    parser.add_argument("--sb3-seeds", type=int, default=2, help="SB3 runs timed")
    parser.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.child[0], int(args.child[1]), int(args.child[2]))
        return
    torch.set_num_threads(1)
    rollout = LEARNER.ppo.n_envs * LEARNER.ppo.n_steps
    steps = 3 * rollout if args.quick else args.steps
    sb3_runs = 1 if args.quick else args.sb3_seeds
    print(
        f"quadrotor PPO, bhnr arm, Table II: {LEARNER.n_envs} envs x {LEARNER.n_steps} steps, "
        f"minibatch {LEARNER.batch_size}, {LEARNER.n_epochs} epochs; {steps} env steps "
        "per agent"
    )
    sb3_time = sum(sb3_seconds(seed, steps) for seed in range(sb3_runs))
    sb3_rate = sb3_runs * steps / sb3_time
    print(f"SB3 path ({sb3_runs} seeds, one after another): {sb3_rate:,.0f} env steps/s")
    vector_rate = args.seeds * steps / vectorised_seconds(args.seeds, steps)
    print(f"vectorised ({args.seeds} agents in one batch): {vector_rate:,.0f} env steps/s")
    print(f"ratio: {vector_rate / sb3_rate:.1f}x (target >= 10x)")
    print(
        f"peak RSS, 20 quadrotor agents: {peak_rss_mib('vectorised', 20):.0f} MiB; "
        f"one SB3 PPO: {peak_rss_mib('sb3', 1):.0f} MiB"
    )


if __name__ == "__main__":
    main()
