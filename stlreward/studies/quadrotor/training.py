"""Case study 2 (paper, Sec. V-B): quadrotor position control with PPO, STL-shaped against vanilla.

Every arm trains the same learner (PPO, Table II) with the same hyperparameters on
``stlreward/Quadrotor-v0``; only the reward the learner sees differs:

* ``vanilla``: the env's own reward, the paper's eq. (6) (Hwangbo et al.).
* ``bhnr``: BHNR rewards of spec (7), ``G(F[0,5](‖x − g‖ ≤ 0.05) ∧ ‖θ̇‖ ≤ 5°/s)``, classical
  semantics, partial signals of 100 steps (Table II), delivered by ``STLRolloutBuffer``.
* ``tltl``: the robustness of the whole episode at its last step (Li, Vasile & Belta).
* ``past_window``: the robustness of spec (7) on the last w steps, as public
  re-implementations do.

Termination. Classical BHNR rewards, like reward (6), are mostly negative, so an episode that
can end early teaches the agent to end it (design.md, "Termination and evaluation"). The env's
default is kept: a crash does not end the episode (``env.terminate_on_collision = False``); the
quadrotor lies on the ground collecting bad rewards until the 1000-step (5 s) time limit, a
truncation that PPO bootstraps. No step ever terminates, so the STL arms' ``terminal_reward``
never applies; it must still be a number under classical semantics (⊥ = −∞), and its default is
the bound that stays safe if termination is switched on: −60.5 / (1 − γ) = −1210, the
discounted return of the worst rate margin (5°/s − ‖θ̇‖ with every body rate at the gyro clip,
‖θ̇‖ ≤ 60.5 rad/s) at every later step. With ``terminate_on_collision = True`` the vanilla arm
keeps reward (6) at the crash (there is no finite worst for it), so crashing can pay there.

Each run logs its training episodes (``episodes.csv``: the return under reward (6), whatever
the arm), its rollouts (``rollouts.csv``: the mean per step of its own reward and of (6)),
periodic evaluations (``eval.csv``), per rollout the delivered rewards and the binding share of
each conjunct of its spec (``stl.csv``, :class:`~stlreward.experiments._sb3.SpecLog`),
TensorBoard scalars (``tb/``), the final evaluation's paths (``trajectories.npz``) and the
trained policy (``policy.pt``, :meth:`stlreward.learners.ppo.PPOAgent.load`; SB3's
``model.zip`` on the SB3 path), and returns the final evaluation's metrics on fixed held-out
goals.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal, NamedTuple

import numpy as np
from gymnasium.vector import AutoresetMode
from numpy.typing import NDArray
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import CallbackList
from stable_baselines3.common.utils import LinearSchedule
from torch.utils.tensorboard import SummaryWriter

import stlreward.envs  # noqa: F401  (registers stlreward/Quadrotor-v0)
from stlreward.envs import QuadrotorVectorEnv
from stlreward.envs.controllers import GeometricController
from stlreward.envs.quadrotor_v0 import (
    DEFAULT_MAX_EPISODE_STEPS,
    DT,
    TaskOptions,
    worst_step_reward,
)
from stlreward.experiments import arms
from stlreward.experiments._sb3 import (
    EpisodeLog,
    PeriodicEvaluation,
    RolloutRewardLogger,
    SpecLog,
    steps_to_solve,
    summary,
    write_rows,
)
from stlreward.experiments.batches import in_batches
from stlreward.experiments.checkpoint import BatchCheckpoint
from stlreward.experiments.config import (
    ConfigError,
    EvaluationSchedule,
    from_mapping,
)
from stlreward.experiments.records import RunContext, RunSpec, write_json_atomic, write_text_atomic
from stlreward.experiments.registry import CaseStudy
from stlreward.experiments.report import (
    Metric,
    TrainingCurve,
    load_runs,
    plot_trajectories,
    results_table,
    spec_section,
    write_report,
)
from stlreward.integrations.sb3 import STLLoggerCallback, STLRolloutBuffer, STLRolloutCallback
from stlreward.integrations.sb3.callbacks import EpisodeLogger
from stlreward.integrations.sb3.vec_env import SB3VecEnv
from stlreward.learners.batched import EnvSeeding, LearnerError, sub_env_seeds
from stlreward.learners.ppo import PPOAgent, PPOSettings, PPOTrainer
from stlreward.semantics import robustness
from stlreward.shaping.normalize import ReturnStdRewards

__all__ = [
    "ARMS",
    "CASE_STUDY",
    "EnvConfig",
    "EvaluationConfig",
    "LearnerConfig",
    "QuadrotorConfig",
    "ShapingConfig",
    "LEARNING_DESIGN",
    "evaluate",
    "episode_metrics",
    "learning_design",
    "reference_result",
    "rollout",
    "train",
    "write_quadrotor_report",
]

ENV_ID = "stlreward/Quadrotor-v0"
SPEC = "G(F[0,5](norm(pos - goal) <= 0.05) & norm(omega) <= 5 deg/s)"
SIGNALS = {"pos": slice(0, 3), "goal": slice(12, 15), "omega": slice(9, 12)}
"""Spec (7)'s signals in the observation: position, goal, body rates (vector signals)."""
ABSOLUTE_COLUMNS = tuple(
    column for name in ("pos", "goal") for column in range(SIGNALS[name].start, SIGNALS[name].stop)
)
"""The observation's absolute coordinates, the position and the goal, which
``learner.policy_inputs = "relative"`` hides from the policy (the dynamics depend on neither,
only on the goal relative to the position; the ground aside)."""
VELOCITY_COLUMNS = (6, 7, 8)
"""The world-frame velocity, which ``learner.policy_inputs = "heading"`` also hides: the
policy reads it in the heading frame (``env.heading_frame``)."""
POLICY_HIDES = {
    "all": (),
    "relative": ABSOLUTE_COLUMNS,
    "heading": ABSOLUTE_COLUMNS + VELOCITY_COLUMNS,
}
"""The observation values each ``learner.policy_inputs`` keeps from the policy's mean network."""
ARMS = arms.ARMS
GOAL_RADIUS = 0.05
"""Spec (7): within 5 cm of the goal ..."""
GOAL_TIME = 5.0
"""... within 5 s ..."""
MAX_RATE = math.radians(5.0)
"""... with ‖θ̇‖ at most 5°/s."""
HOLD_SHARES = (0.5, 0.9)
"""Steps to 50 % and 90 % hold: the first of ``solved_consecutive`` evaluations at that share."""
HOLD_TIME = 1.0
"""``hold``: within the goal radius over the whole last second of a full episode."""
CONJUNCTS = {
    "rho_reach": "G(F[0,5](norm(pos - goal) <= 0.05))",
    "rho_rate": "G(norm(omega) <= 5 deg/s)",
}
"""Spec (7)'s two conjuncts, each alone: under classical semantics ρ of (7) is their minimum."""


