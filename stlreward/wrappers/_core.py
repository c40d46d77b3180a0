"""What the single-env and vector wrappers share: per-step rewards and monitor readings of a
batch of N envs, from the states their actions reached. No Gymnasium here."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from stlreward.errors import ShapingError
from stlreward.logic import Formula
from stlreward.monitor import Monitor
from stlreward.semantics import Algebra
from stlreward.shaping import BHNR, CausalShaper, PartialSignalRecorder, SignalMap, SignalSource

__all__ = ["StepRewards", "Readings", "signal_map_of"]

Floats = NDArray[np.float64]
Flags = NDArray[np.bool_]


def signal_map_of(signal_map: SignalMap | Mapping[str, SignalSource]) -> SignalMap:
    """``signal_map`` as a :class:`~stlreward.shaping.SignalMap`."""
    return signal_map if isinstance(signal_map, SignalMap) else SignalMap(signal_map)


class StepRewards:
    """The reward of each env's step, known when the step arrives.

    ``reward`` is a causal shaper (its rewards come through a
    :class:`~stlreward.shaping.PartialSignalRecorder`, which delivers them on arrival) or a
    past-time spec (its robustness at the step, from a :class:`~stlreward.monitor.Monitor`).

    Raises:
        ShapingError: a BHNR shaper (its rewards depend on samples after the step), or a spec
            whose value at t reads samples after t.
    """

    def __init__(
        self,
        reward: CausalShaper | str | Formula,
        signal_map: SignalMap | Mapping[str, SignalSource],
        num_envs: int,
        semantics: str | Algebra,
        dt: float,
        nonfinite_reward: float,
    ) -> None:
        self.signal_map = signal_map_of(signal_map)
        self.nonfinite_reward = float(nonfinite_reward)
        self.num_envs = num_envs
        self.monitor: Monitor | None = None
        self.recorder: PartialSignalRecorder | None = None
        if isinstance(reward, BHNR):
            raise ShapingError(
                "BHNR's reward of a step depends on the samples after it (the rest of its "
                "partial signal), so no wrapper can give it when the step arrives: deliver it "
                "with the SB3 buffers (stlreward.integrations.sb3) or with "
                "sr.PartialSignalRecorder in your loop (docs/monitor.md)"
            )
        if isinstance(reward, str | Formula):
            self.monitor = Monitor(reward, semantics, dt, num_envs=num_envs)
            if self.monitor.delay:
                raise ShapingError(
                    f"'{self.monitor.formula}' reads {self.monitor.delay} steps past t, so its "
                    "value at a step is not known when the step arrives; a step-time reward "
                    "needs a past-time spec (historically, once, since, prev), or use "
                    "sr.EpisodeRobustness / sr.PastWindowRobustness for a future-time spec"
                )
        elif isinstance(reward, CausalShaper):
            self.recorder = PartialSignalRecorder(reward, self.signal_map, num_envs)
        else:
            raise ShapingError(
                "reward must be a past-time spec (text or Formula) or a shaper whose reward is "
                "known at step time (sr.EpisodeRobustness, sr.PastWindowRobustness, "
                f"sr.EnvReward), received {type(reward).__name__}"
            )

    def reset(self, mask: Flags | None = None) -> None:
        """Start new episodes (every env where ``mask`` is None)."""
        if self.monitor is not None:
            self.monitor.reset(mask)
        elif mask is None:
            assert self.recorder is not None
            self.recorder.reset()
        # the recorder starts an env's next episode by itself after a terminal step

    def step(
        self,
        next_obs: Any,
        infos: Any,
        terminated: Flags,
        truncated: Flags,
        env_rewards: Floats,
        active: Flags,
    ) -> Floats:
        """The rewards of one step of every env (0 for envs that did not step)."""
        ended = terminated | truncated
        if self.monitor is not None:
            values = self.monitor.update(self.signal_map(next_obs, infos))
            values = np.where(np.isfinite(values), values, self.nonfinite_reward)
            forget = ended | ~active
            if forget.any():
                self.monitor.reset(forget)
            return np.where(active, values, 0.0)
        assert self.recorder is not None
        delivery = self.recorder.add(
            next_obs, terminated, truncated, infos, env_rewards=env_rewards, active=active
        )
        rewards = np.zeros(self.num_envs)
        rewards[delivery.envs] = delivery.rewards
        return rewards


class Readings:
    """A spec's robustness (in its semantics) and satisfaction (classical robustness > 0) at
    the latest step whose value is known, per env."""

    def __init__(
        self,
        spec: str | Formula,
        signal_map: SignalMap | Mapping[str, SignalSource],
        num_envs: int,
        semantics: str | Algebra,
        dt: float,
    ) -> None:
        self.signal_map = signal_map_of(signal_map)
        self.monitor = Monitor(spec, semantics, dt, num_envs=num_envs)
        classical = self.monitor.algebra.name == "classical"
        self.classical = (
            self.monitor if classical else Monitor(spec, "classical", dt, num_envs=num_envs)
        )
        self.delay = self.monitor.delay

    def reset(self, mask: Flags | None = None) -> None:
        """Start new episodes (every env where ``mask`` is None)."""
        self.monitor.reset(mask)
        if self.classical is not self.monitor:
            self.classical.reset(mask)

    def step(
        self, next_obs: Any, infos: Any, ended: Flags, active: Flags
    ) -> dict[str, NDArray[Any]]:
        """``robustness``, ``satisfied`` and ``step`` (the episode step they belong to, −1 while
        none) of every env."""
        sample = self.signal_map(next_obs, infos)
        robustness = self.monitor.update(sample)
        classical = robustness if self.classical is self.monitor else self.classical.update(sample)
        step = np.asarray(self.monitor.steps) - 1 - self.delay
        reading = {
            "robustness": np.where(active, robustness, np.nan),
            "satisfied": np.where(active, classical > 0, False),
            "step": np.where(active & (step >= 0), step, -1),
        }
        forget = ended | ~active
        if forget.any():
            self.reset(forget)
        return reading
