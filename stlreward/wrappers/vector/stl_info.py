"""``STLInfo`` for vector envs: each sub-env's spec robustness and satisfaction in ``info``."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from gymnasium.vector import VectorEnv, VectorWrapper

from stlreward.logic import Formula
from stlreward.semantics import Algebra
from stlreward.shaping import SignalMap, SignalSource
from stlreward.wrappers._core import Readings
from stlreward.wrappers.vector._autoreset import Autoreset

__all__ = ["STLInfo"]


class STLInfo(VectorWrapper):
    """The vector version of :class:`stlreward.wrappers.STLInfo`.

    ``info[key]`` is a dict of arrays of one entry per sub-env (``"robustness"``,
    ``"satisfied"``, ``"step"``), and ``info["_" + key]`` marks the sub-envs with a known value,
    as Gymnasium's vector infos do. Autoreset modes as for
    :class:`stlreward.wrappers.vector.STLReward`.

    Args:
        env: the vector environment.
        spec, signal_map, semantics, dt, key: as for the single-env wrapper.

    Example:
        >>> import gymnasium as gym, numpy as np
        >>> from stlreward.wrappers.vector import STLInfo
        >>> envs = STLInfo(gym.make_vec("CartPole-v1", num_envs=2), "abs(x) < 0.5", {"x": 0})
        >>> _ = envs.reset(seed=0)
        >>> envs.step(np.zeros(2, dtype=int))[-1]["_stl"].tolist()
        [True, True]
    """

    def __init__(
        self,
        env: VectorEnv[Any, Any, Any],
        spec: str | Formula,
        signal_map: SignalMap | Mapping[str, SignalSource],
        *,
        semantics: str | Algebra = "classical",
        dt: float = 1.0,
        key: str = "stl",
    ) -> None:
        super().__init__(env)
        self.readings = Readings(spec, signal_map, env.num_envs, semantics, dt)
        self.autoreset = Autoreset(env)
        self.key = key

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Reset the envs (or those in ``options["reset_mask"]``) and their specs' episodes."""
        self.autoreset.reset(options, self.readings)
        return self.env.reset(seed=seed, options=options)

    def step(self, actions: Any) -> tuple[Any, Any, Any, Any, dict[str, Any]]:
        """Step the envs; ``info[key]`` holds each spec's latest known value."""
        obs, rewards, terminated, truncated, info = self.env.step(actions)
        reached, active, ended = self.autoreset.step(obs, terminated, truncated, info)
        reading = self.readings.step(reached, info, ended, active)
        info = {**info, self.key: reading, "_" + self.key: reading["step"] >= 0}
        return obs, rewards, terminated, truncated, info
