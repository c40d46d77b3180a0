"""Training the cart-pole study's runs: the vectorised Double DQN (every seed of every arm as one
batch of agents) and the SB3 path."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from torch.utils.tensorboard import SummaryWriter

from stlreward.envs.cartpole_agents import SeededCartPoles
from stlreward.experiments import arms
from stlreward.experiments.batches import in_batches
from stlreward.experiments.config import from_mapping
from stlreward.experiments.logs import EpisodeLog, SpecLog, steps_to_solve, summary, write_rows
from stlreward.experiments.records import RunContext, RunSpec
from stlreward.experiments.sb3_callbacks import PeriodicEvaluation
from stlreward.experiments.training import Cadence, train_batch
from stlreward.integrations.sb3 import DoubleDQN, STLLoggerCallback, STLReplayBuffer
from stlreward.integrations.sb3.callbacks import EpisodeLogger, EpisodeTargetSync
from stlreward.learners.dqn import VectorDoubleDQN
from stlreward.shaping import PartialSignalRecorder, RecorderGroup
from stlreward.studies.cartpole.config import (
    DT,
    SIGNALS,
    SPEC,
    STL_WINDOW,
    CartPoleConfig,
    EvaluationConfig,
)
from stlreward.studies.cartpole.evaluation import evaluate, evaluate_agents, make_env


def _config(spec: RunSpec) -> CartPoleConfig:
    return from_mapping(CartPoleConfig, {**spec.params, "arms": [spec.arm], "seeds": 1})


@in_batches(
    lambda spec: spec.params["learner"].get("implementation") == "vectorized", across_arms=True
)
def train(specs: Sequence[RunSpec], contexts: Sequence[RunContext]) -> list[dict[str, Any]]:
    """Train runs of one config (a batch: every seed of its arms at once if vectorised); log to
    each run's folder; return each run's final evaluation metrics."""
    if _config(specs[0]).learner.implementation == "sb3":
        return [train_sb3(spec, context) for spec, context in zip(specs, contexts, strict=True)]
    return train_vectorized(specs, contexts)


def train_vectorized(
    specs: Sequence[RunSpec], contexts: Sequence[RunContext]
) -> list[dict[str, Any]]:
    """Train ``specs`` (one config, any arms) as one batch of Double DQN agents.

    Each arm's agents are a block of the batch with their own reward (a
    :class:`~stlreward.shaping.RecorderGroup`); agents are independent, so a run's result does
    not depend on which others share its batch. Results come back in the order of ``specs``.
    """
    arm_names = [spec.arm for spec in specs]
    order = sorted(range(len(specs)), key=lambda i: arm_names.index(arm_names[i]))  # by arm
    batch = _DQNBatch([specs[i] for i in order], [contexts[i] for i in order])
    try:
        train_batch(batch, batch.config.steps, batch.config.evaluation.every, batch.contexts)
    finally:
        batch.close()
    results = batch.results()
    return [results[order.index(i)] for i in range(len(order))]


class _DQNBatch:
    """A :class:`~stlreward.experiments.training.Batch` of Double DQN agents, one per run. The
    learner keeps its own loop, so the whole run is one chunk, never checkpointed midway."""

    def __init__(self, specs: Sequence[RunSpec], contexts: Sequence[RunContext]) -> None:
        self.config = config = _config(specs[0])
        self.contexts, seeds = list(contexts), [spec.seed for spec in specs]
        self.cadence = Cadence(next_evaluation=config.evaluation.every)
        self.episode_logs = [EpisodeLog(context.dir / "episodes.csv") for context in contexts]
        # the same folder layout as SB3's tensorboard_log (tb/run_1), with the evaluations
        self.boards = [SummaryWriter(str(context.dir / "tb" / "run_1")) for context in contexts]
        recorders, self.spec_logs = [], []
        for arm in dict.fromkeys(spec.arm for spec in specs):
            block = [k for k, spec in enumerate(specs) if spec.arm == arm]
            shaper = arms.make_shaper(arm, config.shaping, DT)
            statistics = arms.make_statistics(shaper, SPEC, DT)
            recorders.append(
                PartialSignalRecorder(
                    shaper,
                    SIGNALS,
                    len(block),
                    partial_length=config.shaping.partial_length,
                    normalize=arms.make_normalizer(arm, len(block), config.learner.dqn.gamma),
                    statistics=statistics,
                )
            )
            folders, writers = [contexts[k].dir for k in block], [self.boards[k] for k in block]
            self.spec_logs.append(SpecLog(statistics, folders, boards=writers))
        self.agents = VectorDoubleDQN(
            SeededCartPoles(seeds),
            None,
            None,
            config.learner.dqn,
            seeds,
            recorder=RecorderGroup(recorders),
        )
        self.eval_rows: list[list[dict[str, float]]] = [[] for _ in specs]
        self.lengths = np.zeros(len(specs), dtype=np.int64)
        self.returns = np.zeros(len(specs))

    @property
    def steps_done(self) -> int:
        return int(self.agents.num_timesteps)

    def train(self, on_step: Callable[[int], None]) -> None:
        def each_step(agents: VectorDoubleDQN, step: Any) -> None:
            self._log_episodes(step)
            on_step(self.steps_done)
            steps_done = self.steps_done
            if steps_done % STL_WINDOW == 0 or steps_done == self.config.steps:
                agents.record_steps()  # the window's steps, not only those of past gradient steps
                for spec_log in self.spec_logs:
                    spec_log.record(steps_done)

        self.agents.learn(self.config.steps, env_reward=vanilla_rewards, on_step=each_step)

    def _log_episodes(self, step: Any) -> None:
        self.lengths[:] += 1
        self.returns[:] += vanilla_rewards(step)
        ended = step.terminated | step.truncated
        for k in np.flatnonzero(ended):
            self.episode_logs[k].write(
                self.agents.num_timesteps, int(self.lengths[k]), float(self.returns[k])
            )
        self.lengths[ended] = 0
        self.returns[ended] = 0.0

    def evaluate(self, step: int) -> None:
        agents, rows = self.agents, self.eval_rows
        for k, metrics in enumerate(self._evaluations()):
            rows[k].append({"step": float(step), **summary(metrics)})
            write_rows(self.contexts[k].dir / "eval.csv", rows[k])  # readable while running
            for key, value in rows[k][-1].items():
                self.boards[k].add_scalar(f"eval/{key}", value, step)
            self.boards[k].add_scalar("train/loss", float(agents.losses[k]), step)

    def log(self) -> None:
        """Nothing per chunk: the episodes and spec statistics are logged step by step."""

    def state(self) -> Any:
        raise NotImplementedError("the Double DQN learner keeps its own loop: one chunk")

    def close(self) -> None:
        for log, board in zip(self.episode_logs, self.boards, strict=True):
            log.close()
            board.close()

    def results(self) -> list[dict[str, Any]]:
        """Every run's final evaluation, its last row of ``eval.csv``, and its result."""
        steps, evaluation, results = self.config.steps, self.config.evaluation, []
        for k, metrics in enumerate(self._evaluations()):
            self.eval_rows[k].append({"step": float(steps), **summary(metrics)})
            write_rows(self.contexts[k].dir / "eval.csv", self.eval_rows[k])
            results.append(_result(self.eval_rows[k], metrics, evaluation))
        return results

    def _evaluations(self) -> list[dict[str, NDArray[np.float64]]]:
        agents = self.agents
        return list(evaluate_agents(agents.greedy, agents.num_agents, self.config.evaluation))


