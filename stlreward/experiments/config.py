"""Experiment configs: typed dataclasses with the paper's values as defaults, read from TOML.

A config file sets any subset of the fields, section by section (``[learner]``, ``[shaping]``,
...); everything it leaves out keeps its default. Unknown keys are errors that name the key, its
section and the keys known there, so a typo never silently runs the default. Every integer
setting is a count, a size or a seed, so negative integers are refused, and so are NaN and
infinite floats.

Example:
    >>> from stlreward.studies.cartpole import CartPoleConfig
    >>> config = from_mapping(CartPoleConfig, {"seeds": 3, "learner": {"gamma": 0.99}})
    >>> config.seeds, config.learner.dqn.gamma, config.learner.dqn.buffer_size
    (3, 0.99, 2000)
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import tomllib
import types
import typing
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple, TypeVar

from stlreward.errors import STLError

__all__ = [
    "ConfigError",
    "EvaluationSchedule",
    "Retired",
    "RunAxes",
    "embedded",
    "from_mapping",
    "load_config",
    "settings",
    "to_mapping",
]

T = TypeVar("T")


class ConfigError(STLError, ValueError):
    """A config file or override does not fit the experiment's settings."""


class Retired(NamedTuple):
    """A deleted setting, as a config class's ``RETIRED`` (setting name to this) keeps it.

    The published resolved configs (``docs/results/*config.json``) spell out every setting of
    their day, so a setting deleted since is still in them, at the value that did nothing;
    :func:`from_mapping` accepts and drops that value and refuses any other, saying what the
    setting did, since a config that asks for it expects what no longer happens.

    Example:
        >>> @dataclass(frozen=True)
        ... class Settings:
        ...     RETIRED = {"fast": Retired(False, "skipped checks")}
        >>> from_mapping(Settings, {"fast": False})
        Settings()
        >>> from_mapping(Settings, {"fast": True})  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        stlreward.experiments.config.ConfigError: config: fast was removed (it skipped checks); ...
    """

    inert: Any
    """the value at which the setting did nothing"""
    did: str
    """what its other values did, for the refusal ("was removed (it ...)")"""


@dataclass(frozen=True, kw_only=True)
class RunAxes:
    """The settings that choose a case study's runs, and their length: a study's config
    subclasses this and gives its own default ``arms`` and ``steps``.

    Example:
        >>> @dataclass(frozen=True)
        ... class MyConfig(RunAxes):
        ...     arms: tuple[str, ...] = ("uniform", "biased")
        ...     steps: int = 300
        >>> from_mapping(MyConfig, {"seeds": 3})
        MyConfig(arms=('uniform', 'biased'), seeds=3, first_seed=0, steps=300, workers=2)
    """

    arms: tuple[str, ...]
    """the reward arms to run, by name"""
    seeds: int = 10
    """runs per arm"""
    first_seed: int = 0
    """seeds are first_seed … first_seed + seeds − 1 (other seeds rerun a study elsewhere)"""
    steps: int
    """env steps per run (also the learning figures' x range)"""
    workers: int = 2
    """parallel runs (processes with one torch thread each)"""


@dataclass(frozen=True)
class EvaluationSchedule:
    """When and on what a case study evaluates its policies; each adds its "solved" criterion."""

    episodes: int = 20
    """episodes per evaluation (fixed seeds: the same for every arm and run)"""
    every: int = 5000
    """env steps between evaluations during training (0: only at the end)"""
    seed: int = 1_000_000
    """first evaluation episode's seed; training seeds are small, so these are held out"""
    solved_consecutive: int = 2
    """steps-to-solve: the first of this many consecutive solving evaluations (one good
    evaluation can be luck)"""


def load_config(cls: type[T], path: str | Path | None = None) -> T:
    """The config of type ``cls``: defaults, updated from the file at ``path`` if given.

    The file is TOML, or JSON if its name ends in ``.json`` (an experiment's resolved
    ``config.json``, as the results pages keep them, reruns that experiment).

    Raises:
        ConfigError: the file is not valid TOML (JSON), or has an unknown key or a value of the
            wrong type (the message names it).
        FileNotFoundError: no such file.
    """
    if path is None:
        return cls()
    with open(path, "rb") as handle:
        try:
            if str(path).endswith(".json"):
                data = json.load(handle)
            else:
                data = tomllib.load(handle)
        except (tomllib.TOMLDecodeError, json.JSONDecodeError, UnicodeDecodeError) as error:
            raise ConfigError(f"{path}: {error}") from None
    return from_mapping(cls, data, where=str(path))


def embedded(default: Callable[[], Any], keys: Sequence[str]) -> Any:
    """A section's field that holds another type's settings (a learner's own), read and
    written as ``keys``, settings of the section itself: a file sets ``learner.gamma``, not
    ``learner.ppo.gamma``, and the type's other fields stay at ``default()``'s values.

    Example:
        >>> from stlreward.studies.cartpole import CartPoleConfig
        >>> config = from_mapping(CartPoleConfig, {"learner": {"gamma": 0.9}})
        >>> config.learner.dqn.gamma, to_mapping(config)["learner"]["gamma"]
        (0.9, 0.9)
    """
    return field(default_factory=default, metadata={_EMBEDDED: tuple(keys)})


_EMBEDDED = "stlreward.embedded_keys"


def settings(cls: type[Any]) -> dict[str, Any]:
    """The settings a section of type ``cls`` reads, by name, to their types: its fields, the
    keys of an :func:`embedded` field in place of the field."""
    hints = typing.get_type_hints(cls)
    out: dict[str, Any] = {}
    for item in dataclasses.fields(cls):
        keys = item.metadata.get(_EMBEDDED)
        if keys is None:
            out[item.name] = hints[item.name]
        else:
            inner = typing.get_type_hints(hints[item.name])
            out.update({key: inner[key] for key in keys})
    return out


