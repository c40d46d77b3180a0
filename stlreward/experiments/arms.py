"""The reward arms the case studies compare, and the runs of an experiment.

An arm is a name for the reward a learner sees; every case study offers the same four, built from
its shaping settings (any object with the fields of :class:`ShapingSettings`):

* ``vanilla``: the environment's own reward (``EnvReward``);
* ``bhnr``: BHNR rewards of the spec (``BHNR``);
* ``tltl``: the episode's robustness at its last step (``EpisodeRobustness``);
* ``past_window``: the robustness of the last w steps (``PastWindowRobustness``).
"""

from __future__ import annotations

from typing import Any, Protocol

from stlreward.experiments.config import to_mapping
from stlreward.experiments.runner import RunSpec
from stlreward.shaping import BHNR, EnvReward, EpisodeRobustness, PastWindowRobustness
from stlreward.shaping.baselines import CausalShaper
from stlreward.shaping.termination import TerminalReward

__all__ = ["ARMS", "RUN_AXES", "ShapingSettings", "make_shaper", "run_specs"]

ARMS = ("vanilla", "bhnr", "tltl", "past_window")
RUN_AXES = ("arms", "seeds", "workers")
"""Config fields that choose runs rather than set one: left out of each run's params."""


class ShapingSettings(Protocol):
    """The shaping section of a case study's config (read-only fields)."""

    @property
    def spec(self) -> str: ...

    @property
    def semantics(self) -> str: ...

    @property
    def past_window(self) -> int: ...

    @property
    def terminal_reward(self) -> TerminalReward: ...


def make_shaper(arm: str, shaping: ShapingSettings, dt: float) -> BHNR | CausalShaper:
    """The shaper of ``arm`` for a spec sampled every ``dt``."""
    if arm == "vanilla":
        return EnvReward()
    if arm == "bhnr":
        return BHNR(shaping.spec, shaping.semantics, dt, terminal_reward=shaping.terminal_reward)
    if arm == "tltl":
        return EpisodeRobustness(shaping.spec, shaping.semantics, dt)
    if arm == "past_window":
        return PastWindowRobustness(
            shaping.spec,
            window=shaping.past_window,
            semantics=shaping.semantics,
            dt=dt,
            terminal_reward=shaping.terminal_reward,
        )
    raise ValueError(f"unknown arm {arm!r}; known: {', '.join(ARMS)}")


def run_specs(experiment: str, config: Any) -> list[RunSpec]:
    """One run per arm and seed of a config with ``arms`` and ``seeds``.

    Each run carries the whole config but for the fields that only choose runs (``arms``,
    ``seeds``, ``workers``), so its folder reproduces it.
    """
    params = to_mapping(config)
    for key in RUN_AXES:
        params.pop(key)
    return [
        RunSpec(experiment, arm, seed, params)
        for arm in config.arms
        for seed in range(config.seeds)
    ]
