"""The environment a :class:`~stlreward.learners.ppo.PPOTrainer` drives: the :class:`BatchEnv`
protocol (Gymnasium's vector API with ``SAME_STEP`` autoreset) and the check that refuses
any other."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol

from gymnasium import spaces
from gymnasium.vector import AutoresetMode

from stlreward.learners.batched import LearnerError

__all__ = ["BatchEnv", "check_env"]


class BatchEnv(Protocol):
    """The vector environment the trainer drives (Gymnasium's ``VectorEnv`` API).

    ``metadata["autoreset_mode"]`` must be ``AutoresetMode.SAME_STEP``: a sub-environment that
    ends is reset within the step, its last observation in ``infos["final_obs"][i]``.
    """

    num_envs: int
    single_observation_space: spaces.Space[Any]
    single_action_space: spaces.Space[Any]
    metadata: dict[str, Any]

    def reset(
        self,
        *,
        seed: Sequence[int | None] | int | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[Any, dict[str, Any]]:
        """Reset every sub-environment, sub-environment i with ``seed[i]``."""
        ...

    def step(self, actions: Any) -> tuple[Any, Any, Any, Any, dict[str, Any]]:
        """``(obs, rewards, terminated, truncated, infos)`` of one step of every sub-env."""
        ...


def check_env(env: BatchEnv, num_envs: int) -> None:
    """Refuse an environment the trainer cannot drive, naming what does not fit."""
    if env.num_envs != num_envs:
        raise LearnerError(
            f"the environment has {env.num_envs} sub-environments; S · n_envs = {num_envs} "
            "were expected"
        )
    mode = env.metadata.get("autoreset_mode")
    if mode != AutoresetMode.SAME_STEP:
        raise LearnerError(
            f"the environment's autoreset mode is {mode!r}; PPOTrainer needs "
            "AutoresetMode.SAME_STEP (terminal observations in infos['final_obs'])"
        )
    if not isinstance(env.single_action_space, spaces.Box):
        raise LearnerError(
            "PPOTrainer supports Box action spaces (a Gaussian policy), received "
            f"{env.single_action_space}"
        )
    if not isinstance(env.single_observation_space, spaces.Box):
        raise LearnerError(
            "PPOTrainer supports Box observation spaces (an MLP policy), received "
            f"{env.single_observation_space}"
        )
