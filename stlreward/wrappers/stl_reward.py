"""``STLReward``: an env's reward replaced by an STL reward known at step time."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np

from stlreward.logic import Formula
from stlreward.semantics import Algebra
from stlreward.shaping import CausalShaper, SignalMap, SignalSource
from stlreward.wrappers._core import StepRewards

__all__ = ["STLReward"]


class STLReward(gym.Wrapper[Any, Any, Any, Any], gym.utils.RecordConstructorArgs):
    """Replace the env's reward by an STL reward that is known when each step arrives.

    The signals are read from the state each action reached (the observation :meth:`step`
    returns, and ``info``, through ``signal_map``). The reward is one of:

    * a past-time spec (text or Formula: historically, once, since, prev …): its robustness at
      the step, from an :class:`~stlreward.monitor.Monitor` (cost per step independent of the
      intervals' widths);
    * :class:`~stlreward.shaping.PastWindowRobustness`: the robustness of the last w steps;
    * :class:`~stlreward.shaping.EpisodeRobustness` (TLTL): 0, and the episode's robustness at
      its last step;
    * :class:`~stlreward.shaping.EnvReward` or any other causal shaper.

    BHNR's reward of a step depends on the samples after it, so it cannot be given here (see
    docs/monitor.md for the two ways that can). The env's own reward is in
    ``info["env_reward"]``.

    Args:
        env: the environment.
        reward: the spec or shaper above.
        signal_map: signal names to observation indices, slices or functions
            (:class:`~stlreward.shaping.SignalMap`).
        semantics: the spec's semantics (a shaper has its own).
        dt: the spec's sampling period.
        nonfinite_reward: substituted where a spec's robustness is ±∞ (e.g. ``once[2:5]`` at
            the first steps).

    Raises:
        ShapingError: BHNR, a spec reading samples after t, or another kind of reward.

    Example:
        >>> import gymnasium as gym
        >>> from stlreward.wrappers import STLReward
        >>> env = STLReward(gym.make("CartPole-v1"), "historically[0:10](abs(theta) < 0.1)",
        ...                 {"theta": 2})
        >>> _ = env.reset(seed=0)
        >>> _, reward, *_ = env.step(0)
        >>> round(reward, 4)
        0.0531
    """

    def __init__(
        self,
        env: gym.Env[Any, Any],
        reward: CausalShaper | str | Formula,
        signal_map: SignalMap | Mapping[str, SignalSource],
        *,
        semantics: str | Algebra = "classical",
        dt: float = 1.0,
        nonfinite_reward: float = 0.0,
    ) -> None:
        gym.utils.RecordConstructorArgs.__init__(
            self,
            reward=reward,
            signal_map=signal_map,
            semantics=semantics,
            dt=dt,
            nonfinite_reward=nonfinite_reward,
        )
        gym.Wrapper.__init__(self, env)
        self.rewards = StepRewards(reward, signal_map, 1, semantics, dt, nonfinite_reward)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Reset the env and start a new episode of the reward."""
        self.rewards.reset()
        return self.env.reset(seed=seed, options=options)

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        """Step the env; the reward is the STL reward of the state the action reached."""
        obs, env_reward, terminated, truncated, info = self.env.step(action)
        rewards = self.rewards.step(
            np.asarray(obs)[None],
            info,
            np.array([terminated]),
            np.array([truncated]),
            np.array([float(env_reward)]),
            np.ones(1, dtype=bool),
        )
        info = {**info, "env_reward": env_reward}
        return obs, float(rewards[0]), terminated, truncated, info
