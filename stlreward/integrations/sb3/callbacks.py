"""Stable-Baselines3 callbacks: episode logs, an episode-based target sync, STL training logs.

:class:`EpisodeTargetSync` and :class:`EpisodeLogger` read ``self.locals["dones"]`` and
``self.locals["infos"]`` of SB3's rollout loops (the keys ``collect_rollouts`` of on- and
off-policy algorithms provide); :class:`STLLoggerCallback` reads the STL buffer's recorder.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.utils import polyak_update

from stlreward.errors import ShapingError, UsageError
from stlreward.integrations.sb3.replay import STLReplayBuffer
from stlreward.integrations.sb3.rollout import STLRolloutBuffer
from stlreward.shaping.statistics import RewardStatistics

__all__ = ["EpisodeLogger", "EpisodeTargetSync", "STLLoggerCallback"]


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


class STLLoggerCallback(BaseCallback):
    """Log what the learner is trained on to SB3's logger (so to TensorBoard, CSV, stdout).

    For a model built with :class:`~stlreward.integrations.sb3.STLReplayBuffer` or
    :class:`~stlreward.integrations.sb3.STLRolloutBuffer`. It gives the buffer's recorder a
    :class:`~stlreward.shaping.RewardStatistics` and, at the end of each window, records its
    summary under ``stl/``:

    * ``stl/reward_mean``, ``stl/reward_min``, ``stl/reward_max``: the shaped rewards delivered
      to the learner in the window (after the terminal reward and normalisation), and
      ``stl/rewards``, how many;
    * ``stl/satisfied``, ``stl/robustness_mean``: over the episodes that ended in the window
      (``stl/episodes`` of them), the share whose classical robustness ρ(spec, episode, 0) is
      positive, and its mean;
    * ``stl/binding/<conjunct>``: per top-level conjunct of the spec, the share of those
      episodes' steps at which it had the least classical robustness.

    When ``learn()`` ends, the window then open is recorded too (cut short: the last row of
    ``records``). A key without data in the window (no episode ended) is not recorded. The
    logger writes what was recorded at its next dump (SB3 dumps every ``log_interval``
    iterations on-policy, every ``log_interval`` episodes off-policy).

    Args:
        every: the window in environment steps (``num_timesteps``, all envs together); None:
            one window per rollout (PPO's ``n_steps``; for off-policy models a rollout is
            ``train_freq`` steps, so give ``every`` there). An on-policy buffer delivers its
            rewards at each rollout's end, so a window there is best a whole number of
            rollouts.
        statistics: what to accumulate into (e.g. episodes judged by a spec of the caller's
            choosing, for a shaper without one such as ``EnvReward``); None:
            :meth:`RewardStatistics.for_shaper` of the buffer's shaper. A recorder that already
            has statistics keeps them.

    Attributes:
        records: ``(num_timesteps, summary)`` of every window recorded, for tests and reports.

    Raises:
        TypeError: the model has no STL buffer.
        ShapingError: ``every`` is not a positive integer.

    Example:
        >>> import stlreward as sr
        >>> from stable_baselines3 import PPO
        >>> from stlreward.integrations.sb3 import STLRolloutBuffer, STLRolloutCallback
        >>> shaper = sr.BHNR("G(abs(theta) < 0.2 & abs(x) < 0.5)", dt=0.02)
        >>> model = PPO("MlpPolicy", "CartPole-v1", n_steps=64, batch_size=64, n_epochs=1,
        ...             policy_kwargs=dict(net_arch=[8]), rollout_buffer_class=STLRolloutBuffer,
        ...             rollout_buffer_kwargs=dict(shaper=shaper, partial_length=16,
        ...                                        signal_map={"x": 0, "theta": 2}))
        >>> logger = STLLoggerCallback()
        >>> model = model.learn(128, callback=[STLRolloutCallback(), logger])
        >>> [(step, summary["rewards"]) for step, summary in logger.records]
        [(64, 64.0), (128, 64.0)]
        >>> sorted(key for key in logger.records[0][1] if key.startswith("binding/"))
        ['binding/abs(theta) < 0.2', 'binding/abs(x) < 0.5']
    """

    def __init__(
        self, every: int | None = None, statistics: RewardStatistics | None = None
    ) -> None:
        super().__init__()
        if every is not None and (
            isinstance(every, bool) or not isinstance(every, int) or every < 1
        ):
            raise ShapingError(f"every must be a positive number of steps, received {every!r}")
        self.every, self._statistics = every, statistics
        self.records: list[tuple[int, dict[str, float]]] = []

    def _init_callback(self) -> None:
        model: Any = self.model
        buffer = getattr(model, "replay_buffer", None)
        if buffer is None:
            buffer = getattr(model, "rollout_buffer", None)
        if not isinstance(buffer, STLReplayBuffer | STLRolloutBuffer):
            raise UsageError(
                "STLLoggerCallback needs a model built with replay_buffer_class=STLReplayBuffer "
                f"or rollout_buffer_class=STLRolloutBuffer, received {type(buffer).__name__}"
            )
        self.buffer = buffer
        recorder = buffer.recorder
        if recorder.statistics is None:
            recorder.statistics = (
                self._statistics
                if self._statistics is not None
                else RewardStatistics.for_shaper(recorder.shaper)
            )
        self.statistics: RewardStatistics = recorder.statistics
        self._window = self._window_of(self.num_timesteps)

    def _window_of(self, steps: int) -> int:
        return steps // self.every if self.every is not None else 0

    def _on_step(self) -> bool:
        # Windows end at multiples of `every` (with several envs a step may pass one).
        if self.every is not None and self._window_of(self.num_timesteps) > self._window:
            self._window = self._window_of(self.num_timesteps)
            self._record()
        return True

    def _on_rollout_end(self) -> None:
        if self.every is None:
            self._record()

    def _on_training_end(self) -> None:
        # the last window, cut short by the end of learn(), unless it is already recorded
        if not self.records or self.records[-1][0] != self.num_timesteps:
            self._record()

    def _record(self) -> None:
        if isinstance(self.buffer, STLReplayBuffer):
            self.buffer.update_rewards()  # rewards are computed lazily: deliver what is due
        summary = self.statistics.summary()
        self.statistics.reset()
        for key, value in summary.items():
            self.logger.record(f"stl/{key}", value)
        self.records.append((self.num_timesteps, summary))
