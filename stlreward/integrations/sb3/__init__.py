"""Stable-Baselines3 integration (replay and rollout buffers, callbacks, learners, and a
batched Gymnasium vector env as SB3's ``VecEnv``).

Needs the ``rl`` extra: ``pip install 'stlreward[rl]'``.
"""

from stlreward.errors import DependencyNotInstalled

try:
    import stable_baselines3  # noqa: F401
except ImportError as error:
    raise DependencyNotInstalled(
        "stlreward.integrations.sb3 needs Stable-Baselines3 (and torch, Gymnasium): "
        "pip install 'stlreward[rl]'"
    ) from error

from stlreward.integrations.sb3.callbacks import STLLoggerCallback  # noqa: E402
from stlreward.integrations.sb3.dqn import DoubleDQN  # noqa: E402
from stlreward.integrations.sb3.replay import STLDictReplayBuffer, STLReplayBuffer  # noqa: E402
from stlreward.integrations.sb3.rollout import (  # noqa: E402
    STLDictRolloutBuffer,
    STLRolloutBuffer,
    STLRolloutCallback,
)
from stlreward.integrations.sb3.vec_env import SB3VecEnv  # noqa: E402

__all__ = [
    "DoubleDQN",
    "STLDictReplayBuffer",
    "STLDictRolloutBuffer",
    "STLLoggerCallback",
    "STLReplayBuffer",
    "STLRolloutBuffer",
    "STLRolloutCallback",
    "SB3VecEnv",
]