def vanilla_rewards(step: Any) -> NDArray[np.float64]:
    """Eq. (4) of a step of every agent: +1, or −10 where the episode terminated."""
    return np.where(step.terminated, -10.0, 1.0)


def _result(
    rows: list[dict[str, float]], final: dict[str, np.ndarray], evaluation: EvaluationConfig
) -> dict[str, Any]:
    return {
        **{key: value for key, value in rows[-1].items() if key != "step"},
        "steps_to_solve": steps_to_solve(
            rows, "length", evaluation.solved_length, evaluation.solved_consecutive
        ),
        "eval_lengths": final["length"].tolist(),
    }


def train_sb3(spec: RunSpec, context: RunContext) -> dict[str, Any]:
    """Train one arm and seed with Stable-Baselines3; log to the run's folder; return the final
    evaluation's metrics."""
    config = _config(spec)
    learner, evaluation = config.learner, config.evaluation
    by_episodes = learner.dqn.target_update_unit == "episodes"
    shaper = arms.make_shaper(spec.arm, config.shaping, DT)
    model = DoubleDQN(
        "MlpPolicy",
        make_env(spec.seed),
        loss=learner.dqn.loss,
        gamma=learner.dqn.gamma,
        learning_rate=learner.dqn.learning_rate,
        buffer_size=learner.dqn.buffer_size,
        batch_size=learner.dqn.batch_size,
        learning_starts=learner.dqn.learning_starts,
        train_freq=learner.dqn.train_freq,
        exploration_fraction=learner.dqn.exploration_fraction,
        exploration_final_eps=learner.dqn.exploration_final_eps,
        # SB3 counts target updates in env steps; "never" when syncing by episodes instead.
        target_update_interval=2**62 if by_episodes else learner.dqn.target_update,
        policy_kwargs={"net_arch": list(learner.dqn.net_arch), "activation_fn": torch.nn.ReLU},
        replay_buffer_class=STLReplayBuffer,
        replay_buffer_kwargs={
            "shaper": shaper,
            "signal_map": SIGNALS,
            "partial_length": config.shaping.partial_length,
            "normalize": arms.make_normalizer(spec.arm, 1, learner.dqn.gamma),
        },
        tensorboard_log=str(context.dir / "tb"),
        seed=spec.seed,
        verbose=0,
    )

    periodic = PeriodicEvaluation(
        lambda m: evaluate(m, evaluation), evaluation.every, config.steps, context
    )
    spec_log = STLLoggerCallback(STL_WINDOW, statistics=arms.make_statistics(shaper, SPEC, DT))
    callbacks: list[BaseCallback] = [
        EpisodeLogger(context.dir / "episodes.csv"),
        periodic,
        spec_log,
    ]
    if by_episodes:
        callbacks.append(EpisodeTargetSync(learner.dqn.target_update))
    model.learn(config.steps, callback=CallbackList(callbacks), tb_log_name="run")
    final = evaluate(model, evaluation)
    periodic.add(config.steps, final)
    write_rows(context.dir / "eval.csv", periodic.rows)
    SpecLog.write_records(context.dir, spec_log.records)
    return _result(periodic.rows, final, evaluation)
