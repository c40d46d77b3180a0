"""The task: spec (7), its signals' place in the observation, and the thresholds of its metrics."""

from __future__ import annotations

import math

from stlreward.envs import QUADROTOR_ID
from stlreward.envs.quadrotor_v0 import OBSERVATION_LAYOUT
from stlreward.experiments import arms

ENV_ID = QUADROTOR_ID
SPEC = "G(F[0,5](norm(pos - goal) <= 0.05) & norm(omega) <= 5 deg/s)"
SIGNALS = {
    "pos": OBSERVATION_LAYOUT["position"],
    "goal": OBSERVATION_LAYOUT["goal"],
    "omega": OBSERVATION_LAYOUT["body_rate"],
}
"""Spec (7)'s signals in the observation: position, goal, body rates (vector signals)."""


def _columns(*names: str) -> tuple[int, ...]:
    return tuple(i for name in names for i in range(*OBSERVATION_LAYOUT[name].indices(10**6)))


ABSOLUTE_COLUMNS = _columns("position", "goal")
"""The observation's absolute coordinates, the position and the goal, which
``learner.policy_inputs = "relative"`` hides from the policy (the dynamics depend on neither,
only on the goal relative to the position; the ground aside)."""
VELOCITY_COLUMNS = _columns("velocity")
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
