"""The online monitor: one sample per step in, the robustness of a step out, as soon as it is known.

A past-time formula's value at step t is known when the sample of t arrives; a bounded-future
formula's value at t once the samples up to t + horizon have. :class:`Monitor` keeps, per
sub-formula, only what later values need (sliding-window aggregates, delay lines), so an update
costs the same whatever the intervals' widths, and its values equal the offline
:func:`stlreward.robustness` of the same trace.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stlreward.errors import (
    FormulaError,
    MissingSignalError,
    SignalShapeError,
    SignalValueError,
    UsageError,
)
from stlreward.logic import Formula
from stlreward.monitor._compiled import Compiled, compilable
from stlreward.monitor._expressions import NotFinite
from stlreward.monitor._graph import Graph, build
from stlreward.monitor._kernels import _CLASSICAL_TYPE, Kernel
from stlreward.semantics import Algebra, compile_formula
from stlreward.semantics._inputs import as_real

__all__ = ["Monitor"]


class Monitor:
    """Robustness of an STL formula, one step at a time, for one env or a batch of envs.

    After the n-th :meth:`update` (since the last reset) the monitor returns the robustness of
    step ``n - 1 - delay`` of the trace, and NaN while that step does not exist yet
    (``n <= delay``). That value is exactly what :func:`stlreward.robustness` gives at that step
    of the same trace (to rounding where a semantics sums over a window): every sample the step's
    value reads has arrived by then.

    Args:
        spec: a formula or its text. Every operator of the discrete-time language is accepted,
            with bounded future intervals: a future operator without a bound (``always(x > 0)``,
            ``eventually``, ``until``) has no value at any step until the trace ends, so it
            cannot be monitored online (evaluate it offline, or bound it: ``always[0:100]``).
            Past operators may be unbounded (``historically(x > 0)``).
        semantics: ``"classical"``, ``"filtering"``, ``"smooth"``, ``"agm"``, ``"cumulative"``
            or an :class:`~stlreward.semantics.Algebra`, as in :func:`stlreward.robustness`.
        dt: sampling period; an interval ``[a, b]`` covers steps ``a/dt … b/dt``.
        num_envs: the batch size N. None (default): decided by the first sample, a number per
            scalar signal for one env (the updates return floats), an array of shape ``(N,)``
            for N envs (the updates return arrays); a given N always means arrays.

    Attributes:
        formula: the monitored formula.
        algebra: the semantics.
        dt: the sampling period.
        delay: steps between a sample and the step whose value it completes: 0 for a past-time
            formula, the formula's future horizon in steps otherwise.
        signals: the names of the signals a sample must hold.

    Raises:
        STLSyntaxError, FormulaError, IntervalError, SemanticsError: as
            :func:`stlreward.compile_formula` does for the same arguments; FormulaError for an
            unbounded future operator; SemanticsError where the semantics has no streaming form
            of an operator (see docs/monitor.md).

    Example:
        >>> import stlreward as sr
        >>> monitor = sr.Monitor("always[0:2](x < 0.5)")
        >>> monitor.delay
        2
        >>> [monitor.update({"x": x}) for x in (0.1, 0.2, 0.3, 0.0)]
        [nan, nan, 0.2, 0.2]
    """

    # One env under classical robustness runs a generated update (monitor/_compiled.py); the
    # tests turn this off on an instance to compare it with the general path.
    _COMPILE = True

    def __init__(
        self,
        spec: Formula | str,
        semantics: str | Algebra = "classical",
        dt: float = 1.0,
        *,
        num_envs: int | None = None,
    ) -> None:
        plan = compile_formula(spec, semantics, dt)
        if plan.horizon is None:
            raise FormulaError(
                f"'{plan.formula}' reads to the end of the trace (an always, eventually or until "
                "without an upper bound), so no step's value is known before the trace ends: "
                "bound the interval (e.g. always[0:100]) to monitor it online, or evaluate the "
                "whole trace with stlreward.robustness"
            )
        if num_envs is not None and (
            isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1
        ):
            raise UsageError(f"num_envs must be a positive integer or None, received {num_envs!r}")
        self.formula: Formula = plan.formula
        self.algebra: Algebra = plan.algebra
        self.dt: float = plan.dt
        self.delay: int = plan.horizon
        self.signals: tuple[str, ...] = plan.signals
        self._vectors = plan.vectors
        self._num_envs = num_envs
        self._graph: Graph | None = None
        self._compiled: Compiled | None = None
        self._size: int | None = None
        self._n: Any = 0
        self._least = 0  # the fewest updates since a reset over the envs (a Python int)
        self._started = False
        self._one_array = False
        # Built once now so that an operator without a streaming form is refused at once.
        self._make_graph(num_envs if num_envs is not None else 1)
        if num_envs is not None:
            self._start(num_envs)

    # -- public API -----------------------------------------------------------------------------
    @property
    def num_envs(self) -> int | None:
        """The batch size N; None for one env (floats), or before the first sample decides."""
        return self._size

    @property
    def steps(self) -> int | NDArray[np.int64]:
        """Updates since the last reset: an int for one env, an array of N for a batch."""
        if self._compiled is not None:
            return self._compiled.steps
        return self._n if isinstance(self._n, int) else self._n.copy()

    def update(self, sample: Mapping[str, ArrayLike]) -> Any:
        """Take the next sample of every signal; return the value of step ``n - 1 - delay``.

        Args:
            sample: each name in :attr:`signals` mapped to a number (one env) or an array of
                shape ``(N,)`` (N envs); a vector signal to shape ``(k,)`` or ``(N, k)``.
                Other entries are ignored.

        Returns:
            A float for one env, an array of shape ``(N,)`` for N envs; NaN where the step does
            not exist yet.

        Raises:
            MissingSignalError: a signal is missing from the sample.
            SignalShapeError: a value's shape does not fit (naming the signal and the step).
            SignalValueError: a value is NaN, infinite or not a number, or an expression of the
                formula is not finite there (naming it, the step and the env).

        A sample that raises changes nothing: the monitor is as it was before the call.
        """
        if not self._started:
            self._start(self._infer(sample))
        if self._compiled is not None:  # a caller holding the method from before it compiled
            return self._compiled.update(sample)
        graph = self._graph
        assert graph is not None
        if self._size is None:
            inputs = self._read_one(sample, self._n)
        else:
            inputs = self._read_batch(sample)
        n = self._n + 1
        registers: list[Any] = [inputs, *graph.blank]
        try:
            for index, node in graph.pure:
                registers[index] = node.step(registers, n)
        except NotFinite as error:
            raise SignalValueError(self._not_finite(error, self._n)) from None
        except SignalShapeError as error:
            raise SignalShapeError(f"{error} (at step {self._step_text()})") from None
        least = self._least + 1
        # The nodes skip their per-env checks of early steps once every env is past them.
        graph.kernel.least = least
        for index, node in graph.stateful:
            registers[index] = node.step(registers, n)
        self._n = n
        self._least = least
        value = registers[graph.root]
        if self._size is None:
            if n <= self.delay:
                return math.nan
            return float(value[0]) if self._one_array else float(value)
        if least > self.delay:  # every env's step exists: a copy (the windows keep value)
            return np.array(value, dtype=np.float64)
        return np.where(n > self.delay, np.real(value), math.nan)

    def reset(self, mask: ArrayLike | None = None) -> None:
        """Start new traces: for every env, or for those where ``mask`` is true.

        Args:
            mask: None (every env), or booleans of shape ``(N,)`` for a batch.

        Raises:
            UsageError: ``mask`` is not booleans of the batch's shape.
        """
        if not self._started or self._size is None:
            if mask is not None and not _all_true(mask):
                raise UsageError(
                    "a monitor of one env resets as a whole: call reset() (a mask is for a batch)"
                )
            if self._compiled is not None:
                self._compiled.reset()
            elif self._started:
                self._graph.reset(None)  # type: ignore[union-attr]
            self._n = 0
            self._least = 0
            return
        assert self._graph is not None
        if mask is None:
            self._graph.reset(None)
            self._n = np.zeros(self._size, dtype=np.int64)
            self._least = 0
            return
        boolean = np.asarray(mask)
        if boolean.dtype != np.bool_ or boolean.shape != (self._size,):
            raise UsageError(
                f"reset's mask must be booleans of shape ({self._size},), received "
                f"{boolean.dtype} of shape {boolean.shape}"
            )
        if boolean.all():
            self._graph.reset(None)
        elif boolean.any():
            self._graph.reset(boolean)
        self._n = np.where(boolean, 0, self._n)
        self._least = int(self._n.min())

    def __repr__(self) -> str:
        envs = "" if self._size is None else f", num_envs={self._size}"
        return f"Monitor('{self.formula}', semantics={self.algebra.name!r}, dt={self.dt:g}{envs})"

    # -- checkpoints ----------------------------------------------------------------------------
    def __getstate__(self) -> dict[str, Any]:
        if self._compiled is not None:  # the generated function is rebuilt on load
            return {
                "formula": self.formula,
                "algebra": self.algebra,
                "dt": self.dt,
                "num_envs": self._num_envs,
                "size": None,
                "started": True,
                "n": self._compiled.steps,
                "compiled": self._compiled.state(),
            }
        return {
            "formula": self.formula,
            "algebra": self.algebra,
            "dt": self.dt,
            "num_envs": self._num_envs,
            "size": self._size,
            "started": self._started,
            "n": self._n,
            "nodes": self._graph.state() if self._started and self._graph else None,
        }

    def __setstate__(self, state: dict[str, Any]) -> None:
        Monitor.__init__(self, state["formula"], state["algebra"], state["dt"])
        self._num_envs = state["num_envs"]
        if state["started"]:
            self._start(state["size"])
            assert self._graph is not None
            if self._compiled is not None:
                self._compiled.restore(state["compiled"])
            else:
                self._graph.restore(state["nodes"])
        self._n = state["n"]
        self._least = self._n if isinstance(self._n, int) else int(np.min(self._n, initial=0))

    def __copy__(self) -> Monitor:
        # A shallow copy would share the windows; a copy of a monitor is a checkpoint.
        return copy.deepcopy(self)

    # -- internals ------------------------------------------------------------------------------
    def _make_graph(self, size: int | None) -> Graph:
        scalar = size is None
        kernel = Kernel(self.algebra, None if scalar else size)
        return build(self.formula, kernel, self.dt, self.signals, self._vectors)

    def _start(self, size: int | None) -> None:
        if size is None and type(self.algebra) is not _CLASSICAL_TYPE:
            # floats are classical's fast path; other semantics run on arrays of one env
            self._graph = self._make_graph(1)
            self._size = None
            self._one_array = True
        else:
            self._graph = self._make_graph(size)
            self._size = size
            self._one_array = False
            if size is None and self._COMPILE and compilable(self._graph):
                self._compiled = Compiled(self._graph, self._read_one, _number, self._failure)
                # the instance's update is the generated function itself: no method call, no
                # attribute lookup between the caller and the formula's code
                self.update = self._compiled.update  # type: ignore[method-assign, assignment]
        self._started = True
        self._n = 0 if size is None else np.zeros(size, dtype=np.int64)
        self._least = 0

    def _infer(self, sample: Mapping[str, ArrayLike]) -> int | None:
        if self._num_envs is not None:
            return self._num_envs
        for name in self.signals:
            value = _get(sample, name, "0")
            rank = np.ndim(value) - (1 if name in self._vectors else 0)
            if rank == 0:
                return None
            if rank == 1:
                return int(np.shape(value)[0])
            raise SignalShapeError(
                f"signal {name!r}: a sample is a number for one env or shape (N,) for N envs "
                f"({'(k,) or (N, k) for a vector signal' if name in self._vectors else ''}); "
                f"received shape {np.shape(value)}"
            )
        return None

    def _step_text(self) -> str:
        return str(self._n) if isinstance(self._n, int) else f"{self._n.tolist()} of the envs"

    def _read_one(self, sample: Mapping[str, ArrayLike], step: int) -> tuple[Any, ...]:
        values: list[Any] = []
        for name in self.signals:
            value = _get(sample, name, step)
            if name in self._vectors:
                array = as_real(name, value, step)
                if array.ndim != 1:
                    raise SignalShapeError(
                        f"signal {name!r} is a vector: its sample of step {step} needs shape "
                        f"(k,); received shape {array.shape}"
                    )
                if not np.isfinite(array).all():
                    bad = int(np.argwhere(~np.isfinite(array))[0][0])
                    raise SignalValueError(
                        f"signal {name!r} has {array[bad]} at step {step}, component {bad}"
                    )
                values.append(array[None] if self._one_array else array)
                continue
            if type(value) is not float:
                value = _as_number(name, value, step)
            if value - value != 0.0:  # NaN or infinite
                raise SignalValueError(f"signal {name!r} has {value} at step {step}")
            values.append(np.array([value]) if self._one_array else value)
        return tuple(values)

    def _read_batch(self, sample: Mapping[str, ArrayLike]) -> tuple[Any, ...]:
        size = self._size
        values: list[Any] = []
        for name in self.signals:
            try:
                value = sample[name]
            except (KeyError, TypeError):
                value = _get(sample, name, self._step_text())
            if type(value) is np.ndarray and value.dtype == np.float64:
                array = value
            else:
                array = as_real(name, value, self._step_text())
            vector = name in self._vectors
            if array.shape[:1] != (size,) or array.ndim != (2 if vector else 1):
                expected = f"({size}, k)" if vector else f"({size},)"
                raise SignalShapeError(
                    f"signal {name!r}: a sample of {size} envs needs shape {expected}; received "
                    f"shape {array.shape} (at step {self._step_text()})"
                )
            # One reduction: a sum is finite where every value is (a NaN or an infinity stays
            # in it); where it is not, the exact check below (a sum can overflow, and NumPy then
            # warns once; np.errstate around every update would cost more than the check).
            if math.isfinite(np.add.reduce(array, axis=None)):
                values.append(array)
                continue
            finite = np.isfinite(array)
            if not finite.all():
                where = tuple(int(i) for i in np.argwhere(~finite)[0])
                env = where[0]
                raise SignalValueError(
                    f"signal {name!r} has {array[where]} in env {env} at step {int(self._n[env])}"
                    + (f", component {where[1]}" if vector else "")
                )
            values.append(array)
        return tuple(values)

    def _failure(self, error: NotFinite, step: int) -> SignalValueError:
        return SignalValueError(self._not_finite(error, step))

    def _not_finite(self, error: NotFinite, step: Any) -> str:
        values = np.asarray(error.values)
        where = ""
        if self._size is not None:
            env = int(np.argwhere(~np.isfinite(values))[0][0])
            where = f" in env {env} at step {int(self._n[env])}"
        else:
            where = f" at step {step}"
        return (
            f"'{error.node}' is not a finite number{where} (division by zero, overflow, or a "
            "value outside the function's domain)"
        )


def _get(sample: Mapping[str, ArrayLike], name: str, step: Any) -> Any:
    try:
        return sample[name]
    except KeyError:
        given = ", ".join(repr(key) for key in sample.keys()) or "none"
        raise MissingSignalError(
            f"the formula uses signal {name!r}, which the sample of step {step} does not hold "
            f"(given: {given})"
        ) from None
    except TypeError:
        raise SignalValueError(
            f"a sample maps signal names to values, received {type(sample).__name__}"
        ) from None


def _number(value: Any, name: str, step: int) -> float:
    """One env's sample of a scalar signal as a float (NumPy's float64 at once), or the error."""
    if type(value) is np.float64:
        return float(value)
    return _as_number(name, value, step)


def _as_number(name: str, value: Any, step: Any) -> float:
    array = as_real(name, value, step)
    if array.ndim:
        raise SignalShapeError(
            f"signal {name!r}: a sample of one env is a number; received shape {array.shape} at "
            f"step {step} (give num_envs= or arrays of shape (N,) from the first sample on for "
            "a batch)"
        )
    return float(array)


def _all_true(mask: ArrayLike) -> bool:
    array = np.asarray(mask)
    return bool(array.dtype == np.bool_ and array.size == 1 and array.all())
