"""stlreward: Signal Temporal Logic specifications as rewards for reinforcement learning.

Example:
    >>> import numpy as np, stlreward as sr
    >>> x, y = sr.signals("x y")
    >>> phi = sr.G((x < 0.5) & sr.F(y > 0.1, interval=(0, 10)))
    >>> phi == sr.parse("always((x < 0.5) and eventually[0:10](y > 0.1))")
    True
    >>> rho = sr.robustness(phi, {"x": np.zeros(20), "y": np.ones(20)})
    >>> rho.shape, float(rho[0])
    ((20,), 0.5)

Importing this package imports NumPy only; Gymnasium and torch come with
:mod:`stlreward.envs` and the learner integrations.
"""

from stlreward import errors
from stlreward.errors import STLError
from stlreward.logic import (
    F,
    Formula,
    G,
    H,
    Interval,
    O,
    S,
    Signal,
    U,
    always,
    eventually,
    norm,
    parse,
    signal,
    signals,
    until,
)
from stlreward.monitor import Monitor
from stlreward.semantics import (
    AGM,
    CLASSICAL,
    FILTERING,
    Algebra,
    Cumulative,
    Explanation,
    Filtering,
    Plan,
    Smooth,
    compile_formula,
    explain,
    robustness,
)
from stlreward.shaping import (
    BHNR,
    EnvReward,
    EpisodeRobustness,
    PartialSignalRecorder,
    PastWindowRobustness,
    SignalMap,
)

__version__ = "0.1.0"

__all__ = [
    "AGM",
    "CLASSICAL",
    "FILTERING",
    "Algebra",
    "BHNR",
    "Cumulative",
    "EnvReward",
    "EpisodeRobustness",
    "Explanation",
    "F",
    "Filtering",
    "Formula",
    "G",
    "H",
    "Interval",
    "Monitor",
    "O",
    "PartialSignalRecorder",
    "PastWindowRobustness",
    "Plan",
    "S",
    "STLError",
    "Signal",
    "SignalMap",
    "Smooth",
    "U",
    "always",
    "compile_formula",
    "errors",
    "eventually",
    "explain",
    "norm",
    "parse",
    "robustness",
    "signal",
    "signals",
    "until",
]
