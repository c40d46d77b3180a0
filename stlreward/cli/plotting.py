"""Figures of signals and their robustness (matplotlib, headless)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from stlreward.experiments.plotting import pyplot

__all__ = ["plot_robustness", "supported_formats"]


def supported_formats() -> set[str]:
    """The file extensions matplotlib's headless backend writes (png, pdf, svg, ...).

    Raises:
        DependencyNotInstalled: matplotlib is missing.
    """
    pyplot()  # matplotlib on its headless backend, or the error naming the extra
    from matplotlib.backend_bases import FigureCanvasBase

    return set(FigureCanvasBase.get_supported_filetypes())


def plot_robustness(
    path: str | Path,
    signals: Mapping[str, NDArray[np.float64]],
    curves: Sequence[tuple[str, NDArray[np.float64]]],
    dt: float,
    title: str,
    time: NDArray[np.float64] | None = None,
    panel_titles: Sequence[str] | None = None,
) -> Path:
    """Signals in the top panel, one robustness curve per panel below; saved as PNG.

    Args:
        path: output file.
        signals: name to samples (T,) or (T, k).
        curves: (label, values of shape (T,)) per robustness panel.
        dt: sampling period, for the time axis where ``time`` is not given.
        title: figure title (the spec).
        time: the samples' times (a trace's time column), shape (T,).
        panel_titles: a title above each robustness panel (e.g. its sub-formula), one per curve.
    """
    plt = pyplot()

    fig, axes = plt.subplots(1 + len(curves), 1, sharex=True, figsize=(8, 2.2 * (1 + len(curves))))

    def axis_of(values: NDArray[np.float64]) -> NDArray[np.float64]:
        axis: NDArray[np.float64] = (
            np.asarray(time, dtype=np.float64)
            if time is not None
            else np.arange(values.shape[0], dtype=np.float64) * float(dt)
        )
        return axis

    for name, values in signals.items():
        if values.ndim == 1:
            axes[0].plot(axis_of(values), values, label=name)
        else:
            for k in range(values.shape[1]):
                axes[0].plot(axis_of(values), values[:, k], label=f"{name}[{k}]")
    axes[0].set_ylabel("signals")
    axes[0].legend(loc="upper right", fontsize="small", ncol=4)
    for i, (axis, (label, values)) in enumerate(zip(axes[1:], curves, strict=True)):
        finite = np.where(np.isfinite(values), values, np.nan)
        axis.step(axis_of(values), finite, where="post", color="tab:red")
        axis.axhline(0.0, color="grey", linewidth=0.8)
        axis.set_ylabel(label, fontsize="small")
        if panel_titles is not None:
            axis.set_title(panel_titles[i], fontsize="small", loc="left")
    axes[-1].set_xlabel("time")
    fig.suptitle(title, fontsize="medium")
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