def from_mapping(
    cls: type[T], data: Mapping[str, Any], where: str = "config", base: T | None = None
) -> T:
    """Build ``cls`` (a dataclass, possibly nested) from a mapping, checking keys and types.

    What the mapping leaves out is ``base``'s (or, without one, the field's default); a
    section whose default is an instance (a field's ``default_factory`` other than its type:
    a case study's own shaping defaults) starts from that instance, so a file that sets one
    of its settings keeps the study's others.
    """
    data = _without_retired(cls, data, where)
    known = settings(cls)
    unknown = sorted(set(data) - set(known))
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r}; known: {', '.join(sorted(known))}")
    hints = typing.get_type_hints(cls)
    values: dict[str, Any] = {}
    for item in dataclasses.fields(cls):  # type: ignore[arg-type]
        keys = item.metadata.get(_EMBEDDED)
        if keys is not None:
            part = {key: data[key] for key in keys if key in data}
            if part:
                start = _start(item, base, hints[item.name])
                try:
                    values[item.name] = from_mapping(hints[item.name], part, where, start)
                except ConfigError:
                    raise
                except STLError as error:  # the embedded type's own checks
                    raise ConfigError(f"{where}: {error}") from None
        elif item.name in data:
            value, hint = data[item.name], hints[item.name]
            at = f"{where}: {item.name}"
            if dataclasses.is_dataclass(hint):
                if not isinstance(value, Mapping):
                    raise ConfigError(f"{at} is a section (a table), received {value!r}")
                values[item.name] = from_mapping(hint, value, at, _start(item, base, hint))  # type: ignore[arg-type]
            else:
                values[item.name] = _convert(hint, value, at)
    if base is not None:
        return dataclasses.replace(base, **values)  # type: ignore[type-var]
    return cls(**values)


def _start(item: dataclasses.Field[Any], base: Any, hint: Any) -> Any:
    """The value a field's section starts from: ``base``'s, or the field's default instance
    (None: the section's type's own defaults)."""
    if base is not None:
        return getattr(base, item.name)
    factory = item.default_factory
    if factory is dataclasses.MISSING or factory is hint:
        return None
    return factory()


def _without_retired(cls: type[Any], data: Mapping[str, Any], where: str) -> Mapping[str, Any]:
    """``data`` without the settings ``cls`` retired (its ``RETIRED``: name to
    :class:`Retired`): an inert value is dropped, any other refused."""
    retired: Mapping[str, Retired] = getattr(cls, "RETIRED", {})
    for name in sorted(retired.keys() & data.keys()):
        inert, did = retired[name]
        if data[name] != inert:
            raise ConfigError(
                f"{where}: {name} was removed (it {did}); only its inert value {inert!r} is "
                f"accepted, received {data[name]!r}"
            )
    return {name: value for name, value in data.items() if name not in retired}


def _convert(hint: Any, value: Any, where: str) -> Any:
    if dataclasses.is_dataclass(hint):
        if not isinstance(value, Mapping):
            raise ConfigError(f"{where} is a section (a table), received {value!r}")
        return from_mapping(hint, value, where)  # type: ignore[arg-type]
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        for option in typing.get_args(hint):
            try:
                return _convert(option, value, where)
            except ConfigError:
                continue
        raise ConfigError(f"{where} must be {_describe(hint)}, received {value!r}")
    if origin is tuple:
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{where} must be a list, received {value!r}")
        (item,) = {a for a in typing.get_args(hint) if a is not Ellipsis}
        return tuple(_convert(item, v, where) for v in value)
    if origin is dict:
        if not isinstance(value, Mapping):
            raise ConfigError(f"{where} must be a table (name = value), received {value!r}")
        key_hint, value_hint = typing.get_args(hint)
        return {
            _convert(key_hint, k, where): _convert(value_hint, v, f"{where}.{k}")
            for k, v in value.items()
        }
    if origin is typing.Literal:
        if value not in typing.get_args(hint):
            raise ConfigError(f"{where} must be one of {typing.get_args(hint)}, received {value!r}")
        return value
    if hint is type(None):
        if value is not None:
            raise ConfigError(f"{where} must be empty, received {value!r}")
        return None
    return _checked_value(hint, value, where)


def _checked_value(hint: Any, value: Any, where: str) -> Any:
    if hint is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if not isinstance(value, hint) or (hint is int and isinstance(value, bool)):
        raise ConfigError(f"{where} must be {_describe(hint)}, received {value!r}")
    if hint is float and not math.isfinite(value):
        raise ConfigError(f"{where} must be a finite number, received {value!r}")
    if hint is int and value < 0:
        raise ConfigError(
            f"{where} is a count, a size or a seed: it cannot be negative, received {value!r}"
        )
    return value


def _describe(hint: Any) -> str:
    return getattr(hint, "__name__", str(hint))


def to_mapping(config: Any) -> dict[str, Any]:
    """A config as plain JSON/TOML values (tuples become lists), an :func:`embedded` field's
    keys among its section's own settings."""
    out: dict[str, Any] = {}
    for item in dataclasses.fields(config):
        value = getattr(config, item.name)
        keys = item.metadata.get(_EMBEDDED)
        if keys is not None:
            out.update({key: _plain(getattr(value, key)) for key in keys})
        else:
            out[item.name] = _plain(value)
    return out


def _plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return to_mapping(value)
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return copy.deepcopy(value)
