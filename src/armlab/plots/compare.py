"""The overlay figure of ``armlab compare``: every controller's errors and torques on one page.

Drawn on a ``matplotlib.figure.Figure`` (no pyplot, no backend switch), like the other
figures of :mod:`armlab.plots`.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

    from armlab.sim.result import SimulationResult

__all__ = ["overlay_figure", "plot_overlay"]


def overlay_figure(
    results: Mapping[str, SimulationResult], title: str, *, max_points: int = 4000
) -> Figure:
    """Errors (log scale, rad) and torques (N m) of several results, one colour each.

    Parameters
    ----------
    results : mapping of str to SimulationResult
        The runs by controller name, drawn in this order.
    title : str
        The scenario's name, for the figure title.
    max_points : int
        Each curve is thinned to at most about this many points.

    Returns
    -------
    matplotlib.figure.Figure
        2 x 2 axes: ``|e_j|`` (top) and ``tau_j`` (bottom) for joints 1, 2; the torque axes
        are clipped to the 0.5-99.5 % range of all torques after 0.5 s.
    """
    import matplotlib
    from matplotlib.figure import Figure

    fig = Figure(figsize=(13, 8))
    axes = fig.subplots(2, 2, sharex=True)
    cmap = matplotlib.colormaps["tab20"]
    pooled = []
    for k, (name, res) in enumerate(results.items()):
        step = max(1, res.t.size // max_points)
        t = res.t[::step]
        e = np.abs(res.error[::step])
        tau = res.tau[::step]
        pooled.append(res.tau[res.t >= min(0.5, res.t[-1] / 4)])
        for j in range(2):
            axes[0, j].semilogy(t, np.maximum(e[:, j], 1e-9), lw=0.9, color=cmap(k % 20),
                                label=name)  # fmt: skip
            axes[1, j].plot(t, tau[:, j], lw=0.9, color=cmap(k % 20), label=name)
    allt = np.concatenate(pooled) if pooled else np.zeros((1, 2))
    for j in range(2):
        axes[0, j].set_ylabel(f"|e{j + 1}| (rad)")
        axes[0, j].set_ylim(1e-9, None)
        axes[1, j].set_ylabel(f"tau{j + 1} (N m)")
        axes[1, j].set_xlabel("t (s)")
        lo, hi = np.percentile(allt[:, j], [0.5, 99.5])
        pad = 0.15 * max(hi - lo, 1.0)
        axes[1, j].set_ylim(lo - pad, hi + pad)
        for a in axes[:, j]:
            a.grid(True, alpha=0.3)
    axes[0, 1].legend(fontsize=7, ncol=2, loc="upper right")
    fig.suptitle(f"{title}: errors and torques (torque axes clipped to the 0.5-99.5 % range "
                 "after 0.5 s)")  # fmt: skip
    fig.tight_layout()
    return fig


def plot_overlay(
    results: Mapping[str, SimulationResult], title: str, path: str | Path, *,
    max_points: int = 4000,
) -> Path:  # fmt: skip
    """Draw :func:`overlay_figure` and save it as PNG (90 dpi) to ``path``; returns ``path``."""
    fig = overlay_figure(results, title, max_points=max_points)
    fig.savefig(path, dpi=90, format="png")
    return Path(path)
