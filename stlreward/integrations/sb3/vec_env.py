"""A batched Gymnasium ``VectorEnv`` as a Stable-Baselines3 ``VecEnv``.

SB3 steps a ``VecEnv`` (its own interface), not a Gymnasium ``VectorEnv``.
:class:`SB3VecEnv` adapts a vector env in ``SAME_STEP`` autoreset mode (such as
:class:`~stlreward.envs.QuadrotorVectorEnv`) to it, and
gives what ``make_vec_env`` with a ``Monitor`` per worker would: sub-env i seeded with
``seed + i``, ``terminal_observation`` and ``TimeLimit.truncated`` in the info of a step that
ends an episode, and the episode's return and length under ``episode``. One NumPy call steps all
the workers, so training runs at tens of thousands of env steps per second on one core instead
of about a thousand.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, cast

import numpy as np
from gymnasium.vector import VectorEnv
from numpy.typing import NDArray
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvStepReturn

from stlreward.errors import EnvError

__all__ = ["SB3VecEnv"]


class SB3VecEnv(VecEnv):
    """SB3's view of a batch of N environments stepped by one call.

    Args:
        envs: the batched env; must use ``AutoresetMode.SAME_STEP``.
        seed: sub-env i's first reset uses ``seed + i``, or ``seed[i]`` given one per sub-env.

    Raises:
        ValueError: if ``envs`` does not autoreset within the step.

    Example:
        >>> from gymnasium.vector import AutoresetMode
        >>> from stlreward.envs import QuadrotorVectorEnv
        >>> batch = QuadrotorVectorEnv(3, autoreset_mode=AutoresetMode.SAME_STEP)
        >>> SB3VecEnv(batch, seed=0).reset().shape
        (3, 16)
    """

    def __init__(self, envs: VectorEnv[Any, Any, Any], seed: int | Sequence[int]) -> None:
        if envs.metadata["autoreset_mode"].value != "SameStep":
            raise EnvError("SB3VecEnv needs a vector env in SAME_STEP autoreset mode")
        self.envs, self._seed = envs, seed  # before VecEnv's init, which reads render_mode
        super().__init__(envs.num_envs, envs.single_observation_space, envs.single_action_space)
        space = envs.action_space
        self._actions: NDArray[Any] = np.zeros(space.shape or (), dtype=space.dtype)
        self._returns = np.zeros(envs.num_envs)
        self._lengths = np.zeros(envs.num_envs, dtype=np.int64)

    def reset(self) -> NDArray[np.float32]:
        seed = self._seed if isinstance(self._seed, int) else list(self._seed)
        # Gymnasium's vector envs take one seed per sub-env too; its annotation says int only
        obs, _ = self.envs.reset(seed=seed)  # type: ignore[arg-type]
        self._returns[:] = 0.0
        self._lengths[:] = 0
        return cast(NDArray[np.float32], obs)

    def step_async(self, actions: NDArray[Any]) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, terminated, truncated, info = self.envs.step(self._actions)
        self._returns += rewards
        self._lengths += 1
        done = terminated | truncated
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(done).tolist():
            infos[i] = {
                "terminal_observation": info["final_obs"][i],
                "TimeLimit.truncated": bool(truncated[i] and not terminated[i]),
                "episode": {"r": float(self._returns[i]), "l": int(self._lengths[i])},
            }
        self._returns[done] = 0.0
        self._lengths[done] = 0
        return obs, rewards.astype(np.float32), done, infos

    def close(self) -> None:
        self.envs.close()

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        return [getattr(self.envs, attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        setattr(self.envs, attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: Any = None, **method_kwargs: Any
    ) -> list[Any]:
        raise NotImplementedError("a batch stepped by one call has no per-worker methods")

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return [False] * len(self._indices(indices))

    def _indices(self, indices: None | int | Sequence[int]) -> Sequence[int]:
        if indices is None:
            return range(self.num_envs)
        return [indices] if isinstance(indices, int) else indices
