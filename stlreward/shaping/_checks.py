"""The checks of what callers hand the recorders (shapers, normalisers, payloads, signals) and
of what user code hands back (a labeller's rewards, a normaliser's), each raising the error
that names what is wrong and where; shared by :class:`~stlreward.shaping.PartialSignalRecorder`
and :class:`~stlreward.shaping.RecorderGroup`."""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stlreward.errors import ShapingError, SignalValueError, UsageError
from stlreward.shaping._history import Batch
from stlreward.shaping.delivery import Delivery
from stlreward.shaping.protocol import Shaper

__all__ = [
    "batch_steps",
    "check_finite",
    "check_normalizer",
    "check_shaper",
    "checked_terminal_reward",
    "object_array",
    "refuse_label",
    "refuse_rewards",
    "step_number",
    "step_payloads",
]

_SHAPER_MEMBERS = ("signals", "vector_signals", "needs_env_rewards", "labeller")


def check_shaper(shaper: object) -> None:
    """Refuse an object without the :class:`~stlreward.shaping.Shaper` members.

    Raises:
        UsageError: naming the members it lacks.
    """
    members = (*_SHAPER_MEMBERS, "resolve_terminal_reward")
    missing = [name for name in members if not hasattr(shaper, name)]
    if missing:
        raise UsageError(
            f"shaper must have the members of stlreward.shaping.Shaper ({', '.join(members)}); "
            f"received {type(shaper).__name__}, which lacks {', '.join(missing)}"
        )
    for name in ("labeller", "resolve_terminal_reward"):
        if not callable(getattr(shaper, name)):
            raise UsageError(f"shaper {type(shaper).__name__}: {name} must be a method")


def check_normalizer(normalize: object, num_envs: int) -> None:
    """Refuse a normaliser that is not callable, or one sized for other sub-environments.

    Raises:
        ShapingError: naming the option and what it received.
    """
    if normalize is None:
        return
    if not callable(normalize):
        raise ShapingError(
            "normalize must be a reward normaliser (e.g. ReturnStdRewards(num_envs, gamma)) "
            f"or None, received {normalize!r}"
        )
    sized = getattr(normalize, "num_envs", None)
    if sized is not None and sized != num_envs:
        raise ShapingError(
            f"normalize {normalize!r} keeps statistics of {sized} sub-environments, but the "
            f"recorder has num_envs={num_envs}"
        )


def checked_terminal_reward(shaper: Shaper) -> float | None:
    value = shaper.resolve_terminal_reward()
    if value is None:
        return None
    if (
        isinstance(value, bool)
        or not isinstance(value, numbers.Real)
        or not math.isfinite(float(value))
    ):
        raise ShapingError(
            f"shaper {shaper!r}: resolve_terminal_reward() returned {value!r}; expected None "
            "or a finite number"
        )
    return float(value)


def refuse_rewards(who: str, call: str, rewards: Any, delivery: Delivery) -> None:
    """Raise the error that names what is wrong with a normaliser's rewards."""
    expected = delivery.rewards.shape
    if not isinstance(rewards, np.ndarray) or rewards.dtype.kind not in "fiu":
        raise ShapingError(
            f"{who}: {call} returned {type(rewards).__name__}; expected a float array of "
            f"shape {expected}"
        )
    if rewards.shape != expected:
        raise ShapingError(
            f"{who}: {call} returned shape {rewards.shape}; expected {expected}, one reward per "
            "delivered step"
        )
    bad = np.flatnonzero(~np.isfinite(rewards))
    if bad.size:
        i = int(bad[0])
        raise ShapingError(
            f"{who}: {call} returned {rewards[i]} for a step of sub-environment "
            f"{int(delivery.envs[i])}; rewards handed to a learner must be finite"
        )


def batch_steps(next_obs: ArrayLike | Mapping[str, ArrayLike]) -> int:
    """K, the steps of a batch of observations ``(K, num_envs, ...)`` (or a dict of them)."""
    first: Any = next(iter(next_obs.values()), None) if isinstance(next_obs, Mapping) else next_obs
    return int(np.shape(first)[0]) if np.ndim(first) else 0


def step_payloads(
    payloads: ArrayLike | None, steps: NDArray[np.int64], shape: tuple[int, int]
) -> NDArray[Any]:
    """The payloads of a batch of ``shape`` (K, n): ``payloads`` as given, ``(K, n)``, or
    ``(K,)`` for one payload per step, for every sub-environment; by default each
    sub-environment's step index, counted on from ``steps``."""
    if payloads is None:
        return steps + np.arange(shape[0])[:, None]
    ids = np.asarray(payloads)
    if ids.shape != shape:
        ids = np.broadcast_to(ids.reshape(shape[0], -1), shape)
    return ids


