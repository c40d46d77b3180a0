"""Training the quadrotor study's runs: the vectorised PPO path (every seed of an arm in one
process, checkpointed, with model selection on validation episodes) and the SB3 path."""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import CallbackList
from stable_baselines3.common.utils import LinearSchedule
from torch.utils.tensorboard import SummaryWriter

from stlreward.envs.quadrotor_v0 import DT
from stlreward.experiments import arms
from stlreward.experiments.batches import in_batches
from stlreward.experiments.checkpoint import BatchCheckpoint
from stlreward.experiments.config import from_mapping
from stlreward.experiments.logs import (
    EpisodeLog,
    SpecLog,
    steps_to_solve,
    summary,
    write_rows,
)
from stlreward.experiments.records import RunContext, RunSpec
from stlreward.experiments.sb3_callbacks import PeriodicEvaluation, RolloutRewardLogger
from stlreward.experiments.training import Cadence, train_batch
from stlreward.integrations.sb3 import STLLoggerCallback, STLRolloutBuffer, STLRolloutCallback
from stlreward.integrations.sb3.callbacks import EpisodeLogger
from stlreward.integrations.sb3.vec_env import SB3VecEnv
from stlreward.learners.batched import sub_env_seeds
from stlreward.learners.ppo import PPOAgent, PPOTrainer
from stlreward.shaping.normalize import ReturnStdRewards
from stlreward.studies.quadrotor.config import EvaluationConfig, QuadrotorConfig
from stlreward.studies.quadrotor.evaluation import (
    Episodes,
    episode_metrics,
    evaluate,
    rollout,
    save_trajectories,
    vector_env,
)
from stlreward.studies.quadrotor.task import HOLD_SHARES, SIGNALS, SPEC

# ----------------------------------------------------------------------------------------------
# One run


def _config(spec: RunSpec) -> QuadrotorConfig:
    return from_mapping(QuadrotorConfig, {**spec.params, "arms": [spec.arm], "seeds": 1})


@in_batches(lambda spec: spec.params["learner"].get("implementation") == "vectorized")
def train(specs: Sequence[RunSpec], contexts: Sequence[RunContext]) -> list[dict[str, Any]]:
    """Train runs of one arm and settings (a batch: every seed at once if vectorised); log to
    each run's folder; return each run's final evaluation metrics."""
    if _config(specs[0]).learner.implementation == "sb3":
        return [train_sb3(spec, context) for spec, context in zip(specs, contexts, strict=True)]
    return train_vectorized(specs, contexts)


SELECTION_METRICS = ("success", "hold", "final_distance")
"""The last policy's held-out metrics a run with ``evaluation.select_over`` also reports
(``last_success`` …), beside those of the policy the validation chose."""

CHECKPOINT_EVERY_S = 300.0
"""How often a vectorised batch saves its state (:class:`~stlreward.experiments.checkpoint.
BatchCheckpoint`), so that an interrupted run loses at most this much training."""


@dataclass
class _Kept:
    """A run's best policy on the validation episodes so far (``evaluation.select_over``)."""

    step: int
    score: tuple[float, float, float]
    agent: PPOAgent


def _validation_score(means: dict[str, float]) -> tuple[float, float, float]:
    """Hold, then success, then nearness (higher is better; an undefined mean scores worst)."""

    def defined(value: float) -> float:
        return -math.inf if math.isnan(value) else value

    return defined(means["hold"]), defined(means["success"]), defined(-means["final_distance"])


@dataclass
class _Training:
    """Everything a vectorised batch needs to continue: the learner (with its environments,
    recorder and statistics), the logs kept in memory and the training loop's bookkeeping.
    Pickled as the batch's checkpoint."""

    trainer: PPOTrainer
    eval_rows: list[list[dict[str, float]]]  # eval.csv per run
    rollout_rows: list[list[dict[str, float]]]  # rollouts.csv per run
    spec_rows: list[list[dict[str, float]]]  # stl.csv per run
    cadence: Cadence
    validation_rows: list[list[dict[str, float]]] = field(default_factory=list)  # per run
    kept: list[_Kept | None] = field(default_factory=list)  # per run, with select_over

    def __setstate__(self, state: dict[str, Any]) -> None:
        # checkpoints that hold the loop's counters as fields of their own (next_eval,
        # seconds, eval_seconds) are on disk, from batches stopped midway; they continue too
        if "cadence" not in state:
            state = dict(state)
            state["cadence"] = Cadence(
                next_evaluation=state.pop("next_eval"),
                seconds=state.pop("seconds"),
                evaluation_seconds=state.pop("eval_seconds"),
            )
        self.__dict__.update(state)


