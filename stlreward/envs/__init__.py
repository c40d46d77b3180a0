"""Environments for the paper's case studies; importing this module registers them with Gymnasium.

* ``stlreward/Quadrotor-v0``: quadrotor position control (Sec. V-B), a Crazyflie 2.x flown by
  its four rotor speeds at 200 Hz. ``gymnasium.make("stlreward/Quadrotor-v0")`` gives
  :class:`QuadrotorEnv` under a 1000-step ``TimeLimit``; ``gymnasium.make_vec(
  "stlreward/Quadrotor-v0", num_envs=N, vectorization_mode="vector_entry_point")`` gives the
  batched :class:`QuadrotorVectorEnv` with the same time limit.

Gymnasium is an optional dependency (the ``rl`` extra); ``import stlreward`` does not import this
module.

Example:
    >>> import gymnasium
    >>> import stlreward.envs
    >>> env = gymnasium.make("stlreward/Quadrotor-v0")
    >>> env.spec.max_episode_steps
    1000
"""

from __future__ import annotations

from stlreward.errors import DependencyNotInstalled

try:
    import gymnasium
except ImportError as e:
    raise DependencyNotInstalled(
        "stlreward.envs needs Gymnasium: install it with `pip install stlreward[rl]`"
    ) from e

from stlreward.envs._dynamics import CRAZYFLIE_2, QuadrotorParams
from stlreward.envs.quadrotor_v0 import (
    DEFAULT_MAX_EPISODE_STEPS,
    QuadrotorEnv,
    QuadrotorVectorEnv,
)

__all__ = ["QUADROTOR_ID", "QuadrotorEnv", "QuadrotorVectorEnv", "QuadrotorParams", "CRAZYFLIE_2"]

QUADROTOR_ID = "stlreward/Quadrotor-v0"

# A re-import (importlib.reload) must not re-register: Gymnasium would warn about overriding.
if QUADROTOR_ID not in gymnasium.registry:
    gymnasium.register(
        id=QUADROTOR_ID,
        entry_point="stlreward.envs.quadrotor_v0:QuadrotorEnv",
        vector_entry_point="stlreward.envs.quadrotor_v0:QuadrotorVectorEnv",
        max_episode_steps=DEFAULT_MAX_EPISODE_STEPS,
    )
