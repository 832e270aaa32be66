"""Regulation and windowed metrics for comparisons: pure functions of sampled arrays.

Same conventions as :mod:`armlab.metrics`: ``t`` (n,) s, uniform and increasing; joint
series of shape (n, 2); results per joint, shape (2,).  The *holding* metrics answer the
thesis's future-work question (sec. 7.2: the arm "vibrates" when it must hold a fixed
angle): over a window in which the reference stands still, a controller **holds still**
when the joints do not move and the torque does not vary.

* :func:`holding_velocity_rms` -- RMS joint rate in the window (rad/s);
* :func:`holding_torque_variation` -- total variation of the torque per second (N m/s);
* :func:`holding_error_band` -- peak-to-peak error (rad);
* :func:`holding_jitter` -- all three, plus the verdict :func:`holds_still`
  (``qd_rms <= 1e-3`` rad/s and ``dtau <= 10`` N m/s on both joints, module constants).

Also :func:`settling_time`, :func:`overshoot`, :func:`is_stationary` and
:func:`windowed_chattering` (torque variation and high-frequency share after a start time).
"""

from __future__ import annotations

import numpy as np

from armlab.errors import ParameterError
from armlab.metrics import hf_filter_sos, settle_time, torque_variation_rate

__all__ = [
    "HOLD_QD_RMS",
    "HOLD_TORQUE_VARIATION",
    "holding_error_band",
    "holding_jitter",
    "holding_torque_variation",
    "holding_velocity_rms",
    "holds_still",
    "is_stationary",
    "overshoot",
    "settling_time",
    "windowed_chattering",
]

#: Largest RMS joint rate (rad/s) of a controller that holds still (0.06 deg/s).
HOLD_QD_RMS = 1e-3
#: Largest torque variation (N m/s) of a controller that holds still.
HOLD_TORQUE_VARIATION = 10.0


def _series(name: str, x, n: int) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.shape != (n, 2):
        raise ParameterError(f"`{name}` must have shape ({n}, 2) to match `t`, got {x.shape}")
    return x


def _window(t, t_from: float | None) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ParameterError(f"`t` must be 1-D with at least 2 samples, got shape {t.shape}")
    if t_from is None:
        return t, np.ones(t.size, dtype=bool)
    t_from = float(t_from)
    if not np.isfinite(t_from):
        raise ParameterError(f"`t_from` must be finite, got {t_from!r}")
    dt = (t[-1] - t[0]) / (t.size - 1)
    m = t >= t_from - 1e-9 * dt
    if m.sum() < 2:
        raise ParameterError(
            f"`t_from` = {t_from!r} s leaves fewer than 2 samples (run ends at {t[-1]!r} s)"
        )
    return t, m


def holding_velocity_rms(t, qd, t_from: float | None = None) -> np.ndarray:
    """RMS joint rate over ``t >= t_from`` (rad/s), shape (2,)."""
    t, m = _window(t, t_from)
    qd = _series("qd", qd, t.size)
    return np.sqrt(np.mean(qd[m] ** 2, axis=0))


def holding_torque_variation(t, tau, t_from: float | None = None) -> np.ndarray:
    """Total variation of the torque per second over ``t >= t_from`` (N m/s), shape (2,)."""
    t, m = _window(t, t_from)
    tau = _series("tau", tau, t.size)
    return torque_variation_rate(t[m], tau[m])


def holding_error_band(t, e, t_from: float | None = None) -> np.ndarray:
    """Peak-to-peak joint error over ``t >= t_from`` (rad), shape (2,)."""
    t, m = _window(t, t_from)
    e = _series("e", e, t.size)
    return np.ptp(e[m], axis=0)


def holds_still(qd_rms, dtau) -> bool:
    """True when both joints stay below :data:`HOLD_QD_RMS` and :data:`HOLD_TORQUE_VARIATION`."""
    qd_rms = np.asarray(qd_rms, dtype=float)
    dtau = np.asarray(dtau, dtype=float)
    return bool(np.all(qd_rms <= HOLD_QD_RMS) and np.all(dtau <= HOLD_TORQUE_VARIATION))


