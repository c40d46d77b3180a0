"""Flying policies on fixed held-out goals: the envs, the rollouts, the per-episode metrics, and
the reference controller's row."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

import stlreward.envs  # noqa: F401  (registers stlreward/Quadrotor-v0)
from stlreward.envs.controllers import GeometricController
from stlreward.envs.quadrotor_v0 import DEFAULT_MAX_EPISODE_STEPS, DT, OBSERVATION_LAYOUT
from stlreward.experiments.logs import summary
from stlreward.experiments.records import write_json_atomic
from stlreward.learners.ppo import BatchEnv
from stlreward.semantics import robustness
from stlreward.studies.quadrotor.config import (
    EvaluationConfig,
    QuadrotorConfig,
    paper_ppo,
)
from stlreward.studies.quadrotor.env import EnvConfig
from stlreward.studies.quadrotor.task import (
    CONJUNCTS,
    GOAL_RADIUS,
    GOAL_TIME,
    HOLD_TIME,
    MAX_RATE,
    SIGNALS,
    SPEC,
)

PAPER_GAMMA = paper_ppo().gamma
"""The discount a rollout's returns use when its caller gives none: Table II's."""

POSITION, GOAL, BODY_RATE, COLLISION = (
    OBSERVATION_LAYOUT[name] for name in ("position", "goal", "body_rate", "collision")
)


def vector_env(num_envs: int, env: EnvConfig, gamma: float) -> BatchEnv:
    """The batched env of ``num_envs`` workers with the ``[env]`` section's options
    (:meth:`EnvConfig.make`)."""
    return env.make(num_envs, gamma)


# ----------------------------------------------------------------------------------------------
# Evaluation


class Episodes(NamedTuple):
    """Evaluation episodes, padded to the longest.

    Attributes:
        states: observations, shape ``(episodes, T + 1, D)`` for the env's D values (32 in
            the learning design): the reset observation, then the
            state each action reached; rows past an episode's end are NaN.
        rewards: reward (6) of each step, shape ``(episodes, T)``, NaN past the end.
        lengths: steps per episode, shape ``(episodes,)``.
    """

    states: NDArray[np.float64]
    rewards: NDArray[np.float64]
    lengths: NDArray[np.intp]


def rollout(
    model: Any,
    evaluation: EvaluationConfig,
    env: EnvConfig,
    gamma: float = PAPER_GAMMA,
    copies: int = 1,
) -> Episodes:
    """Run the deterministic policy once on each fixed evaluation episode.

    Episode i starts from the env reset with seed ``evaluation.seed + i`` (one batched
    :class:`~stlreward.envs.QuadrotorVectorEnv`, whose sub-env i is that env) and runs until
    it ends (the 1000-step time limit, or a termination the env's settings ask for).

    Args:
        model: anything with SB3's ``predict(obs, deterministic=True)``.
        evaluation: the episodes.
        env: the environment's settings (as in training).
        gamma: the learner's discount, which sets the env's terminal reward (6).
        copies: run the episodes this many times over in one batch (block c of ``episodes``
            sub-envs is copy c), for a ``model`` that acts for several agents at once.
    """
    total = copies * evaluation.episodes
    envs = vector_env(total, env, gamma)
    episode_seeds = [evaluation.seed + i for i in range(evaluation.episodes)]
    obs, _ = envs.reset(seed=episode_seeds * copies)
    states, rewards = [obs.astype(np.float64)], []
    lengths = np.zeros(total, dtype=np.intp)
    active = np.ones(total, dtype=bool)
    while active.any():
        # One batched forward pass; ended episodes' sub-envs autoreset and are masked out
        # (SAME_STEP: the observation of an ended sub-env is already its next start).
        actions, _ = model.predict(obs, deterministic=True)
        obs, reward, terminated, truncated, info = envs.step(actions)
        reached = obs.copy()
        for i in np.flatnonzero(terminated | truncated).tolist():
            reached[i] = info["final_obs"][i]
        states.append(np.where(active[:, None], reached, np.nan))
        rewards.append(np.where(active, reward, np.nan))
        lengths += active
        active &= ~(terminated | truncated)
    return Episodes(np.stack(states, axis=1), np.stack(rewards, axis=1), lengths)


def episode_metrics(episodes: Episodes) -> dict[str, NDArray[np.float64]]:
    """Per-episode metrics of evaluation episodes.

    Returns:
        Arrays of shape ``(episodes,)``: ``success`` (1 where the quadrotor came within 5 cm
        of the goal within 5 s); ``time_to_goal`` (seconds to the first such step, NaN if
        never); ``final_distance`` (m, at the last step); ``rate_violation`` (share of steps
        with ‖θ̇‖ > 5°/s); ``crash`` (1 where the collision flag was ever set);
        ``flight_time`` (s until the episode ended, 5 if it ran its whole length);
        ``satisfied`` (1 where spec (7) holds on the whole episode under classical
        semantics, ρ > 0); ``env_return`` (the episode's return under reward (6)); ``hold``
        (1 where the episode ran its full 5 s and its last second stayed within 5 cm);
        ``rho_reach`` and ``rho_rate`` (the classical robustness of each conjunct of (7),
        m and rad/s: the smaller one is ρ of (7)).
    """
    rows = [
        _metrics(episodes.states[i, 1 : length + 1], episodes.rewards[i, :length])
        for i, length in enumerate(episodes.lengths)
    ]
    return {key: np.array([row[key] for row in rows]) for key in rows[0]}


def _metrics(states: NDArray[np.float64], rewards: NDArray[np.float64]) -> dict[str, float]:
    # states: shape [T, 16], the state each of the episode's T actions reached
    position, goal = states[:, POSITION], states[:, GOAL]
    distance = np.linalg.norm(position - goal, axis=1)
    reached = distance[: round(GOAL_TIME / DT)] <= GOAL_RADIUS
    signals = {name: states[:, columns] for name, columns in SIGNALS.items()}
    rho = robustness(SPEC, signals, "classical", DT)[0]
    hold_steps = round(HOLD_TIME / DT)
    full = len(distance) == DEFAULT_MAX_EPISODE_STEPS
    return {
        "hold": float(full and bool((distance[-hold_steps:] <= GOAL_RADIUS).all())),
        "success": float(reached.any()),
        # sample k is the state after k + 1 control periods
        "time_to_goal": float((np.argmax(reached) + 1) * DT) if reached.any() else math.nan,
        "final_distance": float(distance[-1]),
        "rate_violation": float((np.linalg.norm(states[:, BODY_RATE], axis=1) > MAX_RATE).mean()),
        "crash": float(states[:, COLLISION].any()),
        # how long it flew before a crash or leaving the region ended it (5 s: the whole episode)
        "flight_time": float(len(distance) * DT),
        "satisfied": float(rho > 0),
        "env_return": float(rewards.sum()),
        **{key: float(robustness(f, signals, "classical", DT)[0]) for key, f in CONJUNCTS.items()},
    }


def evaluate(
    model: Any, evaluation: EvaluationConfig, env: EnvConfig, gamma: float = PAPER_GAMMA
) -> dict[str, NDArray[np.float64]]:
    """Per-episode metrics (:func:`episode_metrics`) of the policy on the evaluation episodes."""
    return episode_metrics(rollout(model, evaluation, env, gamma))


REFERENCE = "reference controller"
"""The row and folder of the geometric controller's evaluation in every quadrotor result."""


def reference_result(config: QuadrotorConfig, folder: Path | None = None) -> dict[str, Any]:
    """The reference controller's metrics on the evaluation episodes, in a run result's form.

    With ``folder``, also saves its paths (``trajectories.npz``) and metrics (``metrics.json``)
    there.
    """
    controller = GeometricController(action_scale=config.env.action_scale)
    episodes = rollout(controller, config.evaluation, config.env, config.learner.ppo.gamma)
    metrics = episode_metrics(episodes)
    result: dict[str, Any] = {
        key: None if math.isnan(value) else value for key, value in summary(metrics).items()
    }
    if folder is not None:
        folder.mkdir(parents=True, exist_ok=True)
        save_trajectories(folder / "trajectories.npz", episodes, config.evaluation.trajectories)
        write_json_atomic(
            folder / "metrics.json", {**result, "eval_hold": metrics["hold"].tolist()}
        )
    return result


def save_trajectories(path: Path, episodes: Episodes, count: int) -> None:
    """The first ``count`` episodes' positions (reset state first) and goals, for the 3-D plot."""
    np.savez_compressed(
        path,
        positions=episodes.states[:count, :, POSITION],
        goals=episodes.states[:count, 0, GOAL],
    )
