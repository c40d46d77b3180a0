"""Which reading of the paper's Table I lets vanilla cart-pole learn with Double DQN?

Table I (Sec. V-A) gives: Double DQN, discount 0.95, learning rate 0.001, uniform replay memory
2000, "target update 15", a ReLU MLP. It does not say whether the target network is synced every
15 environment steps or every 15 episodes, nor which regression loss is used. This script trains
:class:`stlreward.integrations.sb3.dqn.DoubleDQN` on Gymnasium ``CartPole-v1`` with the vanilla
reward of the paper's eq. (4) (+1 a step, -10 when the episode terminates; the time-limit
truncation at 500 steps is not a failure and keeps +1) under each reading, and evaluates every
final policy deterministically on 20 fixed episodes.

Readings (``--readings``; all with the Double-DQN target):

* ``steps15-huber``    target network synced every 15 env steps (SB3's unit), Huber loss (SB3's)
* ``steps15-mse``      every 15 env steps, squared-error loss
* ``episodes15-huber`` synced at the end of every 15th episode (callback), Huber loss
* ``episodes15-mse``   every 15th episode, squared-error loss
* ``<any of the above>-tf1``  the same with ``train_freq=1`` (a gradient step every env step)
* ``steps15-mse-g99``, ``episodes15-mse-g99``  controls off Table I: discount 0.99

Everything not in Table I is SB3's DQN default unless set below (``COMMON``): 64x64 ReLU MLP,
batch 64, ``train_freq=4``, one gradient step per update, ``learning_starts=100``, epsilon
linearly from 1.0 to 0.05 over the first 10% of training, gradient norm clipped at 10.

Usage (one training process at a time, one torch thread; results are merged into ``--out``)::

    .venv/bin/python benchmarks/table1_reading.py --readings steps15-huber --seeds 0 1 2 \
        --timesteps 30000 --out runs/table1_reading.json
    .venv/bin/python benchmarks/table1_reading.py --report --out runs/table1_reading.json

The report prints one Markdown row per (reading, seed): the 20-episode evaluation's mean ± std
(episode length = the original CartPole return), its minimum, the largest |Q| seen on replay
batches during training, and whether Q diverged. With rewards in [-10, 1] and gamma 0.95 every
true Q-value lies in [-10, 20], so ``max|Q| > 100`` is reported as divergence (in general
``max|Q| > 5 / (1 - gamma)``).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback, CallbackList

from stlreward.integrations.sb3.callbacks import EpisodeTargetSync
from stlreward.integrations.sb3.dqn import DoubleDQN
from stlreward.studies.cartpole import VanillaReward

ENV_ID = "CartPole-v1"
EVAL_SEEDS = list(range(10_000, 10_020))  # 20 fixed evaluation episodes
# True Q-values lie in [-10, 1 / (1 - gamma)] for this reward ([-10, 20] at gamma 0.95); a run
# whose |Q| exceeds Q_DIVERGED / (1 - gamma) (100 at gamma 0.95) is reported as diverged.
Q_DIVERGED = 5.0
NEVER = 2**62  # a target_update_interval that SB3's step counter never reaches

# Table I, plus the settings the paper leaves open (SB3 defaults where not stated).
COMMON: dict[str, Any] = {
    "gamma": 0.95,
    "learning_rate": 1e-3,
    "buffer_size": 2000,
    "batch_size": 64,
    "learning_starts": 100,
    "train_freq": 4,
    "gradient_steps": 1,
    "exploration_fraction": 0.1,
    "exploration_final_eps": 0.05,
    "policy_kwargs": {"net_arch": [64, 64], "activation_fn": th.nn.ReLU},
}

# reading -> (loss, target-sync unit, overrides of COMMON)
READINGS: dict[str, tuple[str, str, dict[str, Any]]] = {
    "steps15-huber": ("huber", "steps", {}),
    "steps15-mse": ("mse", "steps", {}),
    "episodes15-huber": ("huber", "episodes", {}),
    "episodes15-mse": ("mse", "episodes", {}),
    # a gradient step after every env step, as in the Keras cart-pole DQN lineage
    "steps15-huber-tf1": ("huber", "steps", {"train_freq": 1}),
    "steps15-mse-tf1": ("mse", "steps", {"train_freq": 1}),
    "episodes15-huber-tf1": ("huber", "episodes", {"train_freq": 1}),
    "episodes15-mse-tf1": ("mse", "episodes", {"train_freq": 1}),
    # control arms off Table I: is the discount the bottleneck rather than the reading?
    "steps15-mse-g99": ("mse", "steps", {"gamma": 0.99}),
    "episodes15-mse-g99": ("mse", "episodes", {"gamma": 0.99}),
}
TARGET_UPDATE = 15


class QMonitor(BaseCallback):
    """Every ``every`` steps, record the largest |Q(s, a)| of the online net on a replay batch."""

    def __init__(self, every: int = 1000) -> None:
        super().__init__()
        self.every = every
        self.max_abs_q = 0.0
        self.trace: list[tuple[int, float]] = []

    def _on_step(self) -> bool:
        model = self.model
        assert isinstance(model, DoubleDQN)
        if self.num_timesteps % self.every == 0 and model.replay_buffer is not None:
            if model.replay_buffer.size() >= 256:
                with th.no_grad():
                    obs = model.replay_buffer.sample(256).observations
                    q = float(model.q_net(obs).abs().max())
                self.max_abs_q = max(self.max_abs_q, q)
                self.trace.append((self.num_timesteps, q))
        return True


class PeriodicEval(BaseCallback):
    """Every ``every`` steps, evaluate the greedy policy on the 20 fixed episodes (mean length)."""

    def __init__(self, every: int) -> None:
        super().__init__()
        self.every = every
        self.curve: list[tuple[int, float]] = []

    def _on_step(self) -> bool:
        if self.every > 0 and self.num_timesteps % self.every == 0:
            model = self.model
            assert isinstance(model, DoubleDQN)
            self.curve.append((self.num_timesteps, float(np.mean(evaluate(model)))))
        return True


def evaluate(model: DoubleDQN, causes: dict[str, int] | None = None) -> list[int]:
    """Episode lengths (= CartPole's own return) of the greedy policy on the fixed seeds.

    If ``causes`` is given, count how each episode ended in it: ``"x"`` (cart beyond ±2.4),
    ``"theta"`` (pole beyond ±12°) or ``"time"`` (500-step truncation).
    """
    env = gym.make(ENV_ID)
    lengths = []
    for seed in EVAL_SEEDS:
        obs, _ = env.reset(seed=seed)
        terminated = truncated = False
        n = 0
        while not (terminated or truncated):
            action, _ = model.predict(obs, deterministic=True)
            obs, _, terminated, truncated, _ = env.step(int(action))
            n += 1
        lengths.append(n)
        if causes is not None:
            cause = "time" if not terminated else ("x" if abs(obs[0]) > 2.4 else "theta")
            causes[cause] = causes.get(cause, 0) + 1
    env.close()
    return lengths


def run(
    reading: str, seed: int, timesteps: int, eval_every: int, save_dir: Path | None = None
) -> dict[str, Any]:
    """Train one (reading, seed) and return its record."""
    loss, unit, overrides = READINGS[reading]
    env = VanillaReward(gym.make(ENV_ID))
    model = DoubleDQN(
        "MlpPolicy",
        env,
        loss=loss,  # type: ignore[arg-type]
        double_q=True,
        target_update_interval=TARGET_UPDATE if unit == "steps" else NEVER,
        seed=seed,
        device="cpu",
        **{**COMMON, **overrides},
    )
    qmon, curve = QMonitor(), PeriodicEval(eval_every)
    callbacks: list[BaseCallback] = [qmon, curve]
    if unit == "episodes":
        callbacks.append(EpisodeTargetSync(TARGET_UPDATE))
    t0 = time.perf_counter()
    model.learn(total_timesteps=timesteps, callback=CallbackList(callbacks))
    train_s = time.perf_counter() - t0  # includes the periodic evaluations
    causes: dict[str, int] = {}
    lengths = evaluate(model, causes)
    if save_dir is not None:
        save_dir.mkdir(parents=True, exist_ok=True)
        model.save(save_dir / f"{reading}__{seed}__{timesteps}.zip")
    train_lengths = [ep["l"] for ep in model.ep_info_buffer or []][-20:]
    with th.no_grad():
        final_q = float(model.q_net(model.replay_buffer.sample(256).observations).abs().max())  # type: ignore[union-attr]
    return {
        "reading": reading,
        "seed": seed,
        "timesteps": timesteps,
        "eval_lengths": lengths,
        "eval_mean": float(np.mean(lengths)),
        "eval_std": float(np.std(lengths)),
        "eval_min": int(np.min(lengths)),
        "eval_end_causes": causes,
        "train_last20_mean_len": float(np.mean(train_lengths)) if train_lengths else None,
        "max_abs_q": qmon.max_abs_q,
        "final_abs_q": final_q,
        "q_trace": qmon.trace,
        "eval_curve": curve.curve,
        "diverged": qmon.max_abs_q > Q_DIVERGED / (1 - model.gamma),
        "train_seconds": round(train_s, 1),
    }


def causes_str(r: dict[str, Any]) -> str:
    """``x:12 theta:3 time:5`` for a record that has evaluation end causes, else ``-``."""
    causes = r.get("eval_end_causes")
    return " ".join(f"{k}:{v}" for k, v in sorted(causes.items())) if causes else "-"


def report(records: list[dict[str, Any]]) -> str:
    """Markdown table, one row per record, plus a per-reading summary."""
    lines = [
        "| reading | seed | steps | eval mean ± std (20 ep) | eval min | max abs Q (train) "
        "| final abs Q | diverged | eval ends | eval curve (mean length) | train s |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in sorted(records, key=lambda r: (r["reading"], r["timesteps"], r["seed"])):
        lines.append(
            f"| {r['reading']} | {r['seed']} | {r['timesteps']} | {r['eval_mean']:.1f} ± "
            f"{r['eval_std']:.1f} | {r['eval_min']} | {r['max_abs_q']:.3g} | "
            f"{r['final_abs_q']:.3g} | {'yes' if r['diverged'] else 'no'} | {causes_str(r)} | "
            f"{' '.join(f'{m:.0f}' for _, m in r.get('eval_curve', []))} | "
            f"{r['train_seconds']} |"
        )
    lines += ["", "| reading | steps | seeds | mean of seed means | seeds ≥ 475 | diverged |"]
    lines.append("|---|---|---|---|---|---|")
    groups: dict[tuple[str, int], list[dict[str, Any]]] = {}
    for r in records:
        groups.setdefault((r["reading"], r["timesteps"]), []).append(r)
    for (reading, steps), rs in sorted(groups.items()):
        means = [r["eval_mean"] for r in rs]
        lines.append(
            f"| {reading} | {steps} | {len(rs)} | {np.mean(means):.1f} "
            f"(min {min(means):.1f}, max {max(means):.1f}) | "
            f"{sum(m >= 475 for m in means)}/{len(rs)} | "
            f"{sum(r['diverged'] for r in rs)}/{len(rs)} |"
        )
    return "\n".join(lines)


def main() -> None:
    """Parse arguments, train the requested runs one after another, merge results into --out."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--readings", nargs="*", default=[], choices=sorted(READINGS))
    parser.add_argument("--seeds", nargs="*", type=int, default=[0, 1, 2])
    parser.add_argument("--timesteps", type=int, default=30_000)
    parser.add_argument(
        "--eval-every", type=int, default=10_000, help="steps between 20-episode evaluations"
    )
    parser.add_argument("--out", type=Path, default=Path("runs/table1_reading.json"))
    parser.add_argument(
        "--save-dir", type=Path, default=None, help="save each final model here (.zip)"
    )
    parser.add_argument("--report", action="store_true", help="print the table of --out")
    args = parser.parse_args()

    th.set_num_threads(1)  # one core: the machine is shared
    records: list[dict[str, Any]] = json.loads(args.out.read_text()) if args.out.exists() else []
    for reading in args.readings:
        for seed in args.seeds:
            rec = run(reading, seed, args.timesteps, args.eval_every, args.save_dir)
            records = [
                r
                for r in records
                if (r["reading"], r["seed"], r["timesteps"]) != (reading, seed, args.timesteps)
            ]
            records.append(rec)
            args.out.parent.mkdir(parents=True, exist_ok=True)
            args.out.write_text(json.dumps(records, indent=1))
            print(
                f"{reading} seed={seed}: eval {rec['eval_mean']:.1f} ± {rec['eval_std']:.1f} "
                f"(min {rec['eval_min']}), ends {causes_str(rec)}, "
                f"max|Q| {rec['max_abs_q']:.3g}, "
                f"{rec['train_seconds']} s",
                flush=True,
            )
    if args.report:
        print(report(records))


if __name__ == "__main__":
    main()
