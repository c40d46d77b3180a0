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
``STL_WINDOW`` steps (``stl.csv``, :class:`~stlreward.experiments.logs.SpecLog`) and
TensorBoard scalars (``tb/``), and returns the final evaluation's metrics on held-out episodes:
length, satisfaction of spec (5) under classical semantics, the cart's drift, and the time
share inside |θ| < 2° and |x| < 0.5.

The modules: :mod:`.config` (the spec and the settings), :mod:`.training`, :mod:`.evaluation`
and :mod:`.report`; :data:`CASE_STUDY` puts them together.
"""

from stlreward.experiments import arms
from stlreward.experiments.registry import CaseStudy
from stlreward.studies.cartpole.config import (
    ARMS,
    DT,
    ENV_ID,
    SPEC,
    CartPoleConfig,
    EvaluationConfig,
    LearnerConfig,
    paper_shaping,
)
from stlreward.studies.cartpole.evaluation import VanillaReward, evaluate, evaluate_agents, make_env
from stlreward.studies.cartpole.report import METRICS, PANELS, write_cartpole_report
from stlreward.studies.cartpole.training import train, train_sb3, train_vectorized

__all__ = [
    "ARMS",
    "CASE_STUDY",
    "DT",
    "ENV_ID",
    "SPEC",
    "CartPoleConfig",
    "EvaluationConfig",
    "LearnerConfig",
    "paper_shaping",
    "VanillaReward",
    "evaluate",
    "evaluate_agents",
    "make_env",
    "train",
    "train_sb3",
    "train_vectorized",
    "write_cartpole_report",
]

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
