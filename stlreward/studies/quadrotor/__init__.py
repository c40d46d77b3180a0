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
can end early teaches the agent to end it (docs/design.md, "Termination and evaluation"). The env's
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
each conjunct of its spec (``stl.csv``, :class:`~stlreward.experiments.logs.SpecLog`),
TensorBoard scalars (``tb/``), the final evaluation's paths (``trajectories.npz``) and the
trained policy (``policy.pt``, :meth:`stlreward.learners.ppo.PPOAgent.load`; SB3's
``model.zip`` on the SB3 path), and returns the final evaluation's metrics on fixed held-out
goals.

The modules: :mod:`.task` (the spec and the observation's layout), :mod:`.env` (the env and
its options, the ``[env]`` section), :mod:`.config` (the settings and the learning design),
:mod:`.training`, :mod:`.evaluation` (rollouts, metrics, the reference controller) and
:mod:`.report`; :data:`CASE_STUDY` puts them together.
"""

from stlreward.experiments import arms
from stlreward.experiments.registry import CaseStudy
from stlreward.studies.quadrotor.config import (
    LEARNING_DESIGN,
    EvaluationConfig,
    LearnerConfig,
    QuadrotorConfig,
    learning_design,
    paper_shaping,
)
from stlreward.studies.quadrotor.env import EnvConfig
from stlreward.studies.quadrotor.evaluation import (
    episode_metrics,
    evaluate,
    reference_result,
    rollout,
    vector_env,
)
from stlreward.studies.quadrotor.report import METRICS, PANELS, TRAINING, write_quadrotor_report
from stlreward.studies.quadrotor.task import ARMS, ENV_ID, GOAL_RADIUS, HOLD_TIME, SIGNALS, SPEC
from stlreward.studies.quadrotor.training import train

__all__ = [
    "ARMS",
    "CASE_STUDY",
    "ENV_ID",
    "GOAL_RADIUS",
    "HOLD_TIME",
    "EnvConfig",
    "EvaluationConfig",
    "LEARNING_DESIGN",
    "LearnerConfig",
    "QuadrotorConfig",
    "SIGNALS",
    "SPEC",
    "paper_shaping",
    "episode_metrics",
    "evaluate",
    "learning_design",
    "reference_result",
    "rollout",
    "train",
    "vector_env",
    "write_quadrotor_report",
]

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
