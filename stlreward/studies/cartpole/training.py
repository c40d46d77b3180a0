"""Case study 1 (paper, Sec. V-A): cart-pole with Double DQN, STL-shaped against vanilla.

Every arm trains the same learner with the same hyperparameters on Gymnasium's ``CartPole-v1``;
only the reward the learner sees differs:

* ``vanilla``: the paper's eq. (4), +1 per step and −10 when the episode terminates (the pole
  falls or the cart leaves the track; the time limit at 500 steps is a truncation, not a failure).
* ``bhnr``: BHNR rewards of spec (5), ``G(F(|ẋ| < 0.01) ∧ |θ| < 2° ∧ |x| < 0.5)``, filtering
  semantics, partial signals of 15 steps (Table I), delivered by ``STLReplayBuffer``.
* ``tltl``: the robustness of the whole episode at its last step (Li, Vasile & Belta).
* ``past_window``: the robustness of the last w steps, as public re-implementations do.

Two implementations train the same algorithm (``learner.implementation``): ``"vectorized"`` (the
default) trains every seed of an arm as one batch of agents in one process
(:class:`stlreward.learners.dqn.VectorDoubleDQN`, tested update for update against SB3's);
``"sb3"`` trains each run with Stable-Baselines3 (:class:`stlreward.integrations.sb3.DoubleDQN`
with an ``STLReplayBuffer``). ``docs/results/vectorized-equivalence.md`` compares their results.

Each run logs its training episodes (``episodes.csv``), periodic evaluations (``eval.csv``),
what its learner was trained on and how its training episodes did under spec (5) every
``STL_WINDOW`` steps (``stl.csv``, :class:`~stlreward.experiments._sb3.SpecLog`) and
TensorBoard scalars (``tb/``), and returns the final evaluation's metrics on held-out episodes:
length, satisfaction of spec (5) under classical semantics, the cart's drift, and the time
share inside |θ| < 2° and |x| < 0.5.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Literal, SupportsFloat

import gymnasium as gym
import numpy as np
import torch
from numpy.typing import NDArray
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from torch.utils.tensorboard import SummaryWriter

from stlreward.envs.cartpole_agents import RESET_BOUND, SeededCartPoles
from stlreward.experiments import arms
from stlreward.experiments._sb3 import (
    EpisodeLog,
    PeriodicEvaluation,
    SpecLog,
    steps_to_solve,
    summary,
    write_rows,
)
from stlreward.experiments.batches import in_batches
from stlreward.experiments.config import ConfigError, EvaluationSchedule, from_mapping
from stlreward.experiments.efficiency import efficiency, efficiency_table, plot_share_solved
from stlreward.experiments.records import RunContext, RunSpec, write_text_atomic
from stlreward.experiments.registry import CaseStudy
from stlreward.experiments.report import (
    ARM_COLOURS,
    Metric,
    load_runs,
    small_run_warning,
    spec_section,
    write_report,
)
from stlreward.integrations.sb3 import DoubleDQN, STLLoggerCallback, STLReplayBuffer
from stlreward.integrations.sb3.callbacks import EpisodeLogger, EpisodeTargetSync
from stlreward.learners.batched import LearnerError
from stlreward.learners.dqn import DQNSettings, VectorDoubleDQN
from stlreward.semantics import robustness
from stlreward.shaping import PartialSignalRecorder, RecorderGroup

__all__ = [
    "ARMS",
    "CASE_STUDY",
    "CartPoleConfig",
    "EvaluationConfig",
    "LearnerConfig",
    "ShapingConfig",
    "evaluate",
    "evaluate_agents",
    "train",
    "train_sb3",
    "train_vectorized",
]

ENV_ID = "CartPole-v1"
DT = 0.02  # CartPole-v1's integration step tau, in seconds
SPEC = "G(F(abs(x_dot) < 0.01) & abs(theta) < 2 deg & abs(x) < 0.5)"
SIGNALS = {"x": 0, "x_dot": 1, "theta": 2, "theta_dot": 3}
STL_WINDOW = 1000
"""Env steps per row of each run's ``stl.csv`` (two episodes or more of up to 500 steps)."""
ARMS = arms.ARMS


