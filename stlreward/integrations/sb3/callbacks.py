"""Stable-Baselines3 callbacks the experiments use: episode logs and an episode-based target sync.

Both read ``self.locals["dones"]`` and ``self.locals["infos"]`` of SB3's rollout loops (the keys
``collect_rollouts`` of on- and off-policy algorithms provide).
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.utils import polyak_update

from stlreward.errors import ShapingError

__all__ = ["EpisodeLogger", "EpisodeTargetSync"]


class EpisodeTargetSync(BaseCallback):
    """Copy the online Q-network into the target network at every ``every``-th episode end.

    For DQN-family models (``q_net``, ``q_net_target``); pass ``target_update_interval`` larger
    than the training budget so that SB3's own step-based sync never fires.

    Args:
        every: episodes between syncs.

    Example:
        >>> from stable_baselines3 import DQN
        >>> model = DQN("MlpPolicy", "CartPole-v1", target_update_interval=10**9,
        ...             learning_starts=10, policy_kwargs={"net_arch": [8]})
        >>> sync = EpisodeTargetSync(every=2)
        >>> model = model.learn(300, callback=sync)
        >>> sync.syncs == sync.episodes // 2
        True
    """

    def __init__(self, every: int) -> None:
        super().__init__()
        if every < 1:
            raise ShapingError(f"every must be a positive number of episodes, received {every}")
        self.every = every
        self.episodes = 0
        self.syncs = 0

    def _on_step(self) -> bool:
        for done in self.locals["dones"]:
            if done:
                self.episodes += 1
                if self.episodes % self.every == 0:
                    model: Any = self.model
                    polyak_update(model.q_net.parameters(), model.q_net_target.parameters(), 1.0)
                    self.syncs += 1
        return True


class EpisodeLogger(BaseCallback):
    """Append one CSV row per finished episode: ``step,length,return``.

    Reads the ``episode`` entry that SB3's ``Monitor`` wrapper puts in ``info`` at an episode's
    end; ``return`` is the environment's own (unshaped) return. Rows are flushed as they come,
    so a run's log survives an interruption.

    Args:
        path: the CSV file (created, or overwritten).
    """

    def __init__(self, path: str | Path) -> None:
        super().__init__()
        self.path = Path(path)
        self.lengths: list[int] = []

    def _on_training_start(self) -> None:
        self._file = open(self.path, "w", newline="")
        self._writer = csv.writer(self._file)
        self._writer.writerow(["step", "length", "return"])

    def _on_step(self) -> bool:
        for info in self.locals["infos"]:
            episode = info.get("episode")
            if episode is not None:
                self.lengths.append(int(episode["l"]))
                self._writer.writerow([self.num_timesteps, int(episode["l"]), float(episode["r"])])
                self._file.flush()
        return True

    def _on_training_end(self) -> None:
        self._file.close()
