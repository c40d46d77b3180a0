"""Stable-Baselines3 buffers that hand learners BHNR reward vectors (or a baseline's rewards).

Off-policy (DQN, SAC, TD3, QR-DQN)::

    model = DQN("MlpPolicy", env, replay_buffer_class=STLReplayBuffer,
                replay_buffer_kwargs=dict(shaper=shaper, signal_map={"x": 0, "theta": 2},
                                          partial_length=15))

On-policy (PPO, A2C): the rollout buffer relabels rewards before advantages are computed, and
a callback feeds it what ``RolloutBuffer.add`` never sees (the next observation, the terminal
observation, the infos)::

    model = PPO("MlpPolicy", env, rollout_buffer_class=STLRolloutBuffer,
                rollout_buffer_kwargs=dict(shaper=shaper, signal_map=..., partial_length=100))
    model.learn(100_000, callback=STLRolloutCallback())

Both deliver exactly what :class:`~stlreward.shaping.PartialSignalRecorder` delivers: a step's
sample is the state its action reached (SB3's ``next_obs``, the real terminal observation at an
episode's end); slices of ``partial_length`` steps end early at episode ends; terminated and
truncated steps stay distinct (truncations keep bootstrapping); the shaper's
``terminal_reward`` applies to terminating steps.

The buffers are defined in :mod:`~stlreward.integrations.sb3.replay` and
:mod:`~stlreward.integrations.sb3.rollout`; this module keeps their names because pickled
buffers (``save_replay_buffer``, a pickled model's) refer to them by it.
"""

from stlreward.integrations.sb3.replay import STLDictReplayBuffer, STLReplayBuffer
from stlreward.integrations.sb3.rollout import (
    STLDictRolloutBuffer,
    STLRolloutBuffer,
    STLRolloutCallback,
)

__all__ = [
    "STLDictReplayBuffer",
    "STLDictRolloutBuffer",
    "STLReplayBuffer",
    "STLRolloutBuffer",
    "STLRolloutCallback",
]