@dataclass(frozen=True)
class LearnerConfig:
    """Double DQN: Table I of the paper, and the settings it leaves open."""

    gamma: float = 0.95
    """discount factor (Table I)"""
    learning_rate: float = 1e-3
    """Adam learning rate (Table I)"""
    buffer_size: int = 2000
    """uniform replay memory (Table I)"""
    target_update: int = 15
    """target network sync period (Table I), in units of ``target_update_unit``"""
    target_update_unit: Literal["episodes", "steps"] = "episodes"
    """Table I does not say; every 15 episodes kept Q-values in range and learned best at 50k
    steps (docs/results/table1-reading.md)"""
    loss: Literal["mse", "huber"] = "mse"
    """'mse' or 'huber' (SB3's default, under which Table I's settings diverge)"""
    net_arch: tuple[int, ...] = (64, 64)
    """hidden layers of the ReLU MLP"""
    batch_size: int = 64
    learning_starts: int = 100
    train_freq: int = 4
    """env steps between gradient steps (SB3's default; 1 learned worse, table1-reading.md)"""
    exploration_fraction: float = 0.1
    exploration_final_eps: float = 0.05
    implementation: Literal["vectorized", "sb3"] = "vectorized"
    """'vectorized': all seeds of an arm in one process (stlreward.learners); 'sb3': one
    Stable-Baselines3 process per run; the same algorithm (results/vectorized-equivalence.md)"""

    def __post_init__(self) -> None:
        if self.implementation not in ("vectorized", "sb3"):
            raise ConfigError(
                f"learner.implementation must be 'vectorized' or 'sb3', received "
                f"{self.implementation!r}"
            )
        try:  # the learner's own checks (gamma in [0, 1], a positive learning rate, ...)
            self.dqn_settings()
        except LearnerError as error:
            raise ConfigError(f"learner: {error}") from None

    def dqn_settings(self) -> DQNSettings:
        """The vectorised learner's settings (every field but ``implementation``)."""
        names = {f.name for f in fields(DQNSettings)} & {f.name for f in fields(self)}
        return DQNSettings(n_actions=2, **{name: getattr(self, name) for name in names})


@dataclass(frozen=True)
class ShapingConfig:
    """The STL arms' rewards."""

    spec: str = SPEC
    """spec (5) of the paper"""
    semantics: str = "filtering"
    """the paper uses the filtering semantics (+, ×, 1, 0) for cart-pole"""
    partial_length: int = 15
    """τ_p, steps per partial signal (Table I)"""
    past_window: int = 15
    """w of the past_window baseline"""
    terminal_reward: float | Literal["worst"] = "worst"
    """reward of a terminating step: 'worst' (⊥, 0 under filtering) or a number"""
    scales: dict[str, float] = field(default_factory=dict)
    """signal name to a positive scale for the ``bhnr_scaled`` arm: each predicate of the spec
    is divided by its signals' scale (e.g. ``{x = 0.5, theta = 0.0349}``: the bounds of spec
    (5)), so conjuncts in different units weigh alike"""


@dataclass(frozen=True)
class EvaluationConfig(EvaluationSchedule):
    """Deterministic evaluation on fixed, held-out episodes."""

    solved_length: float = 475.0
    """an evaluation with at least this mean episode length counts as solving"""


@dataclass(frozen=True)
class CartPoleConfig:
    """The whole experiment: arms × seeds, each a run of ``steps`` env steps."""

    arms: tuple[str, ...] = ARMS
    seeds: int = 10
    first_seed: int = 0
    """seeds are first_seed … first_seed + seeds − 1 (other seeds rerun a study elsewhere)"""
    steps: int = 50_000
    workers: int = 2
    """parallel runs (processes with one torch thread each)"""
    learner: LearnerConfig = field(default_factory=LearnerConfig)
    shaping: ShapingConfig = field(default_factory=ShapingConfig)
    evaluation: EvaluationConfig = field(default_factory=EvaluationConfig)

    def __post_init__(self) -> None:
        arms.check_runs(self, DT, SIGNALS)


# ----------------------------------------------------------------------------------------------
# One run


class VanillaReward(gym.Wrapper[Any, Any, Any, Any]):
    """Eq. (4): +1 per step, −10 when the episode terminates (not when it is truncated)."""

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        obs, _, terminated, truncated, info = self.env.step(action)
        return obs, (-10.0 if terminated else 1.0), terminated, truncated, info


