"""``STLReward`` for vector envs: each sub-env's reward replaced by an STL reward known at step
time."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium.vector import VectorEnv, VectorWrapper

from stlreward.logic import Formula
from stlreward.semantics import Algebra
from stlreward.shaping import CausalShaper, SignalMap, SignalSource
from stlreward.wrappers._core import StepRewards
from stlreward.wrappers.vector._autoreset import Autoreset

__all__ = ["STLReward"]


class STLReward(VectorWrapper):
    """The vector version of :class:`stlreward.wrappers.STLReward`, one episode per sub-env.

    Handles the three autoreset modes (the reset step of ``NEXT_STEP`` earns 0 and starts the
    sub-env's next episode; ``SAME_STEP`` reads the state reached from ``info["final_obs"]``;
    ``DISABLED`` follows ``reset(options={"reset_mask": ...})``). The envs' own rewards are in
    ``info["env_reward"]``.

    Args:
        env: the vector environment.
        reward, signal_map, semantics, dt, nonfinite_reward: as for the single-env wrapper.

    Example:
        >>> import gymnasium as gym, numpy as np
        >>> from stlreward.wrappers.vector import STLReward
        >>> envs = STLReward(gym.make_vec("CartPole-v1", num_envs=2),
        ...                  "historically[0:10](abs(theta) < 0.1)", {"theta": 2})
        >>> _ = envs.reset(seed=0)
        >>> envs.step(np.zeros(2, dtype=int))[1].shape
        (2,)
    """

    def __init__(
        self,
        env: VectorEnv[Any, Any, Any],
        reward: CausalShaper | str | Formula,
        signal_map: SignalMap | Mapping[str, SignalSource],
        *,
        semantics: str | Algebra = "classical",
        dt: float = 1.0,
        nonfinite_reward: float = 0.0,
    ) -> None:
        super().__init__(env)
        self.rewards = StepRewards(
            reward, signal_map, env.num_envs, semantics, dt, nonfinite_reward
        )
        self.autoreset = Autoreset(env)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Reset the envs (or those in ``options["reset_mask"]``) and their rewards' episodes."""
        self.autoreset.reset(options, self.rewards)
        return self.env.reset(seed=seed, options=options)

    def step(self, actions: Any) -> tuple[Any, Any, Any, Any, dict[str, Any]]:
        """Step the envs; each reward is the STL reward of the state the action reached."""
        obs, env_rewards, terminated, truncated, info = self.env.step(actions)
        reached, active, _ = self.autoreset.step(obs, terminated, truncated, info)
        rewards = self.rewards.step(
            reached,
            info,
            np.asarray(terminated, dtype=bool) & active,
            np.asarray(truncated, dtype=bool) & active,
            np.asarray(env_rewards, dtype=np.float64),
            active,
        )
        info = {**info, "env_reward": env_rewards}
        return obs, rewards, terminated, truncated, info
