"""Figures of a tune study (matplotlib, headless): convergence, Pareto front, importances.

Each function takes plain arrays and returns a :class:`matplotlib.figure.Figure` not
attached to pyplot (no global state, no display; ``Figure.savefig`` renders with Agg).
matplotlib is imported inside the functions.  :mod:`armlab.tune.report` writes them.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

__all__ = ["plot_convergence", "plot_importances", "plot_pareto"]


def _figure(nrows: int = 1, ncols: int = 1, figsize=(6.4, 4.2)):
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    return fig, fig.subplots(nrows, ncols, squeeze=False)


def plot_convergence(number: np.ndarray, values: np.ndarray, feasible: np.ndarray,
                     labels: Sequence[str], validation: Sequence[float] | None = None,
                     ) -> Figure:  # fmt: skip
    """Each objective per trial (dots: feasible, grey crosses: infeasible) and the best
    feasible value so far (line); the held-out value of the best trial as a dashed line.

    Parameters
    ----------
    number : (n,) int -- trial numbers.
    values : (n, m) -- objective values (``inf`` where a run did not finish).
    feasible : (n,) bool -- the trials that met every constraint.
    labels : m names of the objectives.
    validation : m held-out values of the best trial, or None.
    """
    values = np.asarray(values, dtype=float).reshape(len(number), -1)
    m = values.shape[1]
    fig, axes = _figure(m, 1, figsize=(6.4, 2.8 * m + 0.6))
    order = np.argsort(number)
    x = np.asarray(number)[order]
    feas = np.asarray(feasible, dtype=bool)[order]
    for k in range(m):
        ax = axes[k, 0]
        v = values[order, k]
        fin = np.isfinite(v)
        ax.scatter(x[feas & fin], v[feas & fin], s=10, color="C0", label="feasible trial")
        if np.any(~feas & fin):
            ax.scatter(x[~feas & fin], v[~feas & fin], s=14, marker="x", color="0.6",
                       label="infeasible trial")  # fmt: skip
        best = np.minimum.accumulate(np.where(feas & fin, v, np.inf))
        ok = np.isfinite(best)
        ax.step(x[ok], best[ok], where="post", color="C3", label="best feasible so far")
        if validation is not None and np.isfinite(validation[k]):
            ax.axhline(validation[k], color="C2", ls="--", label="best, held-out ensemble")
        pos = v[fin]
        if pos.size and pos.min() > 0 and pos.max() / pos.min() > 100:
            ax.set_yscale("log")
        ax.set_ylabel(labels[k])
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("trial")
    axes[0, 0].legend(loc="upper right", fontsize="small")
    axes[0, 0].set_title("convergence")
    return fig


def plot_pareto(values: np.ndarray, front: np.ndarray, feasible: np.ndarray,
                labels: Sequence[str]) -> Figure:  # fmt: skip
    """Pairwise scatter of the objectives: every feasible trial, the Pareto front in red
    (joined in order of the first objective of each pair)."""
    values = np.asarray(values, dtype=float)
    m = values.shape[1]
    pairs = [(i, j) for i in range(m) for j in range(i + 1, m)]
    fig, axes = _figure(1, len(pairs), figsize=(4.6 * len(pairs), 4.2))
    feas = np.asarray(feasible, dtype=bool) & np.all(np.isfinite(values), axis=1)
    fr = np.asarray(front, dtype=bool)
    for ax, (i, j) in zip(axes[0], pairs, strict=True):
        ax.scatter(values[feas, i], values[feas, j], s=10, color="0.6", label="feasible trial")
        o = np.argsort(values[fr, i])
        ax.plot(values[fr, i][o], values[fr, j][o], "o-", color="C3", ms=4, label="Pareto front")
        ax.set_xlabel(labels[i])
        ax.set_ylabel(labels[j])
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize="small")
    return fig


def plot_importances(names: Sequence[str], importance: Sequence[float], title: str) -> Figure:
    """Horizontal bars of the parameter importances (largest at the top)."""
    imp = np.asarray(importance, dtype=float)
    o = np.argsort(imp)
    fig, axes = _figure(1, 1, figsize=(6.4, 0.4 * len(names) + 1.4))
    ax = axes[0, 0]
    ax.barh(np.asarray(names, dtype=object)[o], imp[o], color="C0")
    ax.set_xlabel("importance (share)")
    ax.set_title(title)
    ax.grid(True, axis="x", alpha=0.3)
    return fig
