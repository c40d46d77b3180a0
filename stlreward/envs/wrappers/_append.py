"""The two wrappers every observation feature uses: one for a single env, one for a vector env.

Each appends a :class:`~stlreward.envs.wrappers._features.Feature` to the observation, widens
the observation space by the feature's bounds and names the new slice in
``observation_layout``. The vector one is vectorised over the sub-envs and handles both of
Gymnasium's autoreset modes: under ``SAME_STEP`` it appends the feature of the state each ended
sub-env reached to ``info["final_obs"]`` (from ``info["final_info"]``); under ``NEXT_STEP`` the
step after an episode's end is that sub-env's reset.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import VectorEnv, VectorWrapper
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from stlreward.envs.wrappers._features import (
    Feature,
    observation_layout,
    reset_mask,
    rows,
    same_step_autoreset,
)
from stlreward.errors import EnvError


def _widened(
    space: gym.Space[Any], feature: Feature, layout: Any
) -> tuple[spaces.Box, dict[str, slice]]:
    if not isinstance(space, spaces.Box) or len(space.shape) != 1:
        raise EnvError(f"the observation space must be a flat Box, got {space!r}")
    if feature.name in layout:
        raise EnvError(f"the observation already has {feature.name!r}: wrap with it once")
    width = space.shape[0]
    box = spaces.Box(
        np.concatenate([space.low, feature.low]).astype(np.float32),
        np.concatenate([space.high, feature.high]).astype(np.float32),
        dtype=np.float32,
    )
    # a dict, so that the env pickles (checkpoints hold it)
    return box, {**layout, feature.name: slice(width, width + feature.low.size)}


def _appended(obs: NDArray[Any], values: NDArray[np.float64]) -> NDArray[np.float32]:
    """``obs`` (shape ``(N, D)``) with ``values`` (shape ``(k, N)``) appended, float32."""
    return np.concatenate([obs, values.T.astype(np.float32)], axis=1)


class FeatureObservation(gym.Wrapper[NDArray[Any], NDArray[Any], NDArray[Any], NDArray[Any]]):
    """A single env's observation with ``feature`` appended."""

    def __init__(self, env: gym.Env[NDArray[Any], NDArray[Any]], feature: Feature) -> None:
        super().__init__(env)
        self.feature = feature
        feature.bind(1)
        self.observation_space, self.observation_layout = _widened(
            env.observation_space, feature, observation_layout(env)
        )

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Reset the env and the feature."""
        obs, info = self.env.reset(seed=seed, options=options)
        self.feature.start(np.ones(1, dtype=np.bool_))
        return self._observation(obs, info), info

    def step(
        self, action: NDArray[Any]
    ) -> tuple[NDArray[np.float32], Any, bool, bool, dict[str, Any]]:
        """Step the env; the feature of the state it reached is appended."""
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.feature.advance(rows(info))
        return self._observation(obs, info), reward, terminated, truncated, info

    def _observation(self, obs: NDArray[Any], info: dict[str, Any]) -> NDArray[np.float32]:
        appended: NDArray[np.float32] = _appended(
            np.asarray(obs)[None, :], self.feature.values(rows(info))
        )[0]
        return appended


class VectorFeatureObservation(VectorWrapper):
    """A vector env's observations with ``feature`` appended, one NumPy pass for all sub-envs."""

    def __init__(self, env: VectorEnv, feature: Feature) -> None:
        super().__init__(env)
        self._same_step = same_step_autoreset(env)
        self.feature = feature
        feature.bind(self.num_envs)
        self.single_observation_space, self.observation_layout = _widened(
            env.single_observation_space, feature, observation_layout(env)
        )
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._restarting = np.zeros(self.num_envs, dtype=np.bool_)

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Reset the sub-envs (all, or ``options["reset_mask"]``) and their features."""
        obs, info = self.env.reset(seed=seed, options=options)  # type: ignore[arg-type]
        mask = reset_mask(options, self.num_envs)
        self.feature.start(mask)
        self._restarting[mask] = False
        return _appended(obs, self.feature.values(rows(info))), info

    def step(
        self, actions: NDArray[Any]
    ) -> tuple[NDArray[np.float32], NDArray[Any], NDArray[Any], NDArray[Any], dict[str, Any]]:
        """Step the sub-envs; each observation gets the feature of the state it shows."""
        obs, rewards, terminated, truncated, info = self.env.step(actions)
        done = np.asarray(terminated | truncated)
        now = rows(info)
        if self._same_step and done.any():
            last = rows(info["final_info"])
            self.feature.advance(now.where(done, last))
            final = self.feature.values(last).T.astype(np.float32)
            final_obs = info["final_obs"].copy()
            for i in np.flatnonzero(done).tolist():
                final_obs[i] = np.concatenate([final_obs[i], final[i]])
            info = {**info, "final_obs": final_obs}
            self.feature.start(done)
        else:
            self.feature.advance(now)
        if not self._same_step:
            # NEXT_STEP: the sub-envs that ended last step were reset by this one.
            self.feature.start(self._restarting)
            self._restarting = done
        obs = _appended(obs, self.feature.values(now))
        return obs, rewards, terminated, truncated, info