def check_finite(
    signals: Mapping[str, NDArray[np.float64]],
    stepped: NDArray[np.bool_],
    steps: NDArray[np.int64],
) -> None:
    """Refuse NaN or infinity in a step that counts, naming its step and sub-environment.

    Args:
        signals: name to samples, leading shape ``(K, n)``.
        stepped: ``(K, n)`` the steps that count.
        steps: ``(n,)`` each sub-environment's steps before these (for the message).

    Raises:
        SignalValueError: a signal is not finite at a step that counts.
    """
    for name, value in signals.items():
        if math.isfinite(value.sum()):  # one reduction: the common case
            continue
        bad = ~np.isfinite(value).reshape(*stepped.shape, -1).all(axis=-1) & stepped
        if bad.any():
            k, env = (int(i) for i in np.argwhere(bad)[0])
            step = int(steps[env] + stepped[:k, env].sum())
            sample = value[k, env]
            raise SignalValueError(
                f"signal {name!r} is {sample} at step {step} of sub-environment {env} "
                "(steps counted per sub-environment from the recorder's start); signals "
                "must be finite"
            )


def object_array(values: Any, size: int) -> NDArray[np.object_]:
    """One object per sub-environment: a sequence of ``size`` items, or one item for all."""
    if isinstance(values, np.ndarray) and values.dtype != object:
        values = values.tolist() if values.ndim else values.item()
    out = np.empty(size, dtype=object)
    if isinstance(values, Sequence | np.ndarray) and not isinstance(values, str):
        if len(values) != size:
            raise ShapingError(
                f"payloads needs one entry per sub-environment (num_envs={size}), "
                f"received {len(values)}"
            )
        for i, value in enumerate(values):  # element-wise: tuples must stay objects
            out[i] = value
    else:
        out.fill(values)
    return out


def refuse_label(
    who: str, batch: Batch, cells: Any, rewards: Any, back: Any, steps: NDArray[np.int64]
) -> None:
    """Raise the error that names what is wrong with one ``(cells, rewards, back)`` that the
    labeller of ``who`` yielded; ``steps`` counts each sub-environment's recorded steps (for
    the message)."""
    if not isinstance(cells, np.ndarray) or cells.ndim != 1 or cells.dtype.kind not in "iu":
        raise ShapingError(
            f"{who}: label() yielded cells {cells!r}; expected a 1-d integer array of cells"
        )
    if not isinstance(back, int | np.integer) or isinstance(back, bool) or back < 0:
        raise ShapingError(f"{who}: label() yielded back={back!r}; expected an integer >= 0")
    where = ""
    if cells.size and cells.max() < batch.env.size:
        env = int(batch.env[cells[0]])
        step = step_number(batch, int(cells[0]), steps)
        where = f" (first cell: step {step} of sub-environment {env})"
    shape = np.shape(rewards)
    if not isinstance(rewards, np.ndarray) or rewards.dtype.kind not in "fiu":
        kind = type(rewards).__name__
        if isinstance(rewards, np.ndarray):
            kind = f"an array of {rewards.dtype}"
        raise ShapingError(
            f"{who}: label() yielded rewards of type {kind}{where}; expected a float array "
            f"of shape (cells, c) = ({cells.size}, c)"
        )
    if len(shape) != 2 or shape[0] != cells.size or not 1 <= shape[1] <= back + 1:
        raise ShapingError(
            f"{who}: label() yielded rewards of shape {shape} for {cells.size} cells and "
            f"back={back}{where}; expected ({cells.size}, c) with 1 <= c <= back + 1"
        )
    if rewards.dtype.kind != "f":
        raise ShapingError(
            f"{who}: label() yielded rewards of dtype {rewards.dtype}{where}; expected floats"
        )
    if not np.isfinite(rewards).all():
        row, col = (int(i) for i in np.argwhere(~np.isfinite(rewards))[0])
        env = int(batch.env[cells[row]])
        step = step_number(batch, int(cells[row]), steps) - back + col
        raise ShapingError(
            f"{who}: label() gave step {step} of sub-environment {env} the reward "
            f"{rewards[row, col]}; rewards handed to a learner must be finite (steps "
            "counted per sub-environment from the recorder's start)"
        )
    raise ShapingError(
        f"{who}: label() rewarded steps back={back} before a cell{where}, before the start "
        "of its episode or of the stream's last cut (a step is rewarded once, while open)"
    )


def step_number(batch: Batch, cell: int, steps: NDArray[np.int64]) -> int:
    """The step number of a cell's own step, per sub-environment from the start (``steps``:
    each sub-environment's recorded steps)."""
    history = batch.history
    env = int(batch.env[cell])
    behind = int((history.count[env] - 1 - batch.column[cell]) % history.capacity)
    return int(steps[env]) - 1 - behind
