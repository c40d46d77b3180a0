"""Online monitoring: :class:`Monitor` takes one sample per step and returns robustness as it
becomes known, equal to the offline :func:`stlreward.robustness` of the same trace.

Depends on :mod:`stlreward.semantics` and :mod:`stlreward.logic`; imports no RL library.

Example:
    >>> import numpy as np, stlreward as sr
    >>> monitor = sr.Monitor("historically[0:3](x < 0.5)", num_envs=2)
    >>> monitor.update({"x": np.array([0.1, 0.7])})
    array([ 0.4, -0.2])
"""

from stlreward.monitor.monitor import Monitor

__all__ = ["Monitor"]
