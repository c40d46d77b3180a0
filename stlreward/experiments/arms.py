"""The reward arms the case studies compare, and the runs of an experiment.

An arm is a name for the reward a learner sees; every case study offers the same four, built from
its shaping section (:class:`Shaping`):

* ``vanilla``: the environment's own reward (``EnvReward``);
* ``bhnr``: BHNR rewards of the spec (``BHNR``);
* ``tltl``: the episode's robustness at its last step (``EpisodeRobustness``);
* ``past_window``: the robustness of the last w steps (``PastWindowRobustness``).

and two more, not in the default set: ``bhnr_normalized``, BHNR's rewards divided by the
running standard deviation of their discounted return (:class:`ReturnStdRewards`), which tests
whether the reward's scale, rather than its shape, explains a difference; and ``bhnr_scaled``,
BHNR with every predicate divided by its signals' scale (the shaping section's ``scales``,
:func:`~stlreward.shaping.scale_predicates`), which tests whether one conjunct in large units
decides every minimum.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any, Literal

from stlreward.errors import STLError
from stlreward.experiments.config import ConfigError, RunAxes, from_mapping, to_mapping
from stlreward.experiments.records import RunSpec
from stlreward.logic import parse
from stlreward.logic.traversal import signals as signal_names
from stlreward.shaping import (
    BHNR,
    EnvReward,
    EpisodeRobustness,
    PastWindowRobustness,
    Shaper,
    SignalMap,
)
from stlreward.shaping.normalize import ReturnStdRewards, RewardNormalizer
from stlreward.shaping.statistics import RewardStatistics

__all__ = [
    "ARMS",
    "KNOWN_ARMS",
    "RUN_AXES",
    "Shaping",
    "check_runs",
    "make_normalizer",
    "make_shaper",
    "make_statistics",
    "reads",
    "run_params",
    "run_specs",
]

ARMS = ("vanilla", "bhnr", "tltl", "past_window")
"""The arms a config runs by default."""
KNOWN_ARMS = (*ARMS, "bhnr_normalized", "bhnr_scaled")
"""Every arm a config may name."""
RUN_AXES = tuple(axis.name for axis in fields(RunAxes) if axis.name != "steps")
"""Config fields that choose runs rather than set one (:class:`RunAxes` but its ``steps``, which
sets each run's length): left out of each run's params."""


@dataclass(frozen=True)
class Shaping:
    """The shaping section of every case study's config: the STL arms' rewards.

    Each study gives its own defaults as an instance (its spec, semantics, τ_p, terminal
    reward), its config's ``shaping`` field a ``default_factory`` returning it; a file that
    sets some of these keeps the study's others
    (:func:`~stlreward.experiments.config.from_mapping`).
    """

    spec: str
    """the STL spec whose robustness the arms reward"""
    semantics: str
    """the quantitative semantics the spec is monitored under (``stlreward.semantics``)"""
    partial_length: int
    """τ_p, steps per partial signal of bhnr"""
    past_window: int
    """w of the past_window baseline"""
    terminal_reward: float | Literal["worst"]
    """reward of a terminating step for bhnr and past_window: 'worst' (the semantics' ⊥) or a
    number"""
    scales: dict[str, float] = field(default_factory=dict)
    """signal name to a positive scale for the ``bhnr_scaled`` arm: each predicate of the spec
    is divided by its signals' scale (e.g. metres of a goal radius, the bound of an angle), so
    conjuncts in different units weigh alike"""


def make_shaper(arm: str, shaping: Shaping, dt: float) -> Shaper:
    """The shaper of ``arm`` for a spec sampled every ``dt``."""
    if arm == "vanilla":
        return EnvReward()
    if arm in ("bhnr", "bhnr_normalized", "bhnr_scaled"):
        if arm != "bhnr_scaled":
            return BHNR(
                shaping.spec, shaping.semantics, dt, terminal_reward=shaping.terminal_reward
            )
        # A negative margin m becomes m / scale >= m / min(scales): dividing a numeric terminal
        # reward (a bound of the unscaled rewards' worst return) by the smallest scale keeps it
        # a bound of the scaled ones, so ending an episode still never pays.
        if not shaping.scales:
            raise ConfigError(
                "arm 'bhnr_scaled' needs shaping.scales, signal names to positive scales "
                "(e.g. {pos = 0.05}); received none"
            )
        terminal = shaping.terminal_reward
        if isinstance(terminal, int | float):
            terminal = terminal / min(shaping.scales.values())
        return BHNR(
            shaping.spec, shaping.semantics, dt, terminal_reward=terminal, scales=shaping.scales
        )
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
    raise ConfigError(f"unknown arm {arm!r}; known: {', '.join(KNOWN_ARMS)}")


def make_statistics(shaper: Shaper, task_spec: str, dt: float) -> RewardStatistics:
    """What a run of ``shaper`` logs in ``stl.csv``: its delivered rewards, and its episodes
    judged under classical semantics by the shaper's own spec (with ``bhnr_scaled``'s scales:
    the formula whose minima decide its reward) or, for a shaper without one (``vanilla``), by
    the case study's ``task_spec``, a constant, so that vanilla still reads no shaping setting.
    """
    if getattr(shaper, "spec", None) is not None:
        return RewardStatistics.for_shaper(shaper)
    return RewardStatistics(task_spec, dt)


def make_normalizer(arm: str, num_envs: int, gamma: float) -> RewardNormalizer | None:
    """The reward normalisation of ``arm`` for ``num_envs`` sub-environments (None: none)."""
    return ReturnStdRewards(num_envs, gamma) if arm == "bhnr_normalized" else None


def check_runs(
    config: Any, dt: float | None = None, signals: Mapping[str, Any] | None = None
) -> None:
    """Check a case study's run axes (``arms``, ``seeds``, ``steps``, ``workers``, ``evaluation``)
    and, given the study's sampling period ``dt``, build every arm's reward objects once.

    Building them here, when the config is made, refuses at once (and in ``sweep --dry-run``,
    which makes every cell's config) what would fail each run later: a spec that does not
    parse, a terminal reward undefined under the semantics, a partial length that is not a
    positive integer, scales of signals the spec does not read. A batch of arms then never
    fails because one of its arms cannot be built.

    Raises:
        ConfigError: an unknown arm, a non-positive count, an evaluation schedule with no
            episodes or a negative period, ``bhnr_scaled`` without positive scales, or an arm
            whose objects cannot be built (the message names the arm and the cause).
    """
    unknown = [arm for arm in config.arms if arm not in KNOWN_ARMS]
    if unknown:
        raise ConfigError(f"unknown arm {unknown[0]!r}; known: {', '.join(KNOWN_ARMS)}")
    if config.seeds < 1 or config.steps < 1 or config.workers < 1:
        raise ConfigError(
            "seeds, steps and workers must be positive, received "
            f"{config.seeds}, {config.steps}, {config.workers}"
        )
    if "bhnr_scaled" in config.arms:
        scales = config.shaping.scales
        bad = {name: value for name, value in scales.items() if not value > 0}
        if not scales or bad:
            raise ConfigError(
                "arm 'bhnr_scaled' needs shaping.scales, signal names to positive scales "
                f"(e.g. {{pos = 0.05}}), received {scales!r}"
            )
    evaluation = config.evaluation
    if evaluation.episodes < 1 or evaluation.every < 0:
        raise ConfigError(
            "evaluation.episodes must be positive and evaluation.every >= 0, received "
            f"{evaluation.episodes}, {evaluation.every}"
        )
    if dt is not None:
        _build_arms(config, dt, signals)


def _build_arms(config: Any, dt: float, signals: Mapping[str, Any] | None) -> None:
    shaping = config.shaping
    scales = dict(shaping.scales)
    for arm in dict.fromkeys(config.arms):
        if arm == "vanilla":
            continue
        try:
            shaper = make_shaper(arm, shaping, dt)
            shaper.resolve_terminal_reward()
            shaper.labeller(shaping.partial_length, False)
            if signals is not None:
                SignalMap(signals).require(shaper.signals)
        except ConfigError:
            raise
        except STLError as error:
            raise ConfigError(f"arm {arm!r} cannot be built: {error}") from None
    if scales:  # checked whichever arms run: a scale nobody reads is a typo
        try:
            read = signal_names(parse(shaping.spec))
        except STLError as error:
            raise ConfigError(f"shaping.spec: {error}") from None
        unread = sorted(set(scales) - set(read))
        if unread:
            raise ConfigError(
                f"shaping.scales names {unread[0]!r}, a signal the spec does not read (it reads "
                f"{', '.join(read)})"
            )
        bad = {name: value for name, value in scales.items() if not value > 0}
        if bad:
            raise ConfigError(f"shaping.scales must be positive, received {bad}")


def reads(arm: str, key: str) -> bool:
    """Whether runs of ``arm`` read the setting ``key`` (a dotted path of a case study's config).

    The vanilla arm's reward is the environment's: it reads no ``shaping`` setting (its
    recorder rewards each step on arrival, so ``partial_length`` does not apply either). Every
    other arm counts as reading every setting.

    Example:
        >>> reads("vanilla", "shaping.partial_length"), reads("bhnr", "shaping.partial_length")
        (False, True)
    """
    return arm != "vanilla" or key.split(".")[0] != "shaping"


def run_params(config: Any) -> dict[str, Any]:
    """A run's params: the whole config as JSON values but for the fields that only choose
    runs (:data:`RUN_AXES`)."""
    params = to_mapping(config)
    for key in RUN_AXES:
        params.pop(key, None)
    return params


def canonical_params(config_class: type, params: Mapping[str, Any]) -> dict[str, Any]:
    """A run's params resolved through its config class: every setting present, at its
    default where the params leave it out (those of a run made before the setting existed),
    and a retired setting at its inert value gone, as :func:`run_params` gives them now.

    Raises:
        ConfigError: a setting the config class does not have (removed or renamed since).
    """
    return run_params(from_mapping(config_class, params))


def run_specs(experiment: str, config: Any) -> list[RunSpec]:
    """One run per arm and seed of a config with ``arms`` and ``seeds``.

    Each run carries the whole config but for the fields that only choose runs (``arms``,
    ``seeds``, ``workers``), so its folder reproduces it.
    """
    params = run_params(config)
    first = getattr(config, "first_seed", 0)
    return [
        RunSpec(experiment, arm, seed, params)
        for arm in config.arms
        for seed in range(first, first + config.seeds)
    ]
