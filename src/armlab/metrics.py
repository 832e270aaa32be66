"""Tracking, effort and chattering metrics over sampled runs.

Pure functions of NumPy arrays sampled at the control instants ``t[k] = t[0] + k dt``
(uniform spacing ``dt``).  Every metric is computed per joint and returned as an array of
shape ``(2,)`` (joint 1, joint 2).  Conventions (see ``docs/architecture.md``):

* ``t`` : shape ``(n,)``, s, strictly increasing and uniform, ``n >= 2``.
* ``e`` : shape ``(n, 2)``, rad, joint error ``q_ref - q``.
* ``tau`` : shape ``(n, 2)``, N m, commanded torque (held constant over ``[t[k], t[k] + dt)``
  by the zero-order hold).
* ``s`` : shape ``(n, 2)``, rad/s, sliding variable ``edot + lambda e``; all-NaN for
  controllers without one.
* ``phi`` : shape ``(2,)`` (or a scalar, broadcast), rad/s, boundary-layer width.

Integrals use the rectangle rule over the samples, ``sum_k f[k] dt``, which is exact for a
zero-order-held signal over ``[t[0], t[-1] + dt)``.

Invalid input (wrong shapes, ``t`` not strictly increasing or not uniform, a bad cut-off
frequency) raises :class:`armlab.errors.ParameterError` (a ``ValueError``) naming the
argument.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from armlab.errors import ParameterError

__all__ = [
    "METRIC_UNITS",
    "control_energy",
    "flatten",
    "hf_torque_share",
    "iae",
    "itae",
    "max_error",
    "peak_torque",
    "reaching_time",
    "rms_error",
    "summarize",
    "torque_variation_rate",
]

#: Unit of each key returned by :func:`summarize` ("1" = dimensionless).
METRIC_UNITS: dict[str, str] = {
    "rms_error": "rad",
    "max_error": "rad",
    "rms_error_after": "rad",
    "max_error_after": "rad",
    "iae": "rad s",
    "itae": "rad s^2",
    "control_energy": "N^2 m^2 s",
    "peak_torque": "N m",
    "torque_variation": "N m/s",
    "hf_share": "1",
    "reaching_time": "s",
}

#: Order of the Butterworth high-pass used by :func:`hf_torque_share`.
HF_FILTER_ORDER = 4

_UNIFORM_RTOL = 1e-6


# --------------------------------------------------------------------------- validation


def _time(t: np.ndarray) -> tuple[np.ndarray, float]:
    """Validate ``t`` and return it as float array with its spacing ``dt`` (s)."""
    t = np.asarray(t, dtype=float)
    if t.ndim != 1:
        raise ParameterError(f"`t` must be 1-D of shape (n,), got shape {t.shape}")
    if t.size < 2:
        raise ParameterError(f"`t` must hold at least 2 samples, got {t.size}")
    if not np.all(np.isfinite(t)):
        raise ParameterError("`t` must be finite")
    steps = np.diff(t)
    if not np.all(steps > 0):
        k = int(np.argmax(~(steps > 0)))
        raise ParameterError(
            f"`t` must be strictly increasing, got t[{k}]={t[k]!r} >= t[{k + 1}]={t[k + 1]!r}"
        )
    dt = (t[-1] - t[0]) / (t.size - 1)
    if np.max(np.abs(steps - dt)) > _UNIFORM_RTOL * dt:
        raise ParameterError(
            f"`t` must be uniformly spaced (dt = {dt!r} s), "
            f"got steps from {steps.min()!r} to {steps.max()!r}"
        )
    return t, float(dt)


def _joint(name: str, x: np.ndarray, n: int) -> np.ndarray:
    """Validate a per-joint series of shape ``(n, 2)``."""
    x = np.asarray(x, dtype=float)
    if x.shape != (n, 2):
        raise ParameterError(f"`{name}` must have shape ({n}, 2) to match `t`, got {x.shape}")
    return x


def _phi(phi: float | np.ndarray) -> np.ndarray:
    p = np.asarray(phi, dtype=float)
    if p.ndim == 0:
        p = np.full(2, float(p))
    if p.shape != (2,):
        raise ParameterError(f"`phi` must be a scalar or of shape (2,), got shape {p.shape}")
    if not np.all(np.isfinite(p)) or np.any(p < 0):
        raise ParameterError(f"`phi` must be finite and >= 0, got {p.tolist()!r}")
    return p


def _window(t: np.ndarray, dt: float, t_from: float) -> np.ndarray:
    """Boolean mask of the samples with ``t >= t_from`` (tolerance 1e-9 dt for rounding)."""
    try:
        t_from = float(t_from)
    except (TypeError, ValueError):
        raise ParameterError(f"`t_from` must be a number, got {t_from!r}") from None
    if np.isnan(t_from):
        raise ParameterError("`t_from` must not be NaN")
    return t >= t_from - 1e-9 * dt


# --------------------------------------------------------------------------- tracking


def rms_error(t: np.ndarray, e: np.ndarray, t_from: float = 0.0) -> np.ndarray:
    """Root-mean-square joint error over the samples with ``t >= t_from``.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, s (uniform, strictly increasing).
    e : ndarray, shape (n, 2)
        Joint error ``q_ref - q``, rad.
    t_from : float
        Start of the window, s (default 0: the whole run).

    Returns
    -------
    ndarray, shape (2,)
        ``sqrt(mean(e[k]^2))`` per joint, rad; NaN if no sample lies in the window.
    """
    t, dt = _time(t)
    e = _joint("e", e, t.size)
    m = _window(t, dt, t_from)
    if not m.any():
        return np.full(2, np.nan)
    return np.sqrt(np.mean(e[m] ** 2, axis=0))


def max_error(t: np.ndarray, e: np.ndarray, t_from: float = 0.0) -> np.ndarray:
    """Largest absolute joint error over the samples with ``t >= t_from``.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, s.
    e : ndarray, shape (n, 2)
        Joint error ``q_ref - q``, rad.
    t_from : float
        Start of the window, s.

    Returns
    -------
    ndarray, shape (2,)
        ``max_k |e[k]|`` per joint, rad; NaN if no sample lies in the window.
    """
    t, dt = _time(t)
    e = _joint("e", e, t.size)
    m = _window(t, dt, t_from)
    if not m.any():
        return np.full(2, np.nan)
    return np.max(np.abs(e[m]), axis=0)


def iae(t: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Integral of the absolute error, rectangle rule.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, s.
    e : ndarray, shape (n, 2)
        Joint error, rad.

    Returns
    -------
    ndarray, shape (2,)
        ``sum_k |e[k]| dt`` per joint, rad s.
    """
    t, dt = _time(t)
    e = _joint("e", e, t.size)
    return np.sum(np.abs(e), axis=0) * dt


