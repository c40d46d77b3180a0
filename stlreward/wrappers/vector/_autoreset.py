"""Which rows of a vector env's step are transitions, and the states they reached, under each
of Gymnasium's autoreset modes."""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from numpy.typing import NDArray

from stlreward.errors import EnvError

__all__ = ["Autoreset", "Episodes"]


class Episodes(Protocol):
    """What a vector wrapper keeps per sub-env episode (its rewards, its spec's readings)."""

    def reset(self, mask: NDArray[np.bool_] | None = None) -> None:
        """Start new episodes (every sub-env where ``mask`` is None)."""


class Autoreset:
    """Tracks a vector env's autoreset so that each step yields, per sub-env, whether it was a
    transition (``active``) and the state its action reached (``reached``).

    * ``NEXT_STEP`` (Gymnasium's default): the step after an episode's end only resets that
      sub-env; it is no transition.
    * ``SAME_STEP``: an episode's last step returns the reset observation; the state reached is
      ``info["final_obs"]``.
    * ``DISABLED``: the caller resets sub-envs with ``reset(options={"reset_mask": mask})``.
    """

    def __init__(self, env: VectorEnv[Any, Any, Any]) -> None:
        mode = env.metadata.get("autoreset_mode", AutoresetMode.NEXT_STEP)
        self.mode = AutoresetMode(mode) if isinstance(mode, str) else mode
        self.num_envs = env.num_envs
        self.resetting = np.zeros(self.num_envs, dtype=bool)

    def reset(self, options: dict[str, Any] | None, episodes: Episodes) -> None:
        """The env is about to be reset with ``options``: start the episodes of the sub-envs it
        resets (all, or those of ``options["reset_mask"]``) in ``episodes`` and here."""
        mask = reset_mask(options, self.num_envs)
        if mask is None:
            episodes.reset()
            self.resetting = np.zeros(self.num_envs, dtype=bool)
        else:
            episodes.reset(mask)

    def step(
        self, obs: Any, terminated: Any, truncated: Any, info: dict[str, Any]
    ) -> tuple[Any, NDArray[np.bool_], NDArray[np.bool_]]:
        """``(reached, active, ended)`` of one step."""
        ended = np.asarray(terminated, dtype=bool) | np.asarray(truncated, dtype=bool)
        active = np.ones(self.num_envs, dtype=bool)
        reached = obs
        if self.mode == AutoresetMode.NEXT_STEP:
            active = ~self.resetting
            self.resetting = ended.copy()
        elif self.mode == AutoresetMode.SAME_STEP and ended.any():
            if "final_obs" not in info:
                raise EnvError(
                    "a same-step autoreset env ended an episode without info['final_obs']: the "
                    "state its last action reached is unknown"
                )
            mask = np.asarray(info.get("_final_obs", ended), dtype=bool)
            reached = np.array(obs, copy=True)
            for env in np.flatnonzero(mask):
                reached[env] = info["final_obs"][env]
        return reached, active, ended & active


def reset_mask(options: dict[str, Any] | None, num_envs: int) -> NDArray[np.bool_] | None:
    """The sub-envs a ``reset`` call resets (None: all)."""
    if options and "reset_mask" in options:
        return np.asarray(options["reset_mask"], dtype=bool).reshape(num_envs)
    return None