def _start_training(specs: Sequence[RunSpec], config: QuadrotorConfig) -> _Training:
    learner, seeds = config.learner, [s.seed for s in specs]
    total = len(seeds) * learner.ppo.n_envs
    shaper = arms.make_shaper(specs[0].arm, config.shaping, DT)
    env = vector_env(total, config.env, learner.ppo.gamma)
    trainer = PPOTrainer(
        env,
        seeds,
        shaper,
        config.ppo_settings(),
        SIGNALS,
        config.shaping.partial_length,
        normalize=(
            ReturnStdRewards(total, learner.ppo.gamma, memory=learner.reward_norm_memory)
            if learner.normalize_rewards
            else arms.make_normalizer(specs[0].arm, total, learner.ppo.gamma)
        ),
        statistics=arms.make_statistics(shaper, SPEC, DT),
        total_timesteps=config.steps,
    )
    return _Training(
        trainer,
        eval_rows=[[] for _ in specs],
        rollout_rows=[[] for _ in specs],
        spec_rows=[[] for _ in specs],
        cadence=Cadence(next_evaluation=config.evaluation.every),
        validation_rows=[[] for _ in specs],
        kept=[None for _ in specs],
    )


def train_vectorized(
    specs: Sequence[RunSpec], contexts: Sequence[RunContext]
) -> list[dict[str, Any]]:
    """Train the seeds of ``specs`` (one arm, one config) as one batch of PPO agents.

    The same logs as :func:`train_sb3` in each run's folder; evaluations happen at the first
    env step at or past each multiple of ``evaluation.every``, inside the rollout, as SB3's
    callback does (so on the policy of the last update). Every :data:`CHECKPOINT_EVERY_S`
    seconds, between rollouts, the batch saves its state; started again after an
    interruption, it continues from there with the same numbers as if it had not stopped.
    """
    config = _config(specs[0])
    # resolved as the runner resolves them, so that a checkpoint saved before a setting was
    # retired (at the value that did nothing) still continues
    canonical = functools.partial(arms.canonical_params, QuadrotorConfig)
    checkpoint = BatchCheckpoint(contexts, CHECKPOINT_EVERY_S, canonical=canonical)
    saved: _Training | None = checkpoint.load()
    run = saved if saved is not None else _start_training(specs, config)
    batch = _PPOBatch(run, contexts, config, resumed=saved is not None)
    try:
        seconds = train_batch(batch, config.steps, config.evaluation.every, contexts, checkpoint)
    finally:
        batch.close()
    results = batch.results(seconds)
    checkpoint.remove()
    return results


class _PPOBatch:
    """A :class:`~stlreward.experiments.training.Batch` of PPO agents, one per run: the state
    a checkpoint keeps (:class:`_Training`) with this attempt's log files; a chunk is one
    rollout and its update."""

    def __init__(
        self,
        run: _Training,
        contexts: Sequence[RunContext],
        config: QuadrotorConfig,
        resumed: bool,
    ) -> None:
        self.run, self.contexts, self.config = run, list(contexts), config
        statistics = run.trainer.recorder.statistics
        assert statistics is not None
        self.episode_logs = [EpisodeLog(context.dir / "episodes.csv") for context in contexts]
        self.logged = 0  # a resumed batch's file starts empty, so it gets every episode
        # the same folder layout as SB3's tensorboard_log (tb/run_1); a resumed batch hides the
        # events its first attempt wrote after the checkpoint
        purge = run.trainer.num_timesteps if resumed else None
        self.boards = [
            SummaryWriter(str(context.dir / "tb" / "run_1"), purge_step=purge)
            for context in contexts
        ]
        n_envs = config.learner.ppo.n_envs
        self.spec_log = SpecLog(statistics, [c.dir for c in contexts], n_envs, self.boards)
        self.spec_log.rows = run.spec_rows

    @property
    def cadence(self) -> Cadence:
        return self.run.cadence

    @property
    def steps_done(self) -> int:
        return int(self.run.trainer.num_timesteps)

    def train(self, on_step: Callable[[int], None]) -> None:
        trainer = self.run.trainer
        rollout = trainer.collect_rollout(lambda step, _: on_step(step))
        assert rollout is not None  # on_step never stops training
        trainer.update(rollout)

    def evaluate(self, step: int) -> None:
        self._evaluate_all(step)
        _validate(self.run, self.contexts, self.config, step)
        for k, context in enumerate(self.contexts):
            write_rows(context.dir / "eval.csv", self.run.eval_rows[k])  # readable while running

    def _evaluate_all(
        self, step: int
    ) -> tuple[list[Episodes], list[dict[str, NDArray[np.float64]]]]:
        episodes = _agents_rollout(self.run.trainer, self.config.evaluation, self.config)
        metrics = [episode_metrics(agent_episodes) for agent_episodes in episodes]
        for k, agent_metrics in enumerate(metrics):
            self.run.eval_rows[k].append({"step": float(step), **summary(agent_metrics)})
            for key, value in self.run.eval_rows[k][-1].items():
                self.boards[k].add_scalar(f"eval/{key}", value, step)
        return episodes, metrics

    def log(self) -> None:
        trainer = self.run.trainer
        for episode in trainer.episodes[self.logged :]:
            self.episode_logs[episode.agent].write(episode.step, episode.length, episode.env_return)
        self.logged = len(trainer.episodes)
        self.spec_log.record(trainer.num_timesteps)  # one window per rollout
        record = trainer.rollouts[-1]
        for k, context in enumerate(self.contexts):
            self.run.rollout_rows[k].append(
                {
                    "step": record.step,
                    "reward": float(record.reward[k]),
                    "env_reward": float(record.env_reward[k]),
                }
            )
            self.boards[k].add_scalar("rollout/reward", float(record.reward[k]), record.step)
            write_rows(context.dir / "rollouts.csv", self.run.rollout_rows[k])

    def state(self) -> _Training:
        return self.run

    def close(self) -> None:
        for log, board in zip(self.episode_logs, self.boards, strict=True):
            log.close()
            board.close()

    def results(self, training_seconds: float) -> list[dict[str, Any]]:
        """The final evaluation (and validation), each run's result policy saved, and each
        run's result (``training_seconds``: the training's wall time, over every attempt)."""
        run, config, evaluation = self.run, self.config, self.config.evaluation
        trainer = run.trainer
        episodes, finals = self._evaluate_all(trainer.num_timesteps)
        _validate(run, self.contexts, config, trainer.num_timesteps)
        results = []
        for k, context in enumerate(self.contexts):
            write_rows(context.dir / "eval.csv", run.eval_rows[k])
            agent, extra = _chosen(run, k, context.dir, config, episodes, finals)
            save_trajectories(
                context.dir / "trajectories.npz", episodes[k], evaluation.trajectories
            )
            agent.save(context.dir / "policy.pt")
            rewards = [row["reward"] for row in run.rollout_rows[k]]
            results.append(
                _result(
                    run.eval_rows[k],
                    finals[k],
                    evaluation,
                    {
                        "train_steps_per_s": trainer.num_timesteps / training_seconds,
                        "reward_per_step": float(np.mean(rewards)),
                        **extra,
                    },
                )
            )
        return results