def itae(t: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Integral of time-weighted absolute error, rectangle rule.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, s; the weight is ``t[k]`` as given (runs start at 0).
    e : ndarray, shape (n, 2)
        Joint error, rad.

    Returns
    -------
    ndarray, shape (2,)
        ``sum_k t[k] |e[k]| dt`` per joint, rad s^2.
    """
    t, dt = _time(t)
    e = _joint("e", e, t.size)
    return np.sum(t[:, None] * np.abs(e), axis=0) * dt


# --------------------------------------------------------------------------- effort


def control_energy(t: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Integral of the squared torque, rectangle rule.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, s.
    tau : ndarray, shape (n, 2)
        Torque, N m.

    Returns
    -------
    ndarray, shape (2,)
        ``sum_k tau[k]^2 dt`` per joint, N^2 m^2 s.
    """
    t, dt = _time(t)
    tau = _joint("tau", tau, t.size)
    return np.sum(tau**2, axis=0) * dt


def peak_torque(tau: np.ndarray) -> np.ndarray:
    """Largest absolute torque.

    Parameters
    ----------
    tau : ndarray, shape (n, 2)
        Torque, N m.

    Returns
    -------
    ndarray, shape (2,)
        ``max_k |tau[k]|`` per joint, N m.
    """
    tau = np.asarray(tau, dtype=float)
    if tau.ndim != 2 or tau.shape[1] != 2 or tau.shape[0] < 1:
        raise ParameterError(f"`tau` must have shape (n, 2) with n >= 1, got {tau.shape}")
    return np.max(np.abs(tau), axis=0)


# --------------------------------------------------------------------------- chattering


def torque_variation_rate(t: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Total variation of the torque per unit time: the chattering measure.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, s.
    tau : ndarray, shape (n, 2)
        Torque, N m.

    Returns
    -------
    ndarray, shape (2,)
        ``sum_{k>=1} |tau[k] - tau[k-1]| / (t[-1] - t[0])`` per joint, N m/s.  A smooth
        torque gives roughly its mean ``|dtau/dt|``; a torque that flips by ``2 K`` at every
        sample gives about ``2 K / dt``.
    """
    t, _ = _time(t)
    tau = _joint("tau", tau, t.size)
    return np.sum(np.abs(np.diff(tau, axis=0)), axis=0) / (t[-1] - t[0])


def hf_filter_sos(dt: float, f_cut: float = 10.0) -> np.ndarray:
    """Second-order sections of the high-pass used by :func:`hf_torque_share`.

    Parameters
    ----------
    dt : float
        Sample period, s.
    f_cut : float
        Cut-off frequency, Hz; must lie in ``(0, 1 / (2 dt))``.

    Returns
    -------
    ndarray, shape (2, 6)
        ``scipy.signal.butter(4, f_cut, btype="highpass", fs=1/dt, output="sos")``.
    """
    fs = 1.0 / float(dt)
    try:
        fc = float(f_cut)
    except (TypeError, ValueError):
        raise ParameterError(f"`f_cut` must be a number, got {f_cut!r}") from None
    if not (0.0 < fc < 0.5 * fs):
        raise ParameterError(
            f"`f_cut` must lie in (0, {0.5 * fs!r}) Hz (below Nyquist for dt = {dt!r} s), "
            f"got {f_cut!r}"
        )
    from scipy import signal  # imported on use: scipy.signal takes ~1 s to import

    return signal.butter(HF_FILTER_ORDER, fc, btype="highpass", fs=fs, output="sos")


def hf_torque_share(t: np.ndarray, tau: np.ndarray, f_cut: float = 10.0) -> np.ndarray:
    """Share of the torque power above ``f_cut``.

    Definition (exact, so that a compiled loop can accumulate the same number):

    1. ``sos = scipy.signal.butter(4, f_cut, btype="highpass", fs=1/dt, output="sos")``
       (see :func:`hf_filter_sos`), two biquad sections.
    2. ``y = scipy.signal.sosfilt(sos, tau, axis=0)``: causal, starting from zero state
       (no ``zi``, no forward-backward filtering).  Each section is the transposed direct
       form II recurrence ``y = b0 x + z0; z0 = b1 x - a1 y + z1; z1 = b2 x - a2 y``, the
       output of one section feeding the next.
    3. ``share = sum_k y[k]^2 / sum_k tau[k]^2`` per joint (ratio of mean squares), and
       ``0`` for a joint whose torque is identically 0.

    Because of the zero initial state, a torque with a large mean (gravity load) contributes
    a start-up transient of a few ``1 / f_cut``; over a run of many seconds it is small.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, s; ``1 / dt`` is the sampling rate.
    tau : ndarray, shape (n, 2)
        Torque, N m.
    f_cut : float
        Cut-off frequency, Hz, below the Nyquist frequency ``1 / (2 dt)``.

    Returns
    -------
    ndarray, shape (2,)
        Dimensionless share, about 0 for a torque well below ``f_cut`` and about 1 for one
        well above it.
    """
    t, dt = _time(t)
    tau = _joint("tau", tau, t.size)
    sos = hf_filter_sos(dt, f_cut)
    from scipy import signal

    y = signal.sosfilt(sos, tau, axis=0)
    total = np.sum(tau**2, axis=0)
    high = np.sum(y**2, axis=0)
    out = np.zeros(2)
    nz = total > 0
    out[nz] = high[nz] / total[nz]
    out[np.isnan(total)] = np.nan
    return out


# --------------------------------------------------------------------------- sliding


def settle_time(t: np.ndarray, outside: np.ndarray) -> float:
    """Time from ``t[0]`` after which ``outside`` is False for the rest of the run (s).

    ``t[j + 1] - t[0]`` for the last sample ``j`` that is outside; 0 if none is; ``inf`` if
    the last sample is outside (it never settles).
    """
    bad = np.flatnonzero(outside)
    if bad.size == 0:
        return 0.0
    if bad[-1] == t.size - 1:
        return float("inf")
    return float(t[bad[-1] + 1] - t[0])


def reaching_time(t: np.ndarray, s: np.ndarray, phi: float | np.ndarray) -> np.ndarray:
    """Time from the start after which ``|s| <= phi`` holds for the rest of the run.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, s.
    s : ndarray, shape (n, 2)
        Sliding variable, rad/s; NaN for controllers without one.
    phi : float or ndarray, shape (2,)
        Boundary-layer width per joint, rad/s, ``>= 0``.

    Returns
    -------
    ndarray, shape (2,)
        Per joint ``t[j + 1] - t[0]`` where ``j`` is the last sample with ``|s[j]| > phi``,
        s; ``0`` if ``|s| <= phi`` at every sample; NaN if the last sample is outside the
        layer (never settles) or the joint's ``s`` contains NaN.
    """
    t, _ = _time(t)
    s = _joint("s", s, t.size)
    p = _phi(phi)
    out = np.empty(2)
    for j in range(2):
        sj = s[:, j]
        if np.isnan(sj).any():
            out[j] = np.nan
            continue
        out[j] = settle_time(t, np.abs(sj) > p[j])
    return np.where(np.isinf(out), np.nan, out)


# --------------------------------------------------------------------------- summary


def summarize(
    t: np.ndarray,
    e: np.ndarray,
    tau: np.ndarray,
    s: np.ndarray,
    phi: float | np.ndarray,
    transient: float = 5.0,
) -> dict[str, np.ndarray]:
    """All metrics of one run.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, s.
    e : ndarray, shape (n, 2)
        Joint error ``q_ref - q``, rad.
    tau : ndarray, shape (n, 2)
        Torque, N m.
    s : ndarray, shape (n, 2)
        Sliding variable, rad/s (all-NaN if the controller has none).
    phi : float or ndarray, shape (2,)
        Boundary-layer width, rad/s.
    transient : float
        Start of the steady-state window for ``*_after`` metrics, s.

    Returns
    -------
    dict of str to ndarray, shape (2,)
        Keys and units as in :data:`METRIC_UNITS`: ``rms_error``, ``max_error``,
        ``rms_error_after``, ``max_error_after`` (samples with ``t >= transient``; NaN if
        the run is shorter), ``iae``, ``itae``, ``control_energy``, ``peak_torque``,
        ``torque_variation`` (:func:`torque_variation_rate`), ``hf_share``
        (:func:`hf_torque_share`, ``f_cut`` = 10 Hz) and ``reaching_time``.
    """
    t, _ = _time(t)
    n = t.size
    e = _joint("e", e, n)
    tau = _joint("tau", tau, n)
    s = _joint("s", s, n)
    return {
        "rms_error": rms_error(t, e),
        "max_error": max_error(t, e),
        "rms_error_after": rms_error(t, e, transient),
        "max_error_after": max_error(t, e, transient),
        "iae": iae(t, e),
        "itae": itae(t, e),
        "control_energy": control_energy(t, tau),
        "peak_torque": peak_torque(tau),
        "torque_variation": torque_variation_rate(t, tau),
        "hf_share": hf_torque_share(t, tau),
        "reaching_time": reaching_time(t, s, phi),
    }


def flatten(metrics: Mapping[str, np.ndarray]) -> dict[str, float]:
    """Flatten per-joint metrics into scalar columns.

    Parameters
    ----------
    metrics : mapping of str to array_like
        E.g. the output of :func:`summarize`.  Values of shape ``(2,)`` become two columns
        ``"<key>_1"`` and ``"<key>_2"`` (joint 1, joint 2); scalars keep their key; any
        other 1-D length ``m`` becomes ``"<key>_1"`` ... ``"<key>_m"``.

    Returns
    -------
    dict of str to float
        In the order of ``metrics``.
    """
    out: dict[str, float] = {}
    for key, value in metrics.items():
        v = np.asarray(value, dtype=float)
        if v.ndim == 0:
            out[key] = float(v)
        elif v.ndim == 1:
            for i, x in enumerate(v, start=1):
                out[f"{key}_{i}"] = float(x)
        else:
            raise ParameterError(f"`metrics[{key!r}]` must be a scalar or 1-D, got shape {v.shape}")
    return out
