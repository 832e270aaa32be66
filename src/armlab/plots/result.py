"""Figures of one :class:`~armlab.sim.SimulationResult` (matplotlib, headless).

* :func:`plot_result` -- the overview behind ``SimulationResult.plot()``: angles against
  the reference, errors, torques and sliding variables, one column per joint;
* :func:`plot_angles` -- joint angles against the reference (thesis figs. 6.5, 6.8, 6.10...);
* :func:`plot_torques` -- actuator torques (thesis figs. 6.6, 6.7, 6.9, 6.12...).

Long series are drawn through a min/max envelope per pixel column (:func:`envelope`), so a
chattering torque at 10 kHz keeps its band while a 20 s run draws in a fraction of a second.
matplotlib is imported inside the functions; figures are :class:`matplotlib.figure.Figure`
objects not attached to pyplot (no global state, safe in threads).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

    from armlab.sim.result import SimulationResult

__all__ = ["envelope", "plot_angles", "plot_result", "plot_torques"]

#: Series longer than this are drawn through :func:`envelope`.
MAX_POINTS = 4000


def envelope(
    t: np.ndarray, y: np.ndarray, buckets: int = MAX_POINTS // 2
) -> tuple[np.ndarray, np.ndarray]:
    """Min/max envelope of ``y(t)`` in ``buckets`` equal chunks, as a drawable polyline.

    Returns ``(t2, y2)`` with two points (min then max, or max then min, in time order) per
    chunk; a series of at most ``2 * buckets`` points is returned unchanged.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    n = t.size
    if n <= 2 * buckets:
        return t, y
    size = n // buckets
    m = size * buckets
    yb = y[:m].reshape(buckets, size)
    i_min = np.argmin(yb, axis=1)
    i_max = np.argmax(yb, axis=1)
    first = np.minimum(i_min, i_max)
    second = np.maximum(i_min, i_max)
    base = np.arange(buckets) * size
    idx = np.empty(2 * buckets, dtype=np.int64)
    idx[0::2] = base + first
    idx[1::2] = base + second
    if m < n:
        idx = np.concatenate([idx, [n - 1]])
    return t[idx], y[idx]


def _line(ax, t, y, *args, **kw):
    tt, yy = envelope(t, y)
    return ax.plot(tt, yy, *args, **kw)


def _angle(x: np.ndarray, degrees: bool) -> np.ndarray:
    return np.degrees(x) if degrees else x


def _unit(degrees: bool, rate: bool = False) -> str:
    if rate:
        return "deg/s" if degrees else "rad/s"
    return "deg" if degrees else "rad"


def _title(result: SimulationResult) -> str:
    name = result.info.get("scenario")
    ctrl = result.info.get("controller", {})
    parts = [str(name)] if name else []
    if ctrl:
        kind = ctrl.get("type", "")
        extra = f", {ctrl['switch']}" if "switch" in ctrl else ""
        parts.append(f"{kind}{extra}")
    rate = result.info.get("control_rate")
    if rate:
        parts.append(f"control {rate / 1e3:g} kHz")
    return " - ".join(parts)


def _figure(nrows: int, ncols: int, figsize, sharex: bool = True, fixed: bool = False):
    """A figure of ``nrows`` x ``ncols`` axes; ``fixed`` places them by fixed margins
    instead of matplotlib's constrained layout (which is most of a save's time)."""
    from matplotlib.figure import Figure

    if not fixed:
        fig = Figure(figsize=figsize, layout="constrained")
        return fig, fig.subplots(nrows, ncols, sharex=sharex, squeeze=False)
    fig = Figure(figsize=figsize)
    grid = {"left": 0.08, "right": 0.98, "bottom": 0.06, "top": 0.93, "hspace": 0.3,
            "wspace": 0.22}  # fmt: skip
    return fig, fig.subplots(nrows, ncols, sharex=sharex, squeeze=False, gridspec_kw=grid)