@dataclass(frozen=True)
class LearnerConfig:
    """PPO: Table II of the paper; what it leaves open is SB3's default."""

    gamma: float = 0.95
    """discount factor (Table II)"""
    learning_rate: float = 1e-3
    """Adam learning rate (Table II); the start of the schedule if ``learning_rate_end``"""
    learning_rate_end: float | None = None
    """None: a constant learning rate (Table II); a value: the rate goes linearly from
    ``learning_rate`` to this over the run's ``steps`` (SB3's ``LinearSchedule``)"""
    vf_coef: float = 0.5
    """value loss coefficient (Table II)"""
    ent_coef: float = 0.01
    """entropy coefficient (Table II)"""
    max_grad_norm: float = 0.5
    """gradient norm clip (Table II)"""
    n_envs: int = 4
    """parallel workers, each an env collecting rollouts (Table II)"""
    n_steps: int = 100
    """rollout length per worker (Table II): 4 × 100 = 400 steps per update"""
    batch_size: int = 32
    """minibatch (Table II); 400 is not a multiple, so each epoch ends with one of 16"""
    clip_range: float = 0.2
    """PPO's clipping parameter ±ε (Table II)"""
    n_epochs: int = 10
    """epochs per update (SB3's default; Table II does not say)"""
    gae_lambda: float = 0.95
    """GAE λ (SB3's default; Table II does not say)"""
    net_arch: tuple[int, ...] = (64, 64)
    """hidden layers of the separate tanh policy and value MLPs (SB3's default)"""
    log_std_init: float = 0.0
    """initial log standard deviation of the Gaussian policy (SB3's default: std 1, the whole
    action box)"""
    use_sde: bool = False
    """generalised state-dependent exploration (SB3's ``use_sde``): the action noise is a
    linear function of the policy's last hidden layer, its weights drawn again every
    ``sde_sample_freq`` steps, instead of white noise at every 5-ms step"""
    sde_sample_freq: int = 0
    """with ``use_sde``: steps between draws of the noise weights (0: once per rollout)"""
    normalize_observations: bool = False
    """the policy sees running-standardised observations (SB3's ``VecNormalize`` of the
    observations only; the STL arms still read the raw signals)"""
    normalize_rewards: bool = False
    """every arm's rewards divided by the running standard deviation of their discounted
    return, per sub-environment (:class:`~stlreward.shaping.normalize.ReturnStdRewards`, the
    rule of Gymnasium's ``NormalizeReward``): reward (6) and robustness values on one scale"""
    reward_norm_memory: int | None = None
    """None: that standard deviation weighs every step since the start alike (Gymnasium's
    rule); n: it forgets, weighing about the last n steps of each sub-environment, so that the
    first episodes' crashes stop setting the scale once the policy flies"""
    policy_inputs: Literal["all", "relative", "heading"] = "all"
    """``"all"``: the policy sees the whole observation; ``"relative"``: not the absolute
    position nor the goal (observation values 0–2 and 12–14), only the goal relative to the
    position (needs ``env.extended_observation``), so that where it holds still cannot depend
    on where in the room the goal is; ``"heading"``: nor the world-frame velocity (values
    6–8), which it reads in the heading frame instead (needs ``env.heading_frame``), so that
    what it does about an offset cannot depend on its yaw either; the value network still
    sees everything"""
    error_integral_scale: Literal["running", "clip"] = "running"
    """how ``normalize_observations`` scales ``env.error_integral``'s three values:
    ``"running"``, by their running statistics like every other feature; ``"clip"``, divided by
    their clip (``env.error_integral`` · 1 s) into ± 1. The integral is 0 wherever the quadrotor
    is farther from its goal than its radius, most training steps, so its running std ends near
    1 mm s and a policy that first dwells near a goal sees those inputs jump to the clip
    (candidate v9 in docs/results/quadrotor-history.md)"""
    implementation: Literal["vectorized", "sb3"] = "vectorized"
    """``"vectorized"``: every seed of an arm in one batch (:mod:`stlreward.learners.ppo`);
    ``"sb3"``: one Stable-Baselines3 ``PPO`` per run (the same algorithm, slower)"""
    env_seeding: EnvSeeding = "independent"
    """how a run's sub-envs are seeded from its seed
    (:func:`~stlreward.learners.batched.sub_env_seeds`): ``"independent"`` streams of their
    own per run; ``"offset"``, SB3's ``make_vec_env`` (sub-env j gets seed + j), which runs of
    nearby seeds share (the scheme of the results published before independent streams)"""

    def __post_init__(self) -> None:
        if self.implementation not in ("vectorized", "sb3"):
            raise ConfigError(
                f"learner.implementation must be 'vectorized' or 'sb3', received "
                f"{self.implementation!r}"
            )
        if self.policy_inputs != "all" and self.implementation == "sb3":
            raise ConfigError(
                f"learner.policy_inputs = {self.policy_inputs!r} needs the vectorized learner"
            )
        if self.reward_norm_memory is not None and not self.normalize_rewards:
            raise ConfigError("learner.reward_norm_memory needs learner.normalize_rewards = true")
        if self.implementation == "sb3" and (self.normalize_observations or self.normalize_rewards):
            raise ConfigError(
                "learner.normalize_observations and normalize_rewards are implemented by the "
                "vectorized learner only"
            )
        try:  # the learner's own checks (gamma in [0, 1], a positive learning rate, ...)
            self.ppo_settings()
        except LearnerError as error:
            raise ConfigError(f"learner: {error}") from None

    def ppo_settings(self, fixed_scales: tuple[tuple[int, float], ...] = ()) -> PPOSettings:
        """The vectorised learner's settings: the same PPO as the SB3 path's (with the
        observation features that ``fixed_scales`` scales, from the env's layout)."""
        return PPOSettings(
            learning_rate=self.learning_rate,
            learning_rate_end=self.learning_rate_end,
            n_envs=self.n_envs,
            n_steps=self.n_steps,
            batch_size=self.batch_size,
            n_epochs=self.n_epochs,
            gamma=self.gamma,
            gae_lambda=self.gae_lambda,
            clip_range=self.clip_range,
            ent_coef=self.ent_coef,
            vf_coef=self.vf_coef,
            max_grad_norm=self.max_grad_norm,
            normalize_observations=self.normalize_observations,
            log_std_init=self.log_std_init,
            use_sde=self.use_sde,
            sde_sample_freq=self.sde_sample_freq,
            pi_arch=self.net_arch,
            vf_arch=self.net_arch,
            policy_ignores=POLICY_HIDES[self.policy_inputs],
            fixed_scales=fixed_scales,
            env_seeding=self.env_seeding,
        )