def _validate(
    run: _Training, contexts: Sequence[RunContext], config: QuadrotorConfig, step: int
) -> None:
    """With ``evaluation.select_over``: fly the validation episodes at ``step`` and keep each
    run's policy if it is that run's best so far (``validation.csv`` logs every score)."""
    evaluation = config.evaluation
    if not evaluation.selects_at(step, config.steps):
        return
    episodes = _agents_rollout(run.trainer, evaluation.validation(), config)
    for k, context in enumerate(contexts):
        means = summary(episode_metrics(episodes[k]))
        score, kept = _validation_score(means), run.kept[k]
        better = kept is None or score >= kept.score  # a tie goes to the later policy
        if better:
            run.kept[k] = _Kept(step, score, run.trainer.agent(k))
        run.validation_rows[k].append({"step": float(step), **means, "kept": float(better)})
        write_rows(context.dir / "validation.csv", run.validation_rows[k])


def _chosen(
    run: _Training,
    k: int,
    folder: Path,
    config: QuadrotorConfig,
    episodes: list[Episodes],
    finals: list[dict[str, NDArray[np.float64]]],
) -> tuple[PPOAgent, dict[str, float]]:
    """Run k's result policy and what its result adds: the last policy, or with
    ``evaluation.select_over`` the validation's choice, flown on the held-out episodes in
    place of ``episodes[k]`` and ``finals[k]`` (the last one saved as ``last_policy.pt``)."""
    last, kept = run.trainer.agent(k), run.kept[k]
    if kept is None:
        return last, {}
    extra = {
        "selected_step": float(kept.step),
        **{f"last_{key}": float(np.mean(finals[k][key])) for key in SELECTION_METRICS},
    }
    if kept.step == run.trainer.num_timesteps:
        return last, extra
    last.save(folder / "last_policy.pt")
    episodes[k] = rollout(kept.agent, config.evaluation, config.env, config.learner.ppo.gamma)
    finals[k] = episode_metrics(episodes[k])
    return kept.agent, extra


class _BatchPolicy:
    """``predict`` over S agents' copies of the evaluation episodes, agent k's in block k."""

    def __init__(self, trainer: PPOTrainer) -> None:
        self.trainer = trainer

    def predict(self, obs: NDArray[Any], deterministic: bool = True) -> tuple[NDArray[Any], None]:
        agents = self.trainer.agents
        actions = self.trainer.act(obs.reshape(agents, -1, obs.shape[-1]), deterministic)
        return actions.reshape(len(obs), -1), None


