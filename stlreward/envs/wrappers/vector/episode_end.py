"""Vector versions of :mod:`stlreward.envs.wrappers.episode_end`, same names."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.vector import VectorEnv, VectorWrapper
from numpy.typing import NDArray

from stlreward.envs.wrappers._features import (
    outside_region,
    reset_mask,
    rows,
    same_step_autoreset,
)
from stlreward.envs.wrappers.episode_end import check_reward, region_bounds

__all__ = ["TerminalReward", "TerminateOutsideRegion"]

_Step = tuple[NDArray[Any], NDArray[Any], NDArray[np.bool_], NDArray[np.bool_], dict[str, Any]]


def _merged(info: dict[str, Any], fresh: dict[str, Any], mask: NDArray[np.bool_]) -> dict[str, Any]:
    """``info`` with the rows of ``mask`` taken from ``fresh`` (the same keys, a leading N axis)."""
    merged = dict(info)
    for key, value in fresh.items():
        rows_mask = mask.reshape(mask.shape + (1,) * (np.ndim(value) - 1))
        merged[key] = np.where(rows_mask, value, info[key]) if key in info else value
    return merged


class TerminateOutsideRegion(VectorWrapper):
    """End a sub-env's episode once it leaves the region: the vector version of
    :class:`stlreward.envs.wrappers.TerminateOutsideRegion` (same arguments).

    The env below does not know of these ends, so this wrapper restarts those sub-envs itself,
    with ``options={"reset_mask": ...}``, the way the env's own autoreset would: within the
    step under ``SAME_STEP`` (the last observation and info in ``info["final_obs"]`` and
    ``info["final_info"]``), in the next step under ``NEXT_STEP`` (its action ignored, reward
    0). Put the observation wrappers around it, so that they see those ends.

    Example:
        >>> import numpy as np
        >>> from gymnasium.vector import AutoresetMode
        >>> from stlreward.envs import QuadrotorVectorEnv
        >>> envs = QuadrotorVectorEnv(2, autoreset_mode=AutoresetMode.SAME_STEP)
        >>> envs = TerminateOutsideRegion(envs, max_distance=2.5, max_speed=5.0)
        >>> _ = envs.reset(seed=0)
        >>> for _ in range(200):  # full throttle: up and away, then a fresh start
        ...     obs, rewards, terminated, truncated, info = envs.step(np.ones((2, 4)))
        ...     if terminated.any():
        ...         break
        >>> bool(terminated.any()), bool(info["_final_obs"][terminated].all())
        (True, True)

    Change logs:
        v0.2.0 - Initially added.
    """

    def __init__(
        self, env: VectorEnv, max_distance: float | None = None, max_speed: float | None = None
    ) -> None:
        self.max_distance, self.max_speed = region_bounds(env, max_distance, max_speed)
        super().__init__(env)
        self._same_step = same_step_autoreset(env)
        self._ended = np.zeros(self.num_envs, dtype=np.bool_)  # by this wrapper, NEXT_STEP
        self._done = np.zeros(self.num_envs, dtype=np.bool_)  # last step's ends, NEXT_STEP

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[NDArray[Any], dict[str, Any]]:
        """Reset the sub-envs (all, or ``options["reset_mask"]``)."""
        obs, info = self.env.reset(seed=seed, options=options)  # type: ignore[arg-type]
        mask = reset_mask(options, self.num_envs)
        self._ended[mask] = False
        self._done[mask] = False
        return obs, info

    def step(self, actions: NDArray[Any]) -> _Step:
        """Step the sub-envs; those the step took outside the region terminate."""
        obs, rewards, terminated, truncated, info = self.env.step(actions)
        if self._same_step:
            return self._same_step_end(obs, rewards, terminated, truncated, info)
        if self._ended.any():  # restart what this wrapper ended last step, as NEXT_STEP does
            ended = self._ended
            fresh_obs, fresh_info = self.env.reset(options={"reset_mask": ended})
            obs = np.where(ended[:, None], fresh_obs, obs)
            info = _merged(info, fresh_info, ended)
            rewards = np.where(ended, 0.0, rewards)
            terminated, truncated = terminated & ~ended, truncated & ~ended
        state = rows(info).state
        outside = outside_region(state, info["distance_to_goal"], self.max_distance, self.max_speed)
        outside &= ~self._done  # a sub-env's reset step cannot end it
        self._ended = outside & ~(terminated | truncated)
        terminated = terminated | outside
        self._done = terminated | truncated
        return obs, rewards, terminated, truncated, info

    def _same_step_end(
        self,
        obs: NDArray[Any],
        rewards: NDArray[Any],
        terminated: NDArray[np.bool_],
        truncated: NDArray[np.bool_],
        info: dict[str, Any],
    ) -> _Step:
        done = terminated | truncated
        reached = info["final_info"] if done.any() else info
        state = rows(info).state
        distance = info["distance_to_goal"]
        if done.any():  # ended sub-envs were reset: judge the state they reached
            final_state = rows(reached).state
            state = np.where(done, final_state, state)
            distance = np.where(done, reached["distance_to_goal"], distance)
        outside = outside_region(state, distance, self.max_distance, self.max_speed)
        new = outside & ~done
        terminated = terminated | outside
        if not new.any():
            return obs, rewards, terminated, truncated, info
        final_obs = info["final_obs"].copy() if done.any() else np.full(self.num_envs, None, object)
        for i in np.flatnonzero(new).tolist():
            final_obs[i] = obs[i]
        last = {key: value for key, value in info.items() if not key.startswith("_")}
        last = {key: value for key, value in last.items() if key not in ("final_obs", "final_info")}
        final_info = _merged(dict(info["final_info"]), last, new) if done.any() else dict(last)
        for key in last:
            final_info[f"_{key}"] = done | new
        fresh_obs, fresh_info = self.env.reset(options={"reset_mask": new})
        obs = np.where(new[:, None], fresh_obs, obs)
        info = _merged(info, fresh_info, new)
        info.update(
            final_obs=final_obs,
            _final_obs=done | new,
            final_info=final_info,
            _final_info=done | new,
        )
        return obs, rewards, terminated, truncated, info


class TerminalReward(VectorWrapper):
    """Pay ``reward`` for each sub-env's terminating step: the vector version of
    :class:`stlreward.envs.wrappers.TerminalReward` (same arguments).

    Example:
        >>> import numpy as np
        >>> from stlreward.envs import QuadrotorVectorEnv
        >>> envs = QuadrotorVectorEnv(2, terminate_on_collision=True)
        >>> envs = TerminalReward(envs, reward=-100.0)
        >>> _ = envs.reset(seed=0)
        >>> for _ in range(300):  # rotors off: down to the ground
        ...     obs, rewards, terminated, truncated, info = envs.step(-np.ones((2, 4)))
        ...     if terminated.any():
        ...         break
        >>> sorted(set(rewards[terminated].tolist()))
        [-100.0]

    Change logs:
        v0.2.0 - Initially added.
    """

    def __init__(self, env: VectorEnv, reward: float) -> None:
        super().__init__(env)
        self.terminal_reward = check_reward(reward)

    def step(self, actions: NDArray[Any]) -> _Step:
        """Step the sub-envs; terminating steps pay ``reward``."""
        obs, rewards, terminated, truncated, info = self.env.step(actions)
        return obs, np.where(terminated, self.terminal_reward, rewards), terminated, truncated, info