def plot_result(result: SimulationResult, degrees: bool = True) -> Figure:
    """Overview of one run: a column per joint, rows angle / error / torque / sliding variable.

    Parameters
    ----------
    result : SimulationResult
        The run.
    degrees : bool
        Angles and errors in degrees (as the thesis plots them) instead of radians.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = _figure(4, 2, (11.0, 9.0), fixed=True)
    t = result.t
    phi = np.asarray(result.info.get("boundary", [np.nan, np.nan]), dtype=float)
    u = _unit(degrees)
    for j in range(2):
        a = ax[0, j]
        _line(a, t, _angle(result.q_ref[:, j], degrees), "k--", lw=1.0, label="reference")
        _line(a, t, _angle(result.q[:, j], degrees), color=f"C{j}", lw=1.2, label=f"$q_{j + 1}$")
        a.set_ylabel(f"$q_{j + 1}$ ({u})")
        a.legend(fontsize="small", loc="upper right")
        a.set_title(f"joint {j + 1}")
        a = ax[1, j]
        _line(a, t, _angle(result.error[:, j], degrees), color=f"C{j}", lw=1.0)
        a.axhline(0.0, color="0.6", lw=0.8, zorder=0)
        a.set_ylabel(rf"error $e_{j + 1}$ ({u})")
        a = ax[2, j]
        _line(a, t, result.tau[:, j], color=f"C{j}", lw=0.8, label=rf"$\tau_{j + 1}$")
        if np.any(result.disturbance[:, j] != 0):
            _line(a, t, result.disturbance[:, j], color="0.5", lw=0.8, label=f"$d_{j + 1}$")
            a.legend(fontsize="small", loc="upper right")
        a.set_ylabel(rf"torque $\tau_{j + 1}$ (N m)")
        a = ax[3, j]
        s = result.s[:, j]
        if np.all(np.isnan(s)):
            a.text(0.5, 0.5, "no sliding variable", ha="center", va="center",
                   transform=a.transAxes, color="0.4")  # fmt: skip
        else:
            if np.isfinite(phi[j]):
                a.axhspan(-phi[j], phi[j], color="0.9", zorder=0,
                          label=rf"$|s| \leq \phi$ = {phi[j]:g}")  # fmt: skip
                a.legend(fontsize="small", loc="upper right")
            _line(a, t, s, color=f"C{j}", lw=0.8)
        a.set_ylabel(f"$s_{j + 1}$ (rad/s)")
        a.set_xlabel("time $t$ (s)")
    fig.suptitle(_title(result))
    return fig


def plot_angles(
    result: SimulationResult,
    joints: Sequence[int] = (0, 1),
    degrees: bool = True,
    title: str | None = None,
) -> Figure:
    """Joint angles against their reference, one panel per joint in ``joints`` (0 or 1)."""
    joints = list(joints)
    fig, ax = _figure(len(joints), 1, (7.0, 2.6 * len(joints) + 0.8))
    u = _unit(degrees)
    for row, j in enumerate(joints):
        a = ax[row, 0]
        _line(a, result.t, _angle(result.q_ref[:, j], degrees), "k--", lw=1.2,
              label=rf"reference $\theta_{{{j + 1},ref}}$")  # fmt: skip
        _line(a, result.t, _angle(result.q[:, j], degrees), color=f"C{j}", lw=1.2,
              label=rf"$\theta_{j + 1}$")  # fmt: skip
        a.set_ylabel(rf"$\theta_{j + 1}$ ({u})")
        a.legend(fontsize="small", loc="upper right")
    ax[-1, 0].set_xlabel("time $t$ (s)")
    fig.suptitle(title or _title(result))
    return fig


def plot_torques(
    result: SimulationResult, title: str | None = None, disturbance: bool = True
) -> Figure:
    """Actuator torques of both joints; with ``disturbance``, the applied ``d`` in grey."""
    fig, ax = _figure(2, 1, (7.0, 6.0))
    for j in range(2):
        a = ax[j, 0]
        _line(a, result.t, result.tau[:, j], color=f"C{j}", lw=0.7, label=rf"$\tau_{j + 1}$")
        if disturbance and np.any(result.disturbance[:, j] != 0):
            _line(a, result.t, result.disturbance[:, j], color="0.55", lw=0.8,
                  label=f"disturbance $d_{j + 1}$")  # fmt: skip
        a.set_ylabel(rf"$\tau_{j + 1}$ (N m)")
        a.legend(fontsize="small", loc="upper right")
    ax[-1, 0].set_xlabel("time $t$ (s)")
    fig.suptitle(title or _title(result))
    return fig