def holding_jitter(t, qd, tau, e, t_from: float | None = None) -> dict[str, np.ndarray]:
    """Holding metrics over ``t >= t_from``.

    Returns
    -------
    dict
        ``qd_rms`` (rad/s), ``torque_variation`` (N m/s), ``error_band`` (rad), each of
        shape (2,), and ``holds_still`` (bool, :func:`holds_still`).
    """
    v = holding_velocity_rms(t, qd, t_from)
    dtau = holding_torque_variation(t, tau, t_from)
    return {
        "qd_rms": v,
        "torque_variation": dtau,
        "error_band": holding_error_band(t, e, t_from),
        "holds_still": holds_still(v, dtau),
    }


def is_stationary(t, qd_ref, qdd_ref, t_from: float | None = None, tol: float = 1e-12) -> bool:
    """True when the reference rate and acceleration are (within ``tol``) 0 for ``t >= t_from``."""
    t, m = _window(t, t_from)
    qd_ref = _series("qd_ref", qd_ref, t.size)
    qdd_ref = _series("qdd_ref", qdd_ref, t.size)
    return bool(np.all(np.abs(qd_ref[m]) <= tol) and np.all(np.abs(qdd_ref[m]) <= tol))


def settling_time(t, e, band: float, t_from: float = 0.0) -> np.ndarray:
    """Time (s, from ``t_from``) after which ``|e| <= band`` for the rest of the run.

    Per joint: 0 if inside the band from ``t_from`` on, ``inf`` if the last sample is
    outside, else the first sample time after the last excursion minus ``t_from``.
    """
    if not (np.isfinite(band) and band > 0):
        raise ParameterError(f"`band` must be a finite number > 0 (rad), got {band!r}")
    t, m = _window(t, t_from)
    e = _series("e", e, t.size)
    tw, ew = t[m], e[m]
    return np.array([settle_time(tw, np.abs(ew[:, j]) > band) for j in range(2)])


def overshoot(q, q_start, q_end) -> np.ndarray:
    """Largest excursion beyond ``q_end`` in the direction of the move (rad), >= 0.

    ``q`` (n, 2) rad; ``q_start``, ``q_end`` (2,) rad.  A joint that does not move
    (``q_end == q_start``) gets its largest ``|q - q_end|``.
    """
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape[1] != 2:
        raise ParameterError(f"`q` must have shape (n, 2), got {q.shape}")
    a = np.asarray(q_start, dtype=float).reshape(2)
    b = np.asarray(q_end, dtype=float).reshape(2)
    d = np.sign(b - a)
    beyond = np.where(d == 0, np.abs(q - b), d * (q - b))
    return np.maximum(beyond.max(axis=0), 0.0)


def windowed_chattering(t, tau, t_from: float, f_cut: float = 10.0) -> dict[str, np.ndarray]:
    """``torque_variation`` (N m/s) and ``hf_share`` (1) of the torque over ``t >= t_from``.

    Excludes the start-up transient, whose large torque steps would dominate both numbers.
    The high-pass filter of :func:`armlab.metrics.hf_torque_share` runs over the whole
    series (from zero state at ``t[0]``) and the two powers are summed over the window
    only, so that the filter's own start-up does not count.
    """
    from scipy import signal

    t, m = _window(t, t_from)
    tau = _series("tau", tau, t.size)
    dt = (t[-1] - t[0]) / (t.size - 1)
    y = signal.sosfilt(hf_filter_sos(dt, f_cut), tau, axis=0)
    total = np.sum(tau[m] ** 2, axis=0)
    high = np.sum(y[m] ** 2, axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        share = np.where(total > 0, high / total, 0.0)
    return {"torque_variation": torque_variation_rate(t[m], tau[m]), "hf_share": share}
