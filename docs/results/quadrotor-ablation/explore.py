"""The script behind the quadrotor ablation table (docs/results/quadrotor.md).

Trains S seeds of one arm on the learning design with named changes, as one batch of the
vectorised PPO (the trainer and env of ``stlreward experiment quadrotor``), and prints, every
``--every`` env steps, each seed's success, hold, crash and final distance on the 20 held-out
evaluation episodes, the median time to goal of its successes (``t``), and the mean length of
the last 2 000 training episodes::

    python docs/results/quadrotor-ablation/explore.py --seeds 2 --steps 4000000 --tag v11
    python docs/results/quadrotor-ablation/explore.py --arm bhnr_scaled --set learner.gamma=0.99

``--set section.key=JSON`` changes one setting of ``LEARNING_DESIGN`` (repeatable); ``--save
FILE.npz`` keeps each evaluation's episodes (``states<k>`` per seed, as ``quadrotor.rollout``
returns them), overwritten at each evaluation; ``--policies DIR`` writes each seed's final
policy (``PPOAgent``) to ``DIR/seed<k>.pt``.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np
import torch

from stlreward.envs.quadrotor_v0 import DT
from stlreward.experiments import arms
from stlreward.experiments.config import from_mapping
from stlreward.learners.ppo import PPOTrainer
from stlreward.shaping.normalize import ReturnStdRewards
from stlreward.studies import quadrotor as q


def main() -> None:
    torch.set_num_threads(1)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--steps", type=int, default=3_000_000)
    parser.add_argument("--every", type=int, default=500_000)
    parser.add_argument("--first-seed", type=int, default=0, help="seeds first … first + seeds - 1")
    parser.add_argument("--arm", default="vanilla")
    parser.add_argument("--set", action="append", default=[], help="section.key=JSON")
    parser.add_argument("--tag", default="x")
    parser.add_argument("--save", help="write each evaluation's episodes (states) to this .npz")
    parser.add_argument("--policies", help="write each seed's policy to DIR/seed<k>.pt at the end")
    args = parser.parse_args()
    design = json.loads(json.dumps(q.LEARNING_DESIGN))
    for setting in args.set:
        key, value = setting.split("=", 1)
        section, name = key.split(".")
        design.setdefault(section, {})[name] = json.loads(value)
    config = from_mapping(q.QuadrotorConfig, {**design, "arms": [args.arm], "seeds": 1})
    learner, total = config.learner, args.seeds * config.learner.n_envs
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    env = q.training_env(total, config.env, learner.gamma)
    trainer = PPOTrainer(
        env,
        seeds,
        arms.make_shaper(args.arm, config.shaping, DT),
        config.ppo_settings(),
        q.SIGNALS,
        config.shaping.partial_length,
        normalize=(
            ReturnStdRewards(total, learner.gamma, memory=learner.reward_norm_memory)
            if learner.normalize_rewards
            else None
        ),
        total_timesteps=args.steps,
    )
    print(f"[{args.tag}] {design}", flush=True)
    start, next_report = time.perf_counter(), args.every
    while trainer.num_timesteps < args.steps:
        trainer.update(trainer.collect_rollout())  # type: ignore[arg-type]
        env.goal_scale = config.env.goal_scale(trainer.num_timesteps)
        if trainer.num_timesteps < next_report and trainer.num_timesteps < args.steps:
            continue
        next_report += args.every
        elapsed = time.perf_counter() - start
        cells, saved = [], {}
        for k in range(args.seeds):
            episodes = q.rollout(trainer.agent(k), config.evaluation, config.env, learner.gamma)
            m = q.episode_metrics(episodes)
            cells.append(
                f"s{np.mean(m['success']):.2f} h{np.mean(m['hold']):.2f} "
                f"c{np.mean(m['crash']):.2f} d{np.mean(m['final_distance']):.3f} "
                f"(median {np.median(m['final_distance']):.3f}) "
                f"t{np.nanmedian(m['time_to_goal']) if m['success'].any() else math.nan:.2f}"
            )
            saved[f"states{seeds[k]}"] = episodes.states
        if args.save:  # the last evaluation's episodes, for a closer look
            np.savez_compressed(args.save, **saved)
        lengths = [episode.length for episode in trainer.episodes[-2000:]]
        log_std = trainer.policy.log_std.detach().mean().item()
        print(
            f"[{args.tag}] step {trainer.num_timesteps} {elapsed:.0f}s "
            f"{args.seeds * trainer.num_timesteps / elapsed:.0f} sps eplen "
            f"{np.mean(lengths):.0f} logstd {log_std:.2f} | " + " | ".join(cells),
            flush=True,
        )

    if args.policies:
        Path(args.policies).mkdir(parents=True, exist_ok=True)
        for k in range(args.seeds):
            trainer.agent(k).save(Path(args.policies) / f"seed{seeds[k]}.pt")


if __name__ == "__main__":
    main()
