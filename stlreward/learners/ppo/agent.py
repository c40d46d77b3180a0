"""One trained agent on its own (:class:`PPOAgent`): its policy, to act, save and load."""

from __future__ import annotations

import dataclasses
import os
import pickle
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

from stlreward.learners.batched import LearnerError
from stlreward.learners.ppo.policy import BatchedActorCritic, standardized
from stlreward.learners.ppo.settings import PPOSettings

__all__ = ["PPOAgent"]


class PPOAgent:
    """One agent of a :class:`~stlreward.learners.ppo.PPOTrainer` on its own: its policy, to
    act, save and load.

    What it keeps: the agent's actor-critic (acting uses its mean network and ``log_std``), the
    observation statistics frozen when it was taken (if the agent normalised observations) and
    the action bounds. The file
    :meth:`save` writes holds tensors, numbers and strings only, so :meth:`load` reads it with
    ``torch.load(weights_only=True)``, which runs no code from the file.

    Example:
        >>> import gymnasium
        >>> from stlreward.learners.ppo import PPOTrainer
        >>> from stlreward.shaping import EnvReward
        >>> env = gymnasium.make_vec("Pendulum-v1", num_envs=2, vectorization_mode="sync",
        ...     vector_kwargs={"autoreset_mode": gymnasium.vector.AutoresetMode.SAME_STEP})
        >>> trainer = PPOTrainer(env, [0, 1], EnvReward(), PPOSettings())
        >>> agent = trainer.agent(1)
        >>> action, _ = agent.predict(np.zeros(3, np.float32))
        >>> action.shape
        (1,)
    """

    FORMAT = "stlreward.PPOAgent/1"

    def __init__(
        self,
        settings: PPOSettings,
        policy: BatchedActorCritic,
        obs_stats: Sequence[torch.Tensor] | None,
        low: NDArray[np.float32],
        high: NDArray[np.float32],
    ) -> None:
        self.settings, self.policy, self.obs_stats = settings, policy, obs_stats
        self.low, self.high = low, high
        self.obs_dim = int(policy.vf.sizes[0])

    @torch.no_grad()
    def predict(
        self, obs: NDArray[Any], deterministic: bool = True
    ) -> tuple[NDArray[np.float32], None]:
        """SB3's ``predict``: actions for observations ``(obs_dim,)`` or ``(B, obs_dim)``,
        clipped to the action bounds; a sample from torch's global generator unless
        ``deterministic``."""
        x = torch.as_tensor(np.asarray(obs, dtype=np.float32))
        single = x.dim() == 1
        if x.shape[-1] != self.obs_dim or x.dim() not in (1, 2):
            raise LearnerError(
                f"predict needs observations of shape ({self.obs_dim},) or (B, {self.obs_dim}), "
                f"received {tuple(x.shape)}"
            )
        x = x.reshape(1, -1, self.obs_dim)
        if self.obs_stats is not None:
            x = standardized(x, self.obs_stats)
        actions = self.policy.sample(x, deterministic)
        clipped: NDArray[np.float32] = np.clip(actions[0].numpy(), self.low, self.high)
        return (clipped[0] if single else clipped), None

    def save(self, path: str | Path) -> None:
        """Write the agent to ``path`` atomically (a file :meth:`load` reads)."""
        target = Path(path)
        data = {
            "format": self.FORMAT,
            "settings": dataclasses.asdict(self.settings),
            "action_dim": int(self.policy.log_std.shape[-1]),
            "state": self.policy.state_dict(),
            "obs_stats": None if self.obs_stats is None else list(self.obs_stats),
            "low": torch.from_numpy(np.asarray(self.low)),
            "high": torch.from_numpy(np.asarray(self.high)),
        }
        tmp = target.with_name(f".{target.name}.{os.getpid()}.tmp")
        torch.save(data, tmp)
        os.replace(tmp, target)

    @classmethod
    def load(cls, path: str | Path) -> PPOAgent:
        """The agent :meth:`save` wrote to ``path``.

        Raises:
            LearnerError: the file is not such an agent, or is one trained with gSDE.
        """
        try:
            data = torch.load(path, weights_only=True)
        except (RuntimeError, pickle.UnpicklingError) as error:
            raise LearnerError(f"{path} holds no saved PPOAgent ({error})") from error
        if not isinstance(data, dict) or data.get("format") != cls.FORMAT:
            raise LearnerError(f"{path} holds no saved PPOAgent (its format is not {cls.FORMAT})")
        try:
            values = dict(data["settings"])
            # A file may lack the policy's input options (then unset) or hold gSDE's settings:
            # off, they changed nothing; on, the saved log_std has a shape this policy cannot
            # take.
            values.setdefault("policy_ignores", ())
            values.setdefault("fixed_scales", ())
            if values.pop("use_sde", False):
                raise LearnerError(
                    f"{path} holds a PPOAgent trained with gSDE (use_sde), which PPOAgent does "
                    "not support"
                )
            values.pop("sde_sample_freq", None)
            for name in ("pi_arch", "vf_arch", "policy_ignores"):
                values[name] = tuple(values[name])
            values["fixed_scales"] = tuple(
                (int(index), float(scale)) for index, scale in values["fixed_scales"]
            )
            settings = PPOSettings(**values)
            state = data["state"]
            obs_dim = int(state["vf.weights.0"].shape[1])
            policy = BatchedActorCritic(obs_dim, int(data["action_dim"]), [0], settings)
            policy.load_state_dict(state)
        except (KeyError, TypeError, RuntimeError) as error:
            raise LearnerError(f"{path} holds no saved PPOAgent ({error})") from error
        stats = data["obs_stats"]
        return cls(
            settings,
            policy,
            None if stats is None else (stats[0], stats[1]),
            data["low"].numpy(),
            data["high"].numpy(),
        )