def make_env(seed: int) -> gym.Env[Any, Any]:
    """CartPole-v1 with the vanilla reward (4), the same for every arm: the STL arms' buffers
    replace the reward, and SB3's Monitor logs the vanilla return for all of them."""
    env = VanillaReward(gym.make(ENV_ID))
    env.reset(seed=seed)
    env.action_space.seed(seed)
    return env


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
    specs, contexts = [specs[i] for i in order], [contexts[i] for i in order]
    config = _config(specs[0])
    evaluation, seeds = config.evaluation, [spec.seed for spec in specs]
    logs = [EpisodeLog(context.dir / "episodes.csv") for context in contexts]
    # the same folder layout as SB3's tensorboard_log (tb/run_1), with the evaluations
    boards = [SummaryWriter(str(context.dir / "tb" / "run_1")) for context in contexts]
    recorders, spec_logs = [], []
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
                normalize=arms.make_normalizer(arm, len(block), config.learner.gamma),
                statistics=statistics,
            )
        )
        folders, writers = [contexts[k].dir for k in block], [boards[k] for k in block]
        spec_logs.append(SpecLog(statistics, folders, boards=writers))
    agents = VectorDoubleDQN(
        SeededCartPoles(seeds),
        None,
        None,
        config.learner.dqn_settings(),
        seeds,
        recorder=RecorderGroup(recorders),
    )
    rows: list[list[dict[str, float]]] = [[] for _ in specs]
    lengths, returns = np.zeros(len(specs), dtype=np.int64), np.zeros(len(specs))

    def on_step(agents: VectorDoubleDQN, step: Any) -> None:
        lengths[:] += 1
        returns[:] += vanilla_rewards(step)
        for k in np.flatnonzero(step.terminated | step.truncated):
            logs[k].write(agents.num_timesteps, int(lengths[k]), float(returns[k]))
        lengths[step.terminated | step.truncated] = 0
        returns[step.terminated | step.truncated] = 0.0
        steps_done = int(agents.num_timesteps)
        if evaluation.every and steps_done % evaluation.every == 0 and steps_done < config.steps:
            for agent, metrics in enumerate(evaluate_agents(agents.greedy, len(seeds), evaluation)):
                rows[agent].append({"step": float(steps_done), **summary(metrics)})
                write_rows(contexts[agent].dir / "eval.csv", rows[agent])  # readable while running
                for key, value in rows[agent][-1].items():
                    boards[agent].add_scalar(f"eval/{key}", value, steps_done)
                boards[agent].add_scalar("train/loss", float(agents.losses[agent]), steps_done)
        if steps_done % STL_WINDOW == 0 or steps_done == config.steps:
            agents.record_steps()  # the window's steps, not only those of past gradient steps
            for spec_log in spec_logs:
                spec_log.record(steps_done)
        if steps_done % 100 == 0 or steps_done == config.steps:
            for context in contexts:
                context.progress(steps_done, config.steps)

    try:
        agents.learn(config.steps, env_reward=vanilla_rewards, on_step=on_step)
    finally:
        for log, board in zip(logs, boards, strict=True):
            log.close()
            board.close()
    results = []
    for k, metrics in enumerate(evaluate_agents(agents.greedy, len(seeds), evaluation)):
        rows[k].append({"step": float(config.steps), **summary(metrics)})
        write_rows(contexts[k].dir / "eval.csv", rows[k])
        results.append(_result(rows[k], metrics, evaluation))
    return [results[order.index(i)] for i in range(len(order))]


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
    by_episodes = learner.target_update_unit == "episodes"
    shaper = arms.make_shaper(spec.arm, config.shaping, DT)
    model = DoubleDQN(
        "MlpPolicy",
        make_env(spec.seed),
        loss=learner.loss,
        gamma=learner.gamma,
        learning_rate=learner.learning_rate,
        buffer_size=learner.buffer_size,
        batch_size=learner.batch_size,
        learning_starts=learner.learning_starts,
        train_freq=learner.train_freq,
        exploration_fraction=learner.exploration_fraction,
        exploration_final_eps=learner.exploration_final_eps,
        # SB3 counts target updates in env steps; "never" when syncing by episodes instead.
        target_update_interval=2**62 if by_episodes else learner.target_update,
        policy_kwargs={"net_arch": list(learner.net_arch), "activation_fn": torch.nn.ReLU},
        replay_buffer_class=STLReplayBuffer,
        replay_buffer_kwargs={
            "shaper": shaper,
            "signal_map": SIGNALS,
            "partial_length": config.shaping.partial_length,
            "normalize": arms.make_normalizer(spec.arm, 1, learner.gamma),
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
        callbacks.append(EpisodeTargetSync(learner.target_update))
    model.learn(config.steps, callback=CallbackList(callbacks), tb_log_name="run")
    final = evaluate(model, evaluation)
    periodic.add(config.steps, final)
    write_rows(context.dir / "eval.csv", periodic.rows)
    SpecLog.write_records(context.dir, spec_log.records)
    return _result(periodic.rows, final, evaluation)


# ----------------------------------------------------------------------------------------------
# Evaluation


def evaluate(model: Any, evaluation: EvaluationConfig) -> dict[str, np.ndarray]:
    """Run the greedy policy on the fixed evaluation episodes; per-episode metrics.

    Returns:
        Arrays of shape ``(episodes,)``: ``length``; ``satisfied`` (1 where spec (5) holds under
        classical semantics, ρ > 0); ``drift_x`` and ``drift_x_dot`` (mean |x| and |ẋ| over the
        last 100 steps); ``inside`` (share of steps with |θ| < 2° and |x| < 0.5).
    """
    envs = [gym.make(ENV_ID) for _ in range(evaluation.episodes)]
    obs = np.stack([env.reset(seed=evaluation.seed + i)[0] for i, env in enumerate(envs)])
    traces: list[list[np.ndarray]] = [[] for _ in envs]
    active = np.ones(len(envs), dtype=bool)
    while active.any():
        # One batched forward pass for all episodes still running.
        actions, _ = model.predict(obs[active], deterministic=True)
        for i, action in zip(np.flatnonzero(active), actions, strict=True):
            obs[i], _, terminated, truncated, _ = envs[i].step(int(action))
            traces[i].append(obs[i].copy())  # a step's sample is the state its action reached
            active[i] = not (terminated or truncated)
    metrics = [_episode_metrics(np.asarray(trace, dtype=np.float64)) for trace in traces]
    return {key: np.array([m[key] for m in metrics]) for key in metrics[0]}


def evaluate_agents(
    greedy: Callable[[NDArray[np.float32]], NDArray[np.int64]],
    agents: int,
    evaluation: EvaluationConfig,
) -> list[dict[str, np.ndarray]]:
    """:func:`evaluate` for S agents at once: ``greedy`` maps ``(S, episodes, 4)`` observations
    to ``(S, episodes)`` actions. The episodes are the same fixed ones (``CartPole-v1`` reset
    with seeds ``evaluation.seed + i``), stepped together; one metrics dict per agent."""
    episodes = evaluation.episodes
    starts = np.stack(
        [  # CartPole-v1's reset(seed=s): uniform in [-0.05, 0.05] from default_rng(s)
            np.random.default_rng(evaluation.seed + i).uniform(-RESET_BOUND, RESET_BOUND, 4)
            for i in range(episodes)
        ]
    )
    envs = SeededCartPoles([0] * (agents * episodes))
    obs = envs.set_states(np.tile(starts, (agents, 1)))
    states, active = [], np.ones(agents * episodes, dtype=bool)
    lengths = np.zeros(agents * episodes, dtype=np.int64)
    while active.any():
        step = envs.step(greedy(obs.reshape(agents, episodes, 4)).reshape(-1))
        states.append(step.next_obs)  # a step's sample is the state its action reached
        lengths += active
        active &= ~(step.terminated | step.truncated)
        obs = step.obs
    trace = np.stack(states, axis=1).astype(np.float64)  # (agents · episodes, T, 4)
    metrics = [_episode_metrics(trace[i, : lengths[i]]) for i in range(agents * episodes)]
    return [
        {
            key: np.array([m[key] for m in metrics[k * episodes : (k + 1) * episodes]])
            for key in metrics[0]
        }
        for k in range(agents)
    ]


def _episode_metrics(states: np.ndarray) -> dict[str, float]:
    signals = {name: states[:, index] for name, index in SIGNALS.items()}
    rho = robustness(SPEC, signals, "classical", DT)[0]
    tail = states[-100:]
    inside = (np.abs(states[:, 2]) < math.radians(2)) & (np.abs(states[:, 0]) < 0.5)
    return {
        "length": float(len(states)),
        "satisfied": float(rho > 0),
        "drift_x": float(np.abs(tail[:, 0]).mean()),
        "drift_x_dot": float(np.abs(tail[:, 1]).mean()),
        "inside": float(inside.mean()),
    }


# ----------------------------------------------------------------------------------------------
# The experiment: runs, then the figure and the table


METRICS = (
    Metric("length", "eval. episode length"),
    Metric("satisfied", "spec (5) satisfied, %", scale=100.0),
    Metric("drift_x", "mean abs(x), last 100 steps", "{:.3f}"),
    Metric("drift_x_dot", "mean abs(x_dot), last 100 steps", "{:.3f}"),
    Metric("inside", "time in abs(θ)<2° and abs(x)<0.5, %", scale=100.0),
    Metric("steps_to_solve", "steps to solve", "{:.0f}"),
)
PANELS = (
    ("length", "evaluation episode length (20 fixed episodes)"),
    ("drift_x", "cart drift: mean |x| over the last 100 steps"),
)


def write_cartpole_report(root: Path, config: CartPoleConfig, command: str = "") -> Path:
    """Write the figures and ``report.md`` of the finished runs under ``root``."""
    order = arms.KNOWN_ARMS
    figure, table = write_report(
        root,
        METRICS,
        PANELS,
        config.steps,
        "CartPole-v1, Double DQN: vanilla reward (4) against STL-shaped rewards of spec (5)",
        "cartpole.png",
        order=order,
    )
    runs = load_runs(root, order)
    evaluation = config.evaluation
    effort = efficiency(runs, "length", evaluation.solved_length, evaluation.solved_consecutive)
    solved_figure = plot_share_solved(
        root / "cartpole-solved.png",
        effort,
        ARM_COLOURS,
        f"CartPole-v1: seeds solved ({evaluation.solved_consecutive} evaluations in a row "
        f">= {evaluation.solved_length:g})",
    )
    reference = "vanilla" if "vanilla" in runs else next(iter(runs))
    report = root / "report.md"
    write_text_atomic(
        report,
        "# Cart-pole: Double DQN, vanilla against STL-shaped rewards\n\n"
        + (f"Command: `{command}`\n\n" if command else "")
        + small_run_warning(runs)
        + f"Config: `{root / 'config.json'}` (learner: {config.learner.implementation}). Each "
        "cell: mean [95 % bootstrap percentile CI] over seeds of the final evaluation; "
        f"evaluation on {evaluation.episodes} fixed held-out episodes with the greedy policy. "
        f"Steps to solve: the first of {evaluation.solved_consecutive} consecutive evaluations "
        f"with mean length >= {evaluation.solved_length:g} (runs that solved / all).\n\n"
        + table
        + f"\n\n![learning curves]({figure.name})\n\n"
        "## Sample efficiency\n\n"
        f"Per seed, from the evaluations every {evaluation.every} steps: the first with mean "
        f"length >= {evaluation.solved_length:g} (first success), the first of "
        f"{evaluation.solved_consecutive} in a row (solved; medians over the runs that did); "
        "AUC is the area under the evaluation-length curve over the span of steps (its mean "
        "level), mean [95 % bootstrap CI]. Tests against the reference arm, two-sided: "
        "log-rank on steps to solve (runs that never solved censored at the budget) and "
        "Mann–Whitney U on the AUC.\n\n"
        + efficiency_table(effort, reference, "episode length")
        + f"\n\n![share of seeds solved]({solved_figure.name})\n"
        + spec_section(runs),
    )
    return report


CASE_STUDY = CaseStudy(
    name="cartpole",
    config_class=CartPoleConfig,
    train=train,
    report=write_cartpole_report,
    metrics=METRICS,
    panels=PANELS,
    reads=arms.reads,
    known_arms=arms.KNOWN_ARMS,
)
"""The case study (the registry's ``"cartpole"``)."""