@dataclass(frozen=True)
class ShapingConfig:
    """The STL arms' rewards."""

    spec: str = SPEC
    """spec (7) of the paper"""
    semantics: str = "classical"
    """the paper monitors spec (7) with the classical quantitative semantics"""
    partial_length: int = 100
    """τ_p, steps per partial signal (Table II); dividing n_steps keeps every slice full"""
    past_window: int = 100
    """w of the past_window baseline"""
    terminal_reward: float = -1210.0
    """reward of a terminating step for bhnr and past_window (never used unless
    env.terminate_on_collision): −60.5 / (1 − γ), the worst rate margin's discounted return"""
    scales: dict[str, float] = field(default_factory=dict)
    """signal name to a positive scale for the ``bhnr_scaled`` arm: each predicate of the spec
    is divided by its signals' scale (e.g. ``{pos = 0.05, omega = 0.0873}``: metres of the
    goal radius, rad/s of the 5°/s bound), so conjuncts in different units weigh alike"""


@dataclass(frozen=True)
class EnvConfig:
    """The environment, the same for every arm."""

    terminate_on_collision: bool = False
    """end an episode on ground contact; off, so crashing is never a way out of bad rewards"""
    action_scale: float | None = None
    """None: actions span the rotor speed range (Table II's literal reading); s: rotor speed
    ω_hover (1 + s a), a band around hover"""
    max_distance: float | None = None
    """end an episode farther than this from the goal [m] (None: never)"""
    max_speed: float | None = None
    """end an episode faster than this [m/s] (None: never)"""
    extended_observation: bool = False
    """append the goal relative to the position and the rotor speeds to the 16 values"""
    near_goal_error: float | None = None
    """a radius r [m]: append (goal − position) / r, each axis clipped to [-1, 1]: the last r
    of the approach over the whole input range of the policy (None: not)"""
    error_integral: float | None = None
    """a radius r [m]: append ∫ (goal − position) dt over the steps within r of the goal,
    each axis clipped to ± r · 1 s (None: not)"""
    heading_frame: bool = False
    """the appended goal-relative values (goal − position, the near-goal error, the error
    integral) in the heading frame (the world frame turned about z by the yaw), and the
    velocity in that frame appended after the rotor speeds; the paper's 16 stay as they are"""
    curriculum_steps: int = 0
    """goal curriculum for training (never for evaluation): over the first this many env steps
    per run, each new episode's goal lies at a fraction of its drawn offset from the start that
    grows linearly from curriculum_start to 1 (0: no curriculum)"""
    curriculum_start: float = 0.1
    """the curriculum's first fraction, in (0, 1]"""
    near_goal_share: float = 0.0
    """the share of training episodes (never evaluation ones) whose goal lies at
    ``near_goal_scale`` of its drawn offset from the start: episodes that begin beside their
    goal, where a policy learns to hold it, throughout training"""
    near_goal_scale: float = 0.05
    """the near-goal episodes' fraction of the offset, in (0, 1] (0.05: within 9 cm)"""

    def __post_init__(self) -> None:
        if not (0 <= self.near_goal_share <= 1 and 0 < self.near_goal_scale <= 1):
            raise ConfigError(
                "env.near_goal_share must be in [0, 1] and env.near_goal_scale in (0, 1], "
                f"received {self.near_goal_share} and {self.near_goal_scale}"
            )
        if self.heading_frame and not self.extended_observation:
            raise ConfigError("env.heading_frame needs env.extended_observation = true")
        if self.curriculum_steps < 0 or not 0 < self.curriculum_start <= 1:
            raise ConfigError(
                "env.curriculum_steps must be >= 0 and env.curriculum_start in (0, 1], "
                f"received {self.curriculum_steps} and {self.curriculum_start}"
            )

    def goal_scale(self, step: int) -> float:
        """The curriculum's fraction after ``step`` env steps of a run (1 without one).

        Example:
            >>> EnvConfig(curriculum_steps=1000, curriculum_start=0.25).goal_scale(500)
            0.625
        """
        if step >= self.curriculum_steps:
            return 1.0
        start = self.curriculum_start
        return start + (1.0 - start) * step / self.curriculum_steps

    def task(self, gamma: float) -> TaskOptions:
        """The env's task options. With both bounds set, a terminating step's reward (6) is the
        worst reward (6) inside them discounted over all later steps, so that for the vanilla
        arm no episode end is ever better than staying."""
        bounded = self.max_distance is not None and self.max_speed is not None
        terminal = (
            worst_step_reward(self.max_distance, self.max_speed) / (1.0 - gamma)  # type: ignore[arg-type]
            if bounded
            else None
        )
        return TaskOptions(
            action_scale=self.action_scale,
            max_distance=self.max_distance,
            max_speed=self.max_speed,
            terminal_reward=terminal,
            extended_observation=self.extended_observation,
            near_goal_error=self.near_goal_error,
            error_integral=self.error_integral,
            heading_frame=self.heading_frame,
        )