def _agents_rollout(
    trainer: PPOTrainer, evaluation: EvaluationConfig, config: QuadrotorConfig
) -> list[Episodes]:
    """Every agent's deterministic policy on the evaluation episodes, in one batched env."""
    episodes = rollout(
        _BatchPolicy(trainer),
        evaluation,
        config.env,
        config.learner.ppo.gamma,
        copies=trainer.agents,
    )
    count = evaluation.episodes
    blocks = [slice(k * count, (k + 1) * count) for k in range(trainer.agents)]
    return [Episodes(episodes.states[b], episodes.rewards[b], episodes.lengths[b]) for b in blocks]


def _result(
    rows: list[dict[str, float]],
    final: dict[str, NDArray[np.float64]],
    evaluation: EvaluationConfig,
    training: dict[str, float],
) -> dict[str, Any]:
    """A run's result: the final evaluation's means, steps to solve and hold, training."""
    means = summary(final)
    return {
        **{key: None if math.isnan(value) else value for key, value in means.items()},
        "steps_to_solve": steps_to_solve(
            rows, "success", evaluation.solved_success, evaluation.solved_consecutive
        ),
        **{
            f"steps_to_hold_{round(share * 100)}": steps_to_solve(
                rows, "hold", share, evaluation.solved_consecutive
            )
            for share in HOLD_SHARES
        },
        **training,
        **{f"eval_{key}": final[key].tolist() for key in ("success", "hold", "final_distance")},
    }


def train_sb3(spec: RunSpec, context: RunContext) -> dict[str, Any]:
    """Train one arm and seed with Stable-Baselines3; log to the run's folder; return the
    final evaluation's metrics."""
    config = _config(spec)
    learner, evaluation = config.learner, config.evaluation
    # One batched simulator steps every worker, seeded as the vectorised learner seeds an
    # agent's sub-envs; its infos carry each episode's return under reward (6), so
    # episodes.csv logs reward (6) for every arm.
    envs = SB3VecEnv(
        vector_env(learner.ppo.n_envs, config.env, learner.ppo.gamma),  # type: ignore[arg-type]
        sub_env_seeds(spec.seed, learner.ppo.n_envs, learner.ppo.env_seeding),
    )
    shaper = arms.make_shaper(spec.arm, config.shaping, DT)
    model = PPO(
        "MlpPolicy",
        envs,
        gamma=learner.ppo.gamma,
        learning_rate=(
            learner.ppo.learning_rate
            if learner.ppo.learning_rate_end is None
            else LinearSchedule(learner.ppo.learning_rate, learner.ppo.learning_rate_end, 1.0)
        ),
        vf_coef=learner.ppo.vf_coef,
        ent_coef=learner.ppo.ent_coef,
        max_grad_norm=learner.ppo.max_grad_norm,
        n_steps=learner.ppo.n_steps,
        batch_size=learner.ppo.batch_size,
        clip_range=learner.ppo.clip_range,
        n_epochs=learner.ppo.n_epochs,
        gae_lambda=learner.ppo.gae_lambda,
        policy_kwargs={
            "net_arch": list(learner.net_arch),
            "log_std_init": learner.ppo.log_std_init,
        },
        rollout_buffer_class=STLRolloutBuffer,
        rollout_buffer_kwargs={
            "shaper": shaper,
            "signal_map": SIGNALS,
            "partial_length": config.shaping.partial_length,
        },
        tensorboard_log=str(context.dir / "tb"),
        seed=spec.seed,
        device="cpu",  # a small MLP: a GPU only adds transfers
        verbose=0,
    )

    progress = PeriodicEvaluation(
        lambda m: evaluate(m, evaluation, config.env, learner.ppo.gamma),
        evaluation.every,
        config.steps,
        context,
    )
    rewards = RolloutRewardLogger(context.dir / "rollouts.csv")
    spec_log = STLLoggerCallback(statistics=arms.make_statistics(shaper, SPEC, DT))
    callbacks = [
        STLRolloutCallback(),
        EpisodeLogger(context.dir / "episodes.csv"),
        rewards,
        spec_log,
    ]
    start = time.perf_counter()
    model.learn(config.steps, callback=CallbackList([*callbacks, progress]), tb_log_name="run")
    training_seconds = time.perf_counter() - start - progress.seconds

    episodes = rollout(model, evaluation, config.env, learner.ppo.gamma)
    final = episode_metrics(episodes)
    progress.add(model.num_timesteps, final)
    write_rows(context.dir / "eval.csv", progress.rows)
    SpecLog.write_records(context.dir, spec_log.records)
    save_trajectories(context.dir / "trajectories.npz", episodes, evaluation.trajectories)
    model.save(context.dir / "model.zip")
    return _result(
        progress.rows,
        final,
        evaluation,
        {
            "train_steps_per_s": model.num_timesteps / training_seconds,
            "reward_per_step": float(np.mean(rewards.rewards)),
        },
    )
