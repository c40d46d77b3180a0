"""matplotlib, where a figure is drawn: an extra (``pip install 'stlreward[plot]'``), not a
dependency of the package, whose parser, semantics and shapers need NumPy only."""

from __future__ import annotations

from types import ModuleType

from stlreward.errors import DependencyNotInstalled

__all__ = ["PLOT_EXTRA", "pyplot"]

PLOT_EXTRA = "pip install 'stlreward[plot]'"
"""How to install what drawing figures needs."""


def pyplot() -> ModuleType:
    """``matplotlib.pyplot`` on the headless backend (files only: no display on servers and CI).

    Raises:
        DependencyNotInstalled: matplotlib is not installed (the message names the extra).
    """
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise DependencyNotInstalled(f"drawing figures needs matplotlib: {PLOT_EXTRA}") from None
    return plt