@dataclass(frozen=True)
class EvaluationConfig(EvaluationSchedule):
    """Deterministic evaluation on fixed, held-out goals (the same starts and goals for all)."""

    every: int = 50_000
    """env steps between evaluations during training (0: only at the end)"""
    trajectories: int = 3
    """episodes of the final evaluation whose paths are kept for the 3-D figure"""
    solved_success: float = 0.9
    """an evaluation with at least this success rate counts as solving"""
    select_over: float = 0.0
    """0: a run's result is its last policy's. A share s in (0, 1): over the last s of the
    run's steps, each evaluation also flies the validation episodes, and the run's result
    (its metrics and ``policy.pt``) is the policy that did best on them (hold, then success,
    then final distance; a later policy wins a tie), flown on the held-out episodes. Model
    selection on episodes the result never sees; the last policy's held-out metrics stay in
    ``result.json`` as ``last_*``, and the learning curves are the policies as trained"""
    validation_episodes: int = 40
    """episodes per validation (``select_over``)"""
    validation_seed: int = 2_000_000
    """first validation episode's seed: apart from the training seeds and the held-out ones"""

    def validation(self) -> EvaluationConfig:
        """The validation episodes, as an evaluation of their own."""
        return replace(
            self, episodes=self.validation_episodes, seed=self.validation_seed, trajectories=0
        )

    def selects_at(self, step: int, steps: int) -> bool:
        """Whether the evaluation at env step ``step`` of a run of ``steps`` also validates."""
        return self.select_over > 0 and step >= (1.0 - self.select_over) * steps


@dataclass(frozen=True)
class QuadrotorConfig:
    """The whole experiment: arms × seeds, each a run of ``steps`` env steps (all workers)."""

    arms: tuple[str, ...] = ("vanilla", "bhnr")
    """the paper's two arms; add "tltl", "past_window" for the baselines"""
    seeds: int = 10
    first_seed: int = 0
    """seeds are first_seed … first_seed + seeds − 1 (other seeds rerun a study elsewhere)"""
    steps: int = 1_000_000
    """env steps per run, summed over the n_envs workers (rounded up to whole rollouts)"""
    workers: int = 2
    """parallel runs (processes with one torch thread each)"""
    learner: LearnerConfig = field(default_factory=LearnerConfig)
    shaping: ShapingConfig = field(default_factory=ShapingConfig)
    env: EnvConfig = field(default_factory=EnvConfig)
    evaluation: EvaluationConfig = field(default_factory=EvaluationConfig)

    def ppo_settings(self) -> PPOSettings:
        """The vectorised learner's settings for this env: ``learner.ppo_settings`` with the
        observation features that :meth:`fixed_scales` names."""
        return self.learner.ppo_settings(self.fixed_scales())

    def fixed_scales(self) -> tuple[tuple[int, float], ...]:
        """``(index, scale)`` of the observation features scaled by a constant, not by running
        statistics: the error integral's three (appended last) under
        ``learner.error_integral_scale = "clip"``."""
        radius = self.env.error_integral
        if self.learner.error_integral_scale != "clip" or radius is None:
            return ()
        last = self.env.task(self.learner.gamma).obs_dim
        return tuple((index, float(radius)) for index in range(last - 3, last))

    def __post_init__(self) -> None:
        arms.check_runs(self, DT, SIGNALS)
        inputs = self.learner.policy_inputs
        if inputs != "all" and not self.env.extended_observation:
            raise ConfigError(
                f"learner.policy_inputs = {inputs!r} needs env.extended_observation = true: "
                "without it the policy would not see the goal at all"
            )
        if inputs == "heading" and not self.env.heading_frame:
            raise ConfigError(
                "learner.policy_inputs = 'heading' needs env.heading_frame = true: without it "
                "the policy would not see its velocity at all"
            )
        if self.learner.error_integral_scale == "clip" and not (
            self.env.error_integral is not None and self.learner.normalize_observations
        ):
            raise ConfigError(
                "learner.error_integral_scale = 'clip' needs env.error_integral and "
                "learner.normalize_observations = true"
            )
        if self.env.curriculum_steps and self.learner.implementation == "sb3":
            raise ConfigError("env.curriculum_steps is implemented by the vectorized learner only")
        evaluation = self.evaluation
        if not 0 <= evaluation.trajectories <= evaluation.episodes:
            raise ConfigError(
                f"evaluation.trajectories must be in 0 … episodes ({evaluation.episodes}), "
                f"received {evaluation.trajectories}"
            )
        self._check_selection()

    def _check_selection(self) -> None:
        evaluation = self.evaluation
        if not 0 <= evaluation.select_over < 1:
            raise ConfigError(
                f"evaluation.select_over must be in [0, 1), received {evaluation.select_over}"
            )
        if evaluation.select_over == 0:
            return
        if self.learner.implementation == "sb3":
            raise ConfigError(
                "evaluation.select_over is implemented by the vectorized learner only"
            )
        if evaluation.every <= 0:
            raise ConfigError(
                "evaluation.select_over needs evaluation.every > 0: without evaluations during "
                "training there is only the last policy to select"
            )
        if evaluation.validation_episodes < 1:
            raise ConfigError(
                "evaluation.validation_episodes must be >= 1, received "
                f"{evaluation.validation_episodes}"
            )
        held_out = range(evaluation.seed, evaluation.seed + evaluation.episodes)
        validation = range(
            evaluation.validation_seed, evaluation.validation_seed + evaluation.validation_episodes
        )
        if validation.start < held_out.stop and held_out.start < validation.stop:
            raise ConfigError(
                f"the validation episodes (seeds {validation.start} … {validation.stop - 1}) "
                f"overlap the held-out ones ({held_out.start} … {held_out.stop - 1}): a policy "
                "chosen on them would be scored on the episodes it was chosen by"
            )


