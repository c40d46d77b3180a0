"""``STLInfo``: a spec's robustness and satisfaction in ``info``, nothing else changed."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np

from stlreward.logic import Formula
from stlreward.semantics import Algebra
from stlreward.shaping import SignalMap, SignalSource
from stlreward.wrappers._core import Readings

__all__ = ["STLInfo"]


class STLInfo(gym.Wrapper[Any, Any, Any, Any], gym.utils.RecordConstructorArgs):
    """Put a spec's robustness and satisfaction into ``info[key]`` at every step.

    Observations, rewards and flags pass unchanged: for monitoring a policy and logging a
    spec's margin while training with any library. Once a step's value is known (from the
    episode's ``delay + 1``-th step on), ``info[key]`` is a dict with

    * ``"robustness"``: the spec's robustness (in ``semantics``) at step ``"step"``;
    * ``"satisfied"``: whether its classical robustness there is positive;
    * ``"step"``: the episode step those values belong to: the current step minus the spec's
      future horizon (``delay``). A bounded-future spec's last ``delay`` steps of an episode
      are never reached online.

    Args:
        env: the environment.
        spec: any formula with bounded future operators (text or Formula).
        signal_map: signal names to observation indices, slices or functions.
        semantics, dt: as for :class:`~stlreward.monitor.Monitor`.
        key: the info entry.

    Example:
        >>> import gymnasium as gym
        >>> from stlreward.wrappers import STLInfo
        >>> env = STLInfo(gym.make("CartPole-v1"), "always[0:2](abs(x) < 0.5)", {"x": 0})
        >>> _ = env.reset(seed=0)
        >>> [env.step(0)[-1].get("stl", {}).get("step") for _ in range(4)]
        [None, None, 0, 1]
    """

    def __init__(
        self,
        env: gym.Env[Any, Any],
        spec: str | Formula,
        signal_map: SignalMap | Mapping[str, SignalSource],
        *,
        semantics: str | Algebra = "classical",
        dt: float = 1.0,
        key: str = "stl",
    ) -> None:
        gym.utils.RecordConstructorArgs.__init__(
            self, spec=spec, signal_map=signal_map, semantics=semantics, dt=dt, key=key
        )
        gym.Wrapper.__init__(self, env)
        self.readings = Readings(spec, signal_map, 1, semantics, dt)
        self.key = key

    @property
    def delay(self) -> int:
        """Steps between a sample and the step whose value it completes."""
        return self.readings.delay

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Reset the env and start a new episode of the spec."""
        self.readings.reset()
        return self.env.reset(seed=seed, options=options)

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        """Step the env; ``info[key]`` holds the spec's latest known value."""
        obs, reward, terminated, truncated, info = self.env.step(action)
        reading = self.readings.step(
            np.asarray(obs)[None], info, np.array([terminated or truncated]), np.ones(1, bool)
        )
        if reading["step"][0] >= 0:
            info = {
                **info,
                self.key: {
                    "robustness": float(reading["robustness"][0]),
                    "satisfied": bool(reading["satisfied"][0]),
                    "step": int(reading["step"][0]),
                },
            }
        return obs, reward, terminated, truncated, info
