"""Run functions that train several runs at once (:func:`in_batches`), and how the runner groups
the runs to do into such batches (:func:`group_runs`)."""

from __future__ import annotations

import importlib
import json
from collections.abc import Callable, Sequence
from typing import Any

from stlreward.experiments.records import BatchFunction, RunFunction, RunSpec

__all__ = [
    "group_runs",
    "in_batches",
    "resolve_function",
]


def in_batches(
    together: Callable[[RunSpec], bool], across_arms: bool = False
) -> Callable[[BatchFunction], BatchFunction]:
    """Mark a run function as one that trains a batch of runs at once.

    The runner groups the unfinished runs for which ``together(spec)`` is true and that differ
    only in their seed (same experiment, arm, tag and params) into one call; with
    ``across_arms``, runs that differ in their arm too (a learner that trains agents on
    different rewards side by side). Every other run is a batch of one. The function gets
    ``(specs, contexts)`` and returns one result per spec.

    Example:
        >>> @in_batches(lambda spec: True)
        ... def train(specs, contexts):
        ...     return [{"seed": spec.seed} for spec in specs]
        >>> train.together(RunSpec("demo", "arm", 0))
        True
    """

    def mark(function: BatchFunction) -> BatchFunction:
        function.together = together  # type: ignore[attr-defined]
        function.across_arms = across_arms  # type: ignore[attr-defined]
        return function

    return mark


def group_runs(
    function: str | RunFunction | BatchFunction, todo: Sequence[RunSpec], parallel: int = 1
) -> list[list[RunSpec]]:
    """The batches in which ``function`` trains ``todo``: one run each unless :func:`in_batches`.

    Args:
        function: the run function (or its ``"module:name"``).
        todo: the runs to do.
        parallel: how many batches can run at once. Where there are fewer batches than this,
            a function that batches across arms has each batch's arms dealt round-robin into
            up to ``parallel`` batches (a whole arm each), and then any batch function has
            its batches' seeds dealt so (a whole seed each), so that no worker idles: an
            agent's run does not depend on the agents that share its batch.
    """
    resolved = resolve_function(function)
    together = getattr(resolved, "together", None)
    if together is None:
        return [[spec] for spec in todo]
    across = getattr(resolved, "across_arms", False)
    groups: dict[str, list[RunSpec]] = {}
    for spec in todo:
        fields = {**spec.to_json(), "seed": None, **({"arm": None} if across else {})}
        key = json.dumps(fields, sort_keys=True)
        groups.setdefault(key if together(spec) else spec.run_id, []).append(spec)
    batches = list(groups.values())
    if across:
        batches = _deal(batches, lambda spec: spec.arm, parallel)
    return _deal(batches, lambda spec: spec.seed, parallel)


def _deal(
    batches: list[list[RunSpec]], key: Callable[[RunSpec], object], parallel: int
) -> list[list[RunSpec]]:
    """Where there are fewer than ``parallel`` batches, each split into up to ``parallel //
    len(batches)`` batches, its values of ``key`` dealt round-robin (a whole value each)."""
    if len(batches) >= parallel:
        return batches
    dealt = []
    for batch in batches:
        values = list(dict.fromkeys(key(spec) for spec in batch))
        parts = min(len(values), max(1, parallel // len(batches)))
        for part in range(parts):
            chosen = set(values[part::parts])
            dealt.append([spec for spec in batch if key(spec) in chosen])
    return dealt


def resolve_function(function: str | RunFunction | BatchFunction) -> Any:
    """The run function itself, given it or its ``"module:name"`` (as worker processes get it)."""
    if callable(function):
        return function
    module, _, name = function.partition(":")
    return getattr(importlib.import_module(module), name)