LEARNING_DESIGN: dict[str, Any] = {
    "env": {
        "terminate_on_collision": True,
        "action_scale": 0.15,
        "max_distance": 2.5,
        "max_speed": 5.0,
        "extended_observation": True,
        # (goal - position) / 0.1 m clipped to +-1: the last 10 cm of the approach over the
        # policy's whole input range, for the position gain that holding within 5 cm needs
        "near_goal_error": 0.1,
        # the integral of (goal - position) within 0.1 m of the goal, clipped to +-0.1 m s: a
        # PID's integral term, so the policy can tell a steady offset from a passing one
        "error_integral": 0.1,
        # those three, and the velocity, also in the heading frame (turned about z by the yaw):
        # the dynamics do not depend on the heading, so the commands that hold an offset do not
        # either; read in the world frame, the policies held fewer goals the more their yaw had
        # drifted (design v15; the world-frame velocity stays visible to the policy)
        "heading_frame": True,
    },
    "learner": {
        "gamma": 0.995,
        "learning_rate": 1e-3,
        # linearly to 0 over the run, so the last updates do not move a policy off its goals
        "learning_rate_end": 0.0,
        "ent_coef": 0.0,
        "n_envs": 128,
        "n_steps": 128,
        "batch_size": 4096,
        "n_epochs": 10,
        # gamma * lambda = 0.993 weights the advantage's rewards over ~140 steps (0.7 s); at
        # 200 Hz the default 0.95 looks 0.1 s ahead and leaves the position term to the critic
        # (lambda 1 looked better on 2 seeds and was worse on 10: docs/results/quadrotor-history.md)
        "gae_lambda": 0.998,
        "log_std_init": -1.0,
        "normalize_observations": True,
        "normalize_rewards": True,
        # a return std over about the last 2 000 steps of each sub-env: the first episodes'
        # crash values (terminal -12 100) no longer shrink a flying policy's rewards to nothing
        "reward_norm_memory": 2000,
        # the policy does not read the absolute position and goal, only their difference, so
        # where it comes to rest cannot depend on where the goal is (the critic reads all)
        "policy_inputs": "relative",
        # the integral divided by its clip into +-1: standardised by its running std (about
        # 1 mm s, as it is 0 on most steps) it hit the +-10 clip the moment a policy dwelt
        # near its goal, and no policy learnt to hold (candidate v9)
        "error_integral_scale": "clip",
    },
    # -60.5 / (1 - 0.995): the worst rate margin's discounted return at the design's gamma
    "shaping": {
        "terminal_reward": -12100.0,
        # bhnr_scaled: metres over the goal radius, rad/s over the 5 deg/s bound
        "scales": {"pos": 0.05, "omega": 0.0873},
    },
}
"""The learning design (docs/envs/quadrotor.md, "Learning design"): the sections it changes
from the paper's literal Table II reading, which stays the default."""


def learning_design() -> QuadrotorConfig:
    """The defaults with :data:`LEARNING_DESIGN` applied (every arm the same).

    Example:
        >>> round(learning_design().env.task(0.99).terminal_reward, 3)
        -3.158
    """
    return from_mapping(QuadrotorConfig, LEARNING_DESIGN, where="LEARNING_DESIGN")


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
    recorder and statistics) and the logs kept in memory. Pickled as the batch's checkpoint."""

    trainer: PPOTrainer
    eval_rows: list[list[dict[str, float]]]  # eval.csv per run
    rollout_rows: list[list[dict[str, float]]]  # rollouts.csv per run
    spec_rows: list[list[dict[str, float]]]  # stl.csv per run
    next_eval: int
    eval_seconds: float = 0.0
    seconds: float = 0.0  # wall time before this start (earlier attempts, up to the checkpoint)
    validation_rows: list[list[dict[str, float]]] = field(default_factory=list)  # per run
    kept: list[_Kept | None] = field(default_factory=list)  # per run, with select_over


