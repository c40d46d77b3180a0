"""Callbacks the case studies' Stable-Baselines3 paths share.

* :class:`PeriodicEvaluation`: evaluate the model every N env steps during ``learn()``, log
  ``eval/*`` to SB3's logger, report progress to the run's :class:`RunContext`.
* :class:`RolloutRewardLogger`: one CSV row per PPO/A2C rollout with the mean reward the
  learner saw (the arm's own, shaped reward) and the environment's.

The logs that do not depend on SB3 are in :mod:`stlreward.experiments.logs`.
"""

from __future__ import annotations

import csv
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback

from stlreward.experiments.config import ConfigError
from stlreward.experiments.logs import Metrics, summary
from stlreward.experiments.records import RunContext

__all__ = [
    "PeriodicEvaluation",
    "RolloutRewardLogger",
]


class PeriodicEvaluation(BaseCallback):
    """Evaluate every ``every`` env steps while training, and report the run's progress.

    An evaluation runs at the first step at or past each multiple of ``every`` (vectorised
    envs advance ``num_timesteps`` by ``n_envs`` per step), except at or past ``total``: the
    caller evaluates the final model itself and records it with :meth:`add`.

    Args:
        evaluate: the model to per-episode metrics (arrays of shape ``(episodes,)``).
        every: env steps between evaluations; 0 evaluates only where the caller does.
        total: the run's training budget, for the progress report.
        context: the run's context (progress goes to its ``status.json``).

    Attributes:
        rows: one dict per evaluation, ``step`` and the mean of each metric.
        seconds: wall time spent evaluating, to take out of training throughput.
    """

    def __init__(
        self,
        evaluate: Callable[[Any], Metrics],
        every: int,
        total: int,
        context: RunContext,
    ) -> None:
        super().__init__()
        if every < 0:
            raise ConfigError(f"every must be a number of env steps >= 0, received {every}")
        self._evaluate, self.every, self.total, self.context = evaluate, every, total, context
        self._next = every
        self.rows: list[dict[str, float]] = []
        self.seconds = 0.0

    def add(self, step: int, metrics: Metrics) -> dict[str, float]:
        """Record an evaluation's metrics at ``step``; return its row."""
        self.rows.append({"step": float(step), **summary(metrics)})
        return self.rows[-1]

    def _on_step(self) -> bool:
        step = self.num_timesteps
        if self.every and step >= self._next:
            self._next = (step // self.every + 1) * self.every
            if step < self.total:
                start = time.perf_counter()
                row = self.add(step, self._evaluate(self.model))
                self.seconds += time.perf_counter() - start
                for key, value in row.items():
                    self.logger.record(f"eval/{key}", value)
        self.context.progress(step, self.total)
        return True


class RolloutRewardLogger(BaseCallback):
    """Append one CSV row per rollout: ``step,reward,env_reward`` (means per step).

    ``reward`` is what the learner was trained on, the arm's own reward (an
    :class:`~stlreward.integrations.sb3.STLRolloutBuffer`'s ``shaped_rewards``, read at
    ``on_rollout_end``, which SB3 calls after ``compute_returns_and_advantage`` has filled
    them); ``env_reward`` is the environment's reward on the same steps. Rows are flushed as
    they come.

    Args:
        path: the CSV file (created, or overwritten).
    """

    def __init__(self, path: str | Path) -> None:
        super().__init__()
        self.path = Path(path)
        self.rewards: list[float] = []

    def _on_training_start(self) -> None:
        self._file = open(self.path, "w", newline="")
        self._writer = csv.writer(self._file)
        self._writer.writerow(["step", "reward", "env_reward"])

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        model: Any = self.model  # an on-policy algorithm, whose rollout_buffer BaseAlgorithm lacks
        buffer = model.rollout_buffer
        reward, env_reward = float(buffer.shaped_rewards.mean()), float(buffer.env_rewards.mean())
        self.rewards.append(reward)
        self._writer.writerow([self.num_timesteps, reward, env_reward])
        self._file.flush()

    def _on_training_end(self) -> None:
        self._file.close()
