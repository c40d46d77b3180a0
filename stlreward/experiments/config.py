"""Experiment configs: typed dataclasses with the paper's values as defaults, read from TOML.

A config file sets any subset of the fields, section by section (``[learner]``, ``[shaping]``,
...); everything it leaves out keeps its default. Unknown keys are errors that name the key, its
section and the keys known there, so a typo never silently runs the default. Every integer
setting is a count, a size or a seed, so negative integers are refused, and so are NaN and
infinite floats.

Example:
    >>> from stlreward.studies.cartpole import CartPoleConfig
    >>> config = from_mapping(CartPoleConfig, {"seeds": 3, "learner": {"gamma": 0.99}})
    >>> config.seeds, config.learner.gamma, config.learner.buffer_size
    (3, 0.99, 2000)
"""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

from stlreward.errors import STLError

__all__ = ["ConfigError", "EvaluationSchedule", "from_mapping", "load_config", "to_mapping"]

T = TypeVar("T")


class ConfigError(STLError, ValueError):
    """A config file or override does not fit the experiment's settings."""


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


def from_mapping(cls: type[T], data: Mapping[str, Any], where: str = "config") -> T:
    """Build ``cls`` (a dataclass, possibly nested) from a mapping, checking keys and types."""
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    data = _without_retired(cls, data, where)
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(
            f"{where}: unknown key {unknown[0]!r}; known: {', '.join(sorted(fields))}"
        )
    hints = typing.get_type_hints(cls)
    values = {}
    for name, value in data.items():
        values[name] = _convert(hints[name], value, f"{where}: {name}")
    return cls(**values)


def _without_retired(cls: type[Any], data: Mapping[str, Any], where: str) -> Mapping[str, Any]:
    """``data`` without the settings ``cls`` retired (its ``RETIRED``: name to inert value).

    The published resolved configs (``docs/results/*config.json``) spell out every setting of
    their day, so a setting deleted since is still in them, at the value that did nothing; that
    value is accepted and dropped, any other refused: it asked for what no longer exists.
    """
    retired: Mapping[str, Any] = getattr(cls, "RETIRED", {})
    for name in retired.keys() & data.keys():
        if data[name] != retired[name]:
            raise ConfigError(
                f"{where}: {name} was removed; only its inert value {retired[name]!r} is "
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
    """A config as plain JSON/TOML values (tuples become lists)."""
    data: dict[str, Any] = dataclasses.asdict(config)

    def plain(value: Any) -> Any:
        if isinstance(value, dict):
            return {k: plain(v) for k, v in value.items()}
        if isinstance(value, list | tuple):
            return [plain(v) for v in value]
        return value

    return {k: plain(v) for k, v in data.items()}