def _start_training(specs: Sequence[RunSpec], config: QuadrotorConfig) -> _Training:
    learner, seeds = config.learner, [s.seed for s in specs]
    total = len(seeds) * learner.n_envs
    shaper = arms.make_shaper(specs[0].arm, config.shaping, DT)
    env = training_env(total, config.env, learner.gamma)
    trainer = PPOTrainer(
        env,
        seeds,
        shaper,
        config.ppo_settings(),
        SIGNALS,
        config.shaping.partial_length,
        normalize=(
            ReturnStdRewards(total, learner.gamma, memory=learner.reward_norm_memory)
            if learner.normalize_rewards
            else arms.make_normalizer(specs[0].arm, total, learner.gamma)
        ),
        statistics=arms.make_statistics(shaper, SPEC, DT),
        total_timesteps=config.steps,
    )
    return _Training(
        trainer,
        eval_rows=[[] for _ in specs],
        rollout_rows=[[] for _ in specs],
        spec_rows=[[] for _ in specs],
        next_eval=config.evaluation.every,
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
    learner, evaluation = config.learner, config.evaluation
    checkpoint = BatchCheckpoint(contexts, CHECKPOINT_EVERY_S)
    resumed: _Training | None = checkpoint.load()
    run = resumed if resumed is not None else _start_training(specs, config)
    trainer, rows, rollout_rows = run.trainer, run.eval_rows, run.rollout_rows
    env = trainer.env
    assert isinstance(env, QuadrotorVectorEnv)
    statistics = trainer.recorder.statistics
    assert statistics is not None
    logs = [EpisodeLog(context.dir / "episodes.csv") for context in contexts]
    # the same folder layout as SB3's tensorboard_log (tb/run_1); a resumed batch hides the
    # events its first attempt wrote after the checkpoint
    purge = trainer.num_timesteps if resumed is not None else None
    boards = [
        SummaryWriter(str(context.dir / "tb" / "run_1"), purge_step=purge) for context in contexts
    ]
    spec_log = SpecLog(statistics, [c.dir for c in contexts], learner.n_envs, boards)
    spec_log.rows = run.spec_rows

    def evaluate_all(step: int) -> tuple[list[Episodes], list[dict[str, NDArray[np.float64]]]]:
        started = time.perf_counter()
        episodes = _agents_rollout(trainer, evaluation, config)
        metrics = [episode_metrics(agent_episodes) for agent_episodes in episodes]
        run.eval_seconds += time.perf_counter() - started
        for k, agent_metrics in enumerate(metrics):
            rows[k].append({"step": float(step), **summary(agent_metrics)})
            for key, value in rows[k][-1].items():
                boards[k].add_scalar(f"eval/{key}", value, step)
        return episodes, metrics

    def validate_all(step: int) -> None:
        started = time.perf_counter()
        _validate(run, contexts, config, step)
        run.eval_seconds += time.perf_counter() - started

    def on_step(step: int, trainer: PPOTrainer) -> None:
        if evaluation.every and step >= run.next_eval:
            run.next_eval = (step // evaluation.every + 1) * evaluation.every
            if step < config.steps:
                evaluate_all(step)
                validate_all(step)
                for k, context in enumerate(contexts):
                    write_rows(context.dir / "eval.csv", rows[k])  # readable while running

    start, logged = time.perf_counter(), 0
    try:
        while trainer.num_timesteps < config.steps:
            if checkpoint.due():
                run.seconds += time.perf_counter() - start
                start = time.perf_counter()
                checkpoint.save(run)
            rollout = trainer.collect_rollout(on_step)
            assert rollout is not None  # on_step never stops training
            trainer.update(rollout)
            # every episode so far (a resumed batch's file starts empty, so it gets them all)
            for episode in trainer.episodes[logged:]:
                logs[episode.agent].write(episode.step, episode.length, episode.env_return)
            logged = len(trainer.episodes)
            spec_log.record(trainer.num_timesteps)  # one window per rollout
            env.goal_scale = config.env.goal_scale(trainer.num_timesteps)  # the next episodes'
            record = trainer.rollouts[-1]
            for k, context in enumerate(contexts):
                rollout_rows[k].append(
                    {
                        "step": record.step,
                        "reward": float(record.reward[k]),
                        "env_reward": float(record.env_reward[k]),
                    }
                )
                boards[k].add_scalar("rollout/reward", float(record.reward[k]), record.step)
                write_rows(context.dir / "rollouts.csv", rollout_rows[k])
                context.progress(trainer.num_timesteps, config.steps)
    finally:
        for log, board in zip(logs, boards, strict=True):
            log.close()
            board.close()
    training_seconds = run.seconds + time.perf_counter() - start - run.eval_seconds

    episodes, finals = evaluate_all(trainer.num_timesteps)
    validate_all(trainer.num_timesteps)
    results = []
    for k, context in enumerate(contexts):
        write_rows(context.dir / "eval.csv", rows[k])
        agent, extra = _chosen(run, k, context.dir, config, episodes, finals)
        _save_trajectories(context.dir / "trajectories.npz", episodes[k], evaluation.trajectories)
        agent.save(context.dir / "policy.pt")
        results.append(
            _result(
                rows[k],
                finals[k],
                evaluation,
                {
                    "train_steps_per_s": trainer.num_timesteps / training_seconds,
                    "reward_per_step": float(np.mean([row["reward"] for row in rollout_rows[k]])),
                    **extra,
                },
            )
        )
    checkpoint.remove()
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
    episodes[k] = rollout(kept.agent, config.evaluation, config.env, config.learner.gamma)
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
        _BatchPolicy(trainer), evaluation, config.env, config.learner.gamma, copies=trainer.agents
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
        training_env(learner.n_envs, config.env, learner.gamma),
        sub_env_seeds(spec.seed, learner.n_envs, learner.env_seeding),
    )
    shaper = arms.make_shaper(spec.arm, config.shaping, DT)
    model = PPO(
        "MlpPolicy",
        envs,
        gamma=learner.gamma,
        learning_rate=(
            learner.learning_rate
            if learner.learning_rate_end is None
            else LinearSchedule(learner.learning_rate, learner.learning_rate_end, 1.0)
        ),
        vf_coef=learner.vf_coef,
        ent_coef=learner.ent_coef,
        max_grad_norm=learner.max_grad_norm,
        n_steps=learner.n_steps,
        batch_size=learner.batch_size,
        clip_range=learner.clip_range,
        n_epochs=learner.n_epochs,
        gae_lambda=learner.gae_lambda,
        use_sde=learner.use_sde,
        sde_sample_freq=learner.sde_sample_freq,
        policy_kwargs={"net_arch": list(learner.net_arch), "log_std_init": learner.log_std_init},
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
        lambda m: evaluate(m, evaluation, config.env, learner.gamma),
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

    episodes = rollout(model, evaluation, config.env, learner.gamma)
    final = episode_metrics(episodes)
    progress.add(model.num_timesteps, final)
    write_rows(context.dir / "eval.csv", progress.rows)
    SpecLog.write_records(context.dir, spec_log.records)
    _save_trajectories(context.dir / "trajectories.npz", episodes, evaluation.trajectories)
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


def training_env(num_envs: int, env: EnvConfig, gamma: float) -> QuadrotorVectorEnv:
    """The batched env of training: :func:`_vector_env` with the training distribution of
    goals (the curriculum's first scale, the near-goal episodes); evaluation never has them."""
    vector_env = _vector_env(num_envs, env, gamma)
    vector_env.goal_scale = env.goal_scale(0)
    vector_env.near_goal_share = env.near_goal_share
    vector_env.near_goal_scale = env.near_goal_scale
    return vector_env


def _vector_env(num_envs: int, env: EnvConfig, gamma: float) -> QuadrotorVectorEnv:
    """The batched env of ``num_envs`` workers with the experiment's task, 5-s episodes."""
    return QuadrotorVectorEnv(
        num_envs,
        max_episode_steps=DEFAULT_MAX_EPISODE_STEPS,
        terminate_on_collision=env.terminate_on_collision,
        autoreset_mode=AutoresetMode.SAME_STEP,
        task=env.task(gamma),
    )


# ----------------------------------------------------------------------------------------------
# Evaluation


class Episodes(NamedTuple):
    """Evaluation episodes, padded to the longest.

    Attributes:
        states: observations, shape ``(episodes, T + 1, 16)``: the reset observation, then the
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
    gamma: float = LearnerConfig.gamma,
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
    envs = _vector_env(total, env, gamma)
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
    distance = np.linalg.norm(states[:, 0:3] - states[:, 12:15], axis=1)
    reached = distance[: round(GOAL_TIME / DT)] <= GOAL_RADIUS
    signals = {"pos": states[:, 0:3], "goal": states[:, 12:15], "omega": states[:, 9:12]}
    rho = robustness(SPEC, signals, "classical", DT)[0]
    hold_steps = round(HOLD_TIME / DT)
    full = len(distance) == DEFAULT_MAX_EPISODE_STEPS
    return {
        "hold": float(full and bool((distance[-hold_steps:] <= GOAL_RADIUS).all())),
        "success": float(reached.any()),
        # sample k is the state after k + 1 control periods
        "time_to_goal": float((np.argmax(reached) + 1) * DT) if reached.any() else math.nan,
        "final_distance": float(distance[-1]),
        "rate_violation": float((np.linalg.norm(states[:, 9:12], axis=1) > MAX_RATE).mean()),
        "crash": float(states[:, 15].any()),
        # how long it flew before a crash or leaving the region ended it (5 s: the whole episode)
        "flight_time": float(len(distance) * DT),
        "satisfied": float(rho > 0),
        "env_return": float(rewards.sum()),
        **{key: float(robustness(f, signals, "classical", DT)[0]) for key, f in CONJUNCTS.items()},
    }


def evaluate(
    model: Any, evaluation: EvaluationConfig, env: EnvConfig, gamma: float = LearnerConfig.gamma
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
    task = config.env.task(config.learner.gamma)
    episodes = rollout(
        GeometricController(task=task), config.evaluation, config.env, config.learner.gamma
    )
    metrics = episode_metrics(episodes)
    result: dict[str, Any] = {
        key: None if math.isnan(value) else value for key, value in summary(metrics).items()
    }
    if folder is not None:
        folder.mkdir(parents=True, exist_ok=True)
        _save_trajectories(folder / "trajectories.npz", episodes, config.evaluation.trajectories)
        write_json_atomic(
            folder / "metrics.json", {**result, "eval_hold": metrics["hold"].tolist()}
        )
    return result


def _save_trajectories(path: Path, episodes: Episodes, count: int) -> None:
    """The first ``count`` episodes' positions (reset state first) and goals, for the 3-D plot."""
    np.savez_compressed(
        path,
        positions=episodes.states[:count, :, 0:3],
        goals=episodes.states[:count, 0, 12:15],
    )


# ----------------------------------------------------------------------------------------------
# The experiment: runs, then the figures and the table


METRICS = (
    Metric("success", "success (5 cm within 5 s), %", scale=100.0),
    Metric("hold", "hold (5 cm over the last 1 s), %", scale=100.0),
    Metric("final_distance", "final distance, m", "{:.3f}"),
    Metric("time_to_goal", "time to goal, s (successes)", "{:.2f}"),
    Metric("rate_violation", "steps with ‖θ̇‖ > 5°/s, %", scale=100.0),
    Metric("crash", "crashed, %", scale=100.0),
    Metric("satisfied", "spec (7) satisfied, %", scale=100.0),
    Metric("env_return", "eval. return of reward (6)", "{:.2f}"),
    Metric("reward_per_step", "own reward per step (training)", "{:.4f}"),
    Metric("rho_reach", "ρ reach conjunct, m", "{:.3f}"),
    Metric("rho_rate", "ρ rate conjunct, rad/s", "{:.3f}"),
    Metric("steps_to_solve", "steps to solve", "{:.0f}"),
    Metric("steps_to_hold_50", "steps to 50 % hold", "{:.0f}"),
    Metric("steps_to_hold_90", "steps to 90 % hold", "{:.0f}"),
    Metric("train_steps_per_s", "training env steps/s", "{:.0f}"),
)
LAST_POLICY_METRICS = (
    Metric("selected_step", "env step of the chosen policy", "{:.0f}"),
    Metric("last_success", "last policy: success, %", scale=100.0),
    Metric("last_hold", "last policy: hold, %", scale=100.0),
    Metric("last_final_distance", "last policy: final distance, m", "{:.3f}"),
)
"""With ``evaluation.select_over``: which policy the validation chose, and the last one's
held-out metrics."""
PANELS = (
    ("success", "evaluation success rate (fixed goals)"),
    ("hold", "evaluation hold rate (5 cm over the last 1 s)"),
    ("crash", "evaluation crash rate"),
    ("final_distance", "evaluation final distance to goal [m]"),
)
TRAINING = TrainingCurve(
    "reward",
    "own reward, normalised per arm",
    log="rollouts.csv",
    unit="rollout",
    normalise=True,
)
"""The paper's Fig. 3 reading: each arm's own reward, mapped to [0, 1] over that arm's runs."""


def write_quadrotor_report(root: Path, config: QuadrotorConfig, command: str = "") -> Path:
    """Write the figures and ``report.md`` of the finished runs under ``root``.

    Writes ``quadrotor.png`` (learning curves) and ``quadrotor_trajectories.png`` (final
    evaluation paths of each arm's first seed), and runs the reference controller on the same
    episodes for the table's last row.
    """
    reference = reference_result(config, root / REFERENCE)
    figure, table = write_report(
        root,
        METRICS,
        PANELS,
        config.steps,
        "Quadrotor, PPO: vanilla reward (6) against STL-shaped rewards of spec (7)",
        "quadrotor.png",
        order=ARMS,
        training=TRAINING,
    )
    # The controller's row, formatted like the arms' (one "seed": it is deterministic).
    table += (
        "\n" + results_table({REFERENCE: [(root, {"result": reference})]}, METRICS).split("\n")[2]
    )
    runs = load_runs(root, ARMS)
    paths = plot_trajectories(
        root / "quadrotor_trajectories.png",
        {**runs, REFERENCE: [(root / REFERENCE, {})]},
        "Final evaluation paths (circle: start, star: goal)",
        episodes=config.evaluation.trajectories,
    )
    evaluation = config.evaluation
    selection = ""
    if evaluation.select_over > 0:
        selection = (
            "\n\nEach run's result is the policy that did best on "
            f"{evaluation.validation_episodes} validation episodes (seeds "
            f"{evaluation.validation_seed} …, none of them held out) among the evaluations of "
            f"the last {evaluation.select_over:.0%} of its steps (hold, then success, then "
            "final distance), flown on the held-out goals; the learning curves are the "
            "policies as trained. Which one, and the last policy's held-out metrics:\n\n"
            + results_table(runs, LAST_POLICY_METRICS)
        )
    report = root / "report.md"
    write_text_atomic(
        report,
        "# Quadrotor: PPO, vanilla reward (6) against STL-shaped rewards of spec (7)\n\n"
        + (f"Command: `{command}`\n\n" if command else "")
        + f"Config: `{root / 'config.json'}`. Each cell: mean [95 % CI] over seeds; evaluation "
        f"of the deterministic policy on {evaluation.episodes} fixed held-out goals (seeds "
        f"{evaluation.seed} …). Success: within {GOAL_RADIUS * 100:g} cm of the goal within "
        f"{GOAL_TIME:g} s; time to goal: over the successful episodes only (runs with one / "
        f"all). Steps to solve: the first of {evaluation.solved_consecutive} consecutive "
        f"evaluations with success >= {evaluation.solved_success:.0%}; steps to 50 % / 90 % "
        "hold likewise with hold. Own reward per step: the scale of the reward each arm was "
        f"trained on. Env: {config.env}; terminal reward of the STL arms: "
        f"{config.shaping.terminal_reward:g}. Last row: the {REFERENCE} "
        "(stlreward.envs.controllers.GeometricController) on the same episodes.\n\n"
        + table
        + selection
        + f"\n\n![learning curves]({figure.name})\n\n"
        "First panel: each arm's own training reward (mean per step over each rollout), "
        "mapped to [0, 1] by that arm's minimum and maximum over its runs (the paper's "
        "Remark: the two rewards differ in scale by orders of magnitude); compare shapes, "
        "not levels. The evaluation panels are arm-independent.\n\n"
        f"![trajectories]({paths.name})\n" + spec_section(runs),
    )
    return report


CASE_STUDY = CaseStudy(
    name="quadrotor",
    config_class=QuadrotorConfig,
    train=train,
    report=write_quadrotor_report,
    metrics=METRICS,
    panels=PANELS,
    training=TRAINING,
    reads=arms.reads,
    known_arms=arms.KNOWN_ARMS,
)
"""The case study (the registry's ``"quadrotor"``)."""
