"""Reward normalisation: the same shaped rewards on another scale, as an option of delivery.

Rewards on different scales change the optimisation itself (docs/design.md: Q-values near 20 for the
vanilla cart-pole reward, near 1–6 for filtering BHNR). Any shaper's rewards can be rescaled
where they are delivered (:class:`~stlreward.shaping.PartialSignalRecorder`'s ``normalize``, and
the SB3 buffers' ``normalize``), so a comparison can answer whether scale, not shape, explains a
difference. Two rules:

* :class:`AffineRewards` — ``scale · r + offset``, fixed; :meth:`AffineRewards.to_range` maps a
  known range (filtering's [0, 1]) onto another.
* :class:`ReturnStdRewards` — divide by the running standard deviation of the discounted
  return, per sub-environment: the rule of Gymnasium's ``NormalizeReward`` wrapper and SB3's
  ``VecNormalize`` (no centring, so a reward's sign — and with it what ending an episode is
  worth — is kept). Written here rather than taken from those wrappers because STL rewards are
  known only when their partial signal is complete, after the environment step those wrappers
  see, and each sub-environment (each agent, in the vectorised learners) keeps its own
  statistics.

Example:
    >>> import numpy as np
    >>> from stlreward.shaping.normalize import AffineRewards
    >>> rule = AffineRewards.to_range((0.0, 1.0), (-1.0, 1.0))
    >>> rule(np.array([0]), np.array([0.25]), np.array([False])).tolist()
    [-0.5]
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from stlreward.errors import ShapingError

__all__ = ["AffineRewards", "RewardNormalizer", "ReturnStdRewards"]


class RewardNormalizer(Protocol):
    """Rescales delivered rewards: ``(envs, rewards, episode_ends) -> rewards``.

    Called with each delivery's steps in order (oldest first per sub-environment);
    ``episode_ends`` marks steps that ended their episode (terminated or truncated).
    """

    def __call__(
        self, envs: NDArray[np.intp], rewards: NDArray[np.float64], episode_ends: NDArray[np.bool_]
    ) -> NDArray[np.float64]: ...


class AffineRewards:
    """``scale · r + offset`` for every reward.

    Raises:
        ShapingError: a scale that is not a positive finite number (a negative one would turn
            the reward around), or an offset that is not finite.
    """

    def __init__(self, scale: float = 1.0, offset: float = 0.0) -> None:
        if not (math.isfinite(scale) and scale > 0 and math.isfinite(offset)):
            raise ShapingError(
                f"scale must be positive and finite and offset finite, received {scale}, {offset}"
            )
        self.scale, self.offset = float(scale), float(offset)

    @classmethod
    def to_range(cls, source: tuple[float, float], target: tuple[float, float]) -> AffineRewards:
        """The map of ``source`` = (low, high) onto ``target`` = (low, high).

        Raises:
            ShapingError: an empty or unbounded range.
        """
        (a, b), (c, d) = source, target
        if not all(map(math.isfinite, (a, b, c, d))) or not (a < b and c < d):
            raise ShapingError(
                f"ranges must be finite with low < high, received {source}, {target}"
            )
        scale = (d - c) / (b - a)
        return cls(scale, c - a * scale)

    def __call__(
        self, envs: NDArray[np.intp], rewards: NDArray[np.float64], episode_ends: NDArray[np.bool_]
    ) -> NDArray[np.float64]:
        return self.scale * rewards + self.offset

    def __repr__(self) -> str:
        return f"AffineRewards(scale={self.scale:g}, offset={self.offset:g})"


class ReturnStdRewards:
    """``r / sqrt(var(G) + epsilon)``, G the running discounted return of r's sub-environment.

    Per sub-environment: ``G ← γ G + r`` at each delivered step (reset to 0 after an episode's
    last step), and the running variance of G over all its steps so far, updated before the
    reward is divided — Gymnasium's ``RunningMeanStd`` rule, prior included (mean 0, variance 1,
    weight 1e-4), one sample at a time.

    With ``memory``, the count of samples stops growing at ``memory``: the mean and variance
    then forget at the rate ``1 / (memory + 1)`` per step, an exponential moving average over
    about the last ``memory`` steps of each sub-environment. Without it, the returns of a
    policy's first, crashing episodes (terminal rewards thousands of times an ordinary step's)
    keep the variance high for the rest of training, and the rewards of a policy that has
    learnt to fly shrink towards zero.

    Args:
        num_envs: sub-environments, each with its own statistics.
        gamma: the discount of the return (the learner's γ).
        epsilon: keeps the division away from zero while the variance is near 0.
        memory: None: every step weighs alike (Gymnasium's ``NormalizeReward``); a number
            of steps: the statistics' time constant, per sub-environment.

    Example:
        >>> import numpy as np
        >>> rule = ReturnStdRewards(num_envs=1, gamma=0.0)
        >>> out = rule(np.zeros(4, dtype=int), np.array([1.0, 3.0, 1.0, 3.0]), np.zeros(4, bool))
        >>> round(float(out[-1]), 2)   # the std of {1, 3, 1, 3} is 1
        3.0
    """

    def __init__(
        self, num_envs: int, gamma: float, epsilon: float = 1e-8, memory: float | None = None
    ) -> None:
        if (
            isinstance(num_envs, bool)
            or not isinstance(num_envs, int | np.integer)
            or not all(isinstance(v, int | float | np.number) for v in (gamma, epsilon))
            or num_envs < 1
            or not 0 <= gamma <= 1
            or not epsilon > 0
        ):
            raise ShapingError(
                f"need num_envs >= 1, 0 <= gamma <= 1, epsilon > 0; received {num_envs}, "
                f"{gamma}, {epsilon}"
            )
        if memory is not None and not (
            isinstance(memory, int | float | np.number)
            and not isinstance(memory, bool)
            and math.isfinite(memory)
            and memory >= 1
        ):
            raise ShapingError(f"memory must be at least 1 step or None, received {memory!r}")
        self.gamma, self.epsilon, self.memory = float(gamma), float(epsilon), memory
        self.num_envs = int(num_envs)
        self.returns = np.zeros(num_envs)
        self.count = np.full(num_envs, 1e-4)  # Gymnasium's prior: weight 1e-4 on N(0, 1)
        self.mean = np.zeros(num_envs)
        self.var = np.ones(num_envs)

    def __call__(
        self, envs: NDArray[np.intp], rewards: NDArray[np.float64], episode_ends: NDArray[np.bool_]
    ) -> NDArray[np.float64]:
        # Each sub-env's rewards are a sequence (its running return and variance), but distinct
        # sub-envs are independent: step through the k-th reward of every sub-env at once, so
        # a delivery of n rewards over E sub-envs costs n / E vectorised steps, not n Python
        # ones, with the same arithmetic in the same order per sub-env.
        envs = np.asarray(envs, dtype=np.intp)
        rewards = np.asarray(rewards, dtype=np.float64)
        episode_ends = np.asarray(episode_ends, dtype=bool)
        if envs.size and not 0 <= envs.min() <= envs.max() < self.num_envs:
            raise ShapingError(
                f"{self!r} keeps statistics of {self.num_envs} sub-environments, received "
                f"rewards of sub-environment {int(envs.max())}"
            )
        out = np.empty_like(rewards)
        for index in _by_occurrence(envs):
            env = envs[index]
            g = self.returns[env] = self.gamma * self.returns[env] + rewards[index]
            count = self.count[env]
            if self.memory is not None:
                count = np.minimum(count, self.memory)
            delta, total = g - self.mean[env], count + 1
            self.mean[env] += delta / total
            self.var[env] = (self.var[env] * count + delta**2 * count / total) / total
            self.count[env] = total
            out[index] = rewards[index] / np.sqrt(self.var[env] + self.epsilon)
            self.returns[env[episode_ends[index]]] = 0.0
        return out

    def __repr__(self) -> str:
        memory = "" if self.memory is None else f", memory={self.memory:g}"
        return f"ReturnStdRewards(gamma={self.gamma:g}{memory})"


def _by_occurrence(envs: NDArray[np.intp]) -> list[NDArray[np.intp]]:
    """Positions of the first reward of each sub-env in ``envs``, then of the second, ...

    Example:
        >>> [index.tolist() for index in _by_occurrence(np.array([3, 1, 3, 3]))]
        [[0, 1], [2], [3]]
    """
    if not len(envs):
        return []
    order = np.argsort(envs, kind="stable")
    sorted_envs = envs[order]
    starts = np.flatnonzero(np.r_[True, sorted_envs[1:] != sorted_envs[:-1]])
    counts = np.diff(np.r_[starts, len(envs)])
    occurrence = np.empty(len(envs), dtype=np.intp)
    occurrence[order] = np.arange(len(envs)) - np.repeat(starts, counts)
    by_occurrence = np.argsort(occurrence, kind="stable")
    bounds = np.cumsum(np.bincount(occurrence))[:-1]
    return np.split(by_occurrence, bounds)
