"""Figures of a sweep (matplotlib, headless): robustness map, pass rates, histograms.

Each function takes plain arrays and an optional ``ax`` to draw into, and returns what it
drew (the axes, and the image or scatter where there is a colour bar to make).  Without an
``ax`` a new :class:`matplotlib.figure.Figure` is made, not attached to pyplot: no global
state, no display and no backend selection (``Figure.savefig`` renders PNG with Agg by
itself).  matplotlib is imported inside the functions, so importing this module does not
import it.  :mod:`armlab.batch.summary` puts these together into its PNG files.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "new_figure",
    "plot_heatmap",
    "plot_histogram",
    "plot_metric",
    "plot_pass_rate",
    "plot_scatter",
]


def new_figure(nrows: int = 1, ncols: int = 1, figsize=(6.4, 4.8)) -> tuple[Figure, np.ndarray]:
    """A pyplot-free figure with constrained layout and its ``(nrows, ncols)`` axes."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    return fig, fig.subplots(nrows, ncols, squeeze=False)


def _ax(ax: Axes | None, figsize=(6.4, 4.8)) -> Axes:
    return new_figure(figsize=figsize)[1][0, 0] if ax is None else ax


def _norm(v: np.ndarray):
    """A log colour scale when positive values span more than two decades, else None."""
    from matplotlib.colors import LogNorm

    f = v[np.isfinite(v)]
    if f.size and f.min() > 0 and f.max() / f.min() > 100:
        return LogNorm(f.min(), f.max())
    return None


def plot_metric(
    x: np.ndarray, value: np.ndarray, failed: np.ndarray, *, xlabel: str, ylabel: str,
    ax: Axes | None = None,
) -> Axes:  # fmt: skip
    """A metric against one input: a dot per finished run, a red cross per failed one
    (drawn at the top of the finished values)."""
    ax = _ax(ax)
    x, value, failed = np.asarray(x, float), np.asarray(value, float), np.asarray(failed, bool)
    ax.plot(x[~failed], value[~failed], "o", ms=3, alpha=0.6)
    if failed.any():
        top = np.nanmax(value[~failed]) if np.isfinite(value[~failed]).any() else 1.0
        ax.plot(x[failed], np.full(failed.sum(), top), "rx", label="failed")
        ax.legend()
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(ylabel)
    return ax


def plot_heatmap(
    xs: Sequence[float], ys: Sequence[float], cells: np.ndarray, failed: np.ndarray | None = None,
    *, xlabel: str, ylabel: str, label: str, title: str = "", ax: Axes | None = None,
) -> tuple[Axes, Any]:  # fmt: skip
    """A value per grid cell: ``cells[iy, ix]`` at ``(xs[ix], ys[iy])``, with the value and
    the count of failed runs written in cells when there are at most 150.

    Returns ``(ax, image)``; the colour bar (labelled ``label``) is added to the figure.
    """
    ax = _ax(ax)
    vals = np.asarray(cells, dtype=float)
    im = ax.imshow(vals, origin="lower", aspect="auto", cmap="viridis", norm=_norm(vals))
    ax.figure.colorbar(im, ax=ax, label=label)
    ax.set_xticks(range(len(xs)), [f"{x:g}" for x in xs])
    ax.set_yticks(range(len(ys)), [f"{y:g}" for y in ys])
    bad = np.zeros(vals.shape, int) if failed is None else np.asarray(failed, int)
    if len(xs) * len(ys) <= 150:
        for iy in range(len(ys)):
            for ix in range(len(xs)):
                v = vals[iy, ix]
                txt = f"{v:.3g}" if np.isfinite(v) else ""
                if bad[iy, ix]:
                    txt += f"\n{bad[iy, ix]} failed"
                light = np.isfinite(v) and im.norm(v) > 0.6
                ax.text(ix, iy, txt, ha="center", va="center", fontsize=7,
                        color="k" if light else "w")  # fmt: skip
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title or label)
    return ax, im


def plot_scatter(
    x: np.ndarray, y: np.ndarray, value: np.ndarray, failed: np.ndarray, *, xlabel: str,
    ylabel: str, label: str, ax: Axes | None = None,
) -> tuple[Axes, Any]:  # fmt: skip
    """Finished runs coloured by ``value`` over two inputs, failed runs as red crosses.

    Returns ``(ax, collection)``; the colour bar (labelled ``label``) is added.
    """
    ax = _ax(ax)
    x, y = np.asarray(x, float), np.asarray(y, float)
    value, ok = np.asarray(value, float), ~np.asarray(failed, bool)
    sc = ax.scatter(x[ok], y[ok], c=value[ok], s=12, cmap="viridis", norm=_norm(value[ok]))
    ax.figure.colorbar(sc, ax=ax, label=label)
    if (~ok).any():
        ax.scatter(x[~ok], y[~ok], marker="x", c="r", s=20, label="failed")
        ax.legend()
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(label)
    return ax, sc


def plot_pass_rate(
    x: Sequence[float], rate: Sequence[float], low: Sequence[float], high: Sequence[float],
    *, xlabel: str, overall: tuple[float, float, str] | None = None, ax: Axes | None = None,
) -> Axes:  # fmt: skip
    """Pass rate per value (or bin) of an input with its confidence interval
    ``[low, high]``; ``overall = (low, high, label)`` shades the interval of all runs.
    With no ``x`` (an empty sequence) and ``overall``, one bar for all runs."""
    ax = _ax(ax, (4.0, 3.6))
    rate, low, high = (np.asarray(a, dtype=float) for a in (rate, low, high))
    err = [np.maximum(0.0, rate - low), np.maximum(0.0, high - rate)]
    err = [np.nan_to_num(e) for e in err]
    if len(x):
        ax.errorbar(list(x), rate, yerr=err, fmt="o-", capsize=4)
        ax.set_xlabel(xlabel)
        if overall is not None:
            ax.axhspan(overall[0], overall[1], color="0.85", zorder=0, label=overall[2])
            ax.legend(fontsize=8)
    else:
        ax.bar([0], rate, yerr=err, capsize=6)
        ax.set_xticks([0], [xlabel or "all runs"])
    ax.set_ylim(-0.03, 1.03)
    ax.set_ylabel("pass rate (Wilson 95 % CI)")
    return ax


def plot_histogram(
    values: np.ndarray, *, xlabel: str, bound: float | None = None, ax: Axes | None = None
) -> Axes:
    """Histogram of the finite ``values`` (log bins when they span more than three
    decades), with the success bound as a dashed line."""
    ax = _ax(ax, (4.6, 3.2))
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size:
        nb = min(40, max(5, int(np.sqrt(v.size)) + 1))
        if v.min() > 0 and v.max() / v.min() > 1e3:
            ax.hist(v, bins=np.geomspace(v.min(), v.max(), nb + 1))
            ax.set_xscale("log")
        else:
            ax.hist(v, bins=nb)
    if bound is not None:
        ax.axvline(bound, color="r", ls="--", label=f"bound {bound:g}")
        ax.legend(fontsize=8)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("runs")
    return ax
