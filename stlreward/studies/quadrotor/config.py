"""The quadrotor study's settings (:class:`QuadrotorConfig` and its sections; the ``[env]``
section is the env's options, :class:`~stlreward.studies.quadrotor.env.EnvConfig`), with the
checks across sections, and the learning design (:data:`LEARNING_DESIGN`)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, ClassVar, Literal

from stlreward.envs.quadrotor_v0 import DT
from stlreward.experiments import arms
from stlreward.experiments.arms import Shaping
from stlreward.experiments.config import (
    ConfigError,
    EvaluationSchedule,
    Retired,
    RunAxes,
    embedded,
    from_mapping,
)
from stlreward.learners.batched import LearnerError
from stlreward.learners.ppo import PPOSettings
from stlreward.studies.quadrotor.env import EnvConfig
from stlreward.studies.quadrotor.task import POLICY_HIDES, SIGNALS, SPEC

PPO_KEYS = (
    *("gamma", "learning_rate", "learning_rate_end", "vf_coef", "ent_coef", "max_grad_norm"),
    *("n_envs", "n_steps", "batch_size", "clip_range", "n_epochs", "gae_lambda"),
    *("log_std_init", "normalize_observations", "env_seeding"),
)
"""The PPO settings a config file sets, as ``learner.<name>``; the others stay SB3's."""


def paper_ppo() -> PPOSettings:
    """PPO of Table II (γ 0.95, learning rate 1e-3, entropy coefficient 0.01, 4 workers of 100
    steps each per update, minibatch 32; value coefficient, gradient clip and ±ε are SB3's
    defaults and Table II's); what Table II leaves open is SB3's default."""
    # 4 x 100 = 400 steps per update is not a multiple of 32: each epoch ends with one of 16
    return PPOSettings(
        gamma=0.95, learning_rate=1e-3, ent_coef=0.01, n_envs=4, n_steps=100, batch_size=32
    )


@dataclass(frozen=True)
class LearnerConfig:
    """PPO: the vectorised learner's own settings, and what this study adds around them."""

    ppo: PPOSettings = embedded(paper_ppo, PPO_KEYS)
    """PPO (:data:`PPO_KEYS` are this section's settings); its networks, the inputs its policy
    ignores and the features it scales by a constant come from the settings below"""
    net_arch: tuple[int, ...] = (64, 64)
    """hidden layers of the separate tanh policy and value MLPs (SB3's default)"""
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
    implementation: Literal["vectorized", "sb3"] = "vectorized"
    """``"vectorized"``: every seed of an arm in one batch (:mod:`stlreward.learners.ppo`);
    ``"sb3"``: one Stable-Baselines3 ``PPO`` per run (the same algorithm, slower)"""
    RETIRED: ClassVar[dict[str, Retired]] = {
        "use_sde": Retired(False, "turned on gSDE, state-dependent exploration"),
        "sde_sample_freq": Retired(0, "set how often gSDE drew its noise weights"),
        "error_integral_scale": Retired(
            "clip",
            "standardised env.error_integral's values by their running statistics at "
            "'running'; 0 on most steps, their std ended near 1 mm s and they reached the "
            "policy at the +-10 clip once it dwelt near a goal. They are divided by their clip "
            "now, as at 'clip'",
        ),
    }
    """Deleted settings, at the values the published resolved configs hold them: gSDE's,
    switched off, and the error integral's scale, at the one rule that is left."""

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
        if self.implementation == "sb3" and (
            self.ppo.normalize_observations or self.normalize_rewards
        ):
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
        return replace(
            self.ppo,
            pi_arch=self.net_arch,
            vf_arch=self.net_arch,
            policy_ignores=POLICY_HIDES[self.policy_inputs],
            fixed_scales=fixed_scales,
        )


def paper_shaping() -> Shaping:
    """The paper's shaping of the quadrotor: spec (7) under the classical quantitative
    semantics, τ_p = w = 100 steps (Table II; dividing n_steps keeps every slice full), and a
    terminating step (only with env.terminate_on_collision) worth −60.5 / (1 − γ), the worst
    rate margin's discounted return."""
    return Shaping(
        spec=SPEC,
        semantics="classical",
        partial_length=100,
        past_window=100,
        terminal_reward=-1210.0,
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
class QuadrotorConfig(RunAxes):
    """The whole experiment: arms × seeds, each a run of ``steps`` env steps (all workers)."""

    arms: tuple[str, ...] = ("vanilla", "bhnr")
    """the paper's two arms; add "tltl", "past_window" for the baselines"""
    steps: int = 1_000_000
    """env steps per run, summed over the n_envs workers (rounded up to whole rollouts)"""
    learner: LearnerConfig = field(default_factory=LearnerConfig)
    shaping: Shaping = field(default_factory=paper_shaping)
    env: EnvConfig = field(default_factory=EnvConfig)
    evaluation: EvaluationConfig = field(default_factory=EvaluationConfig)

    def ppo_settings(self) -> PPOSettings:
        """The vectorised learner's settings for this env: ``learner.ppo_settings`` with the
        observation features that :meth:`fixed_scales` names."""
        return self.learner.ppo_settings(self.fixed_scales())

    def fixed_scales(self) -> tuple[tuple[int, float], ...]:
        """``(index, scale)`` of the observation features that ``learner.normalize_observations``
        divides by a constant, not by running statistics: the error integral's three, by their
        clip (``env.error_integral`` · 1 s) into ± 1. The integral is 0 wherever the quadrotor
        is farther from its goal than its radius, most training steps, so its running std
        would end near 1 mm s, and a policy that first dwells near a goal would see those
        inputs jump to the ± 10 clip and leave (design v9 in
        ``docs/results/quadrotor-history.md``: no policy learnt to hold)."""
        radius = self.env.error_integral
        if radius is None or not self.learner.ppo.normalize_observations:
            return ()
        columns = self.env.observation_layout()["error_integral"]
        return tuple((index, float(radius)) for index in range(columns.start, columns.stop))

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
        >>> learning_design().env.observation_layout()["error_integral"]
        slice(29, 32, None)
    """
    return from_mapping(QuadrotorConfig, LEARNING_DESIGN, where="LEARNING_DESIGN")
