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

import math
from collections.abc import Mapping

import numpy as np

from armlab.errors import ParameterError

__all__ = [
    "CHATTER_METRICS",
    "CHATTER_WORK_BYTES",
    "METRIC_UNITS",
    "chattering",
    "chattering_batch",
    "chattering_index",
    "dominant_frequency",
    "oscillation",
    "peak_to_peak",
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
    "s_chatter_pp": "rad/s",
    "q_chatter_pp": "rad",
    "chatter_frequency": "Hz",
    "chatter_power": "rad^2/s^2",
}

#: The keys of :data:`METRIC_UNITS` computed from a recorded trajectory only (the loop
#: does not accumulate them): :func:`chattering`.
CHATTER_METRICS = ("s_chatter_pp", "q_chatter_pp", "chatter_frequency", "chatter_power")

#: Bytes per sample of its window that :func:`chattering` allocates at its peak, stated
#: with a margin: 32 float64 (``tracemalloc`` measured 133 to 173 bytes at 2e4 to 2e5
#: samples: the windowed copies, the error, the padded forward-backward filter and the
#: Welch segments).  The single run's memory check counts it (:func:`armlab.simulate`).
CHATTER_WORK_BYTES = 256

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


# --------------------------------------------------------------------------- chattering amplitude

#: Cut-off frequency (Hz) between the motion and the chattering: the same 10 Hz as the
#: high-frequency share (:func:`hf_torque_share`).
CHATTER_F_CUT = 10.0

#: Cut-off periods ``1 / f_cut`` dropped at each end of the window by :func:`oscillation`:
#: the slowest section of the filter (damping 0.38) decays as ``exp(-0.38 2 pi f_cut t)``,
#: to 1e-3 of an edge step after 3 periods.
CHATTER_EDGE = 3.0

#: Length of a Welch segment (s) for :func:`dominant_frequency`: a 0.5 Hz bin.
WELCH_SEGMENT = 2.0


def _columns_fast(x: np.ndarray, dt: float, f_cut: float) -> tuple[np.ndarray, slice]:
    """Zero-phase high-pass of every column of ``x`` (n, k) and the slice of the samples
    away from the two ends (:data:`CHATTER_EDGE` cut-off periods ``1 / f_cut`` dropped at
    each end, where the filter's edge transient lives, if the window is longer than four
    times that)."""
    from scipy import signal

    n = x.shape[0]
    sos = hf_filter_sos(dt, f_cut)
    edge = int(math.ceil(CHATTER_EDGE / (f_cut * dt)))
    y = np.full_like(x, np.nan)
    ok = np.all(np.isfinite(x), axis=0)
    if ok.any() and n > 1:
        pad = min(n - 1, 3 * edge)
        y[:, ok] = signal.sosfiltfilt(sos, x[:, ok], axis=0, padtype="odd", padlen=pad)
    keep = slice(edge, n - edge) if n > 4 * edge else slice(0, n)
    return y, keep


def _fast_window(name: str, t, x, t_from: float, f_cut: float):
    t, dt = _time(t)
    x = _joint(name, x, t.size)
    m = _window(t, dt, t_from)
    if m.sum() < 2:
        return None, dt
    y, keep = _columns_fast(x[m], dt, float(f_cut))
    return y[keep], dt


def oscillation(
    t: np.ndarray, x: np.ndarray, t_from: float = 0.0, f_cut: float = CHATTER_F_CUT
) -> np.ndarray:
    """The chattering part of a signal: ``x`` less its motion below ``f_cut``.

    Definition: over the samples with ``t >= t_from``, the 4th-order Butterworth high-pass
    of :func:`hf_filter_sos` applied forward and backward (``scipy.signal.sosfiltfilt``,
    zero phase, odd extension of ``9 / f_cut`` s at each end, so that a linear trend passes
    without an edge step); then :data:`CHATTER_EDGE` = 3 cut-off periods, ``3 / f_cut``
    (0.3 s at 10 Hz), dropped at each end of the window (where the filter's edge transient
    is), when the window is longer than ``12 / f_cut``: give a window of 1.2 s or more.
    A sine of frequency ``f`` passes with gain ``1 / (1 + (f_cut/f)^8)`` (``1 - 2.6e-6``
    at ``f = 5 f_cut``); a motion of frequency ``f`` below ``f_cut / 5`` is removed to
    ``(f / f_cut)^8`` of its size.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, s (uniform).
    x : ndarray, shape (n, 2)
        Per-joint signal (any unit).
    t_from : float
        Start of the steady-state window, s.
    f_cut : float
        Cut-off frequency, Hz, below the Nyquist frequency ``1 / (2 dt)``.

    Returns
    -------
    ndarray, shape (m, 2)
        The fast part, same unit as ``x``; all-NaN for a joint whose ``x`` has a NaN in the
        window; shape ``(0, 2)`` if fewer than 2 samples lie in the window.
    """
    y, _ = _fast_window("x", t, x, t_from, f_cut)
    return np.zeros((0, 2)) if y is None else y


def peak_to_peak(
    t: np.ndarray, x: np.ndarray, t_from: float = 0.0, f_cut: float = CHATTER_F_CUT
) -> np.ndarray:
    """Chattering amplitude: peak-to-peak of :func:`oscillation` (the part above ``f_cut``).

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, s.
    x : ndarray, shape (n, 2)
        Per-joint signal, e.g. the sliding variable ``s`` (rad/s) or the angle ``q`` (rad).
    t_from : float
        Start of the steady-state window, s.
    f_cut : float
        Cut-off frequency, Hz.

    Returns
    -------
    ndarray, shape (2,)
        ``max - min`` of the fast part per joint (unit of ``x``; ``2 A`` for a sine of
        amplitude ``A`` above ``f_cut``); NaN if ``x`` has a NaN in the window or fewer
        than 2 samples lie in it.
    """
    y = oscillation(t, x, t_from, f_cut)
    if y.shape[0] == 0:
        return np.full(2, np.nan)
    return np.max(y, axis=0) - np.min(y, axis=0)


def chattering_index(
    t: np.ndarray, x: np.ndarray, t_from: float = 0.0, f_cut: float = CHATTER_F_CUT
) -> np.ndarray:
    """Averaged-power chattering index of the oscillation of ``x``.

    Perez-Ventura & Fridman (2019, "Design of super-twisting control gains: a describing
    function based methodology", Automatica 99, 175-180) measure chattering by the
    averaged power (AP) of the output's self-oscillation over its period ``T``,
    ``P = (1/T) int_0^T y(t)^2 dt``, which is ``A^2 / 2`` for the harmonic-balance
    oscillation ``y = A sin(omega t)``.  Here ``y`` is the oscillation of :func:`oscillation`
    (the part of ``x`` above ``f_cut``) and the average runs over the steady-state window,
    rectangle rule: ``P = mean_k y[k]^2``.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, s.
    x : ndarray, shape (n, 2)
        Per-joint signal; for :func:`chattering` the sliding variable ``s`` (rad/s).
    t_from : float
        Start of the steady-state window, s.
    f_cut : float
        Cut-off frequency, Hz.

    Returns
    -------
    ndarray, shape (2,)
        ``P`` per joint, the unit of ``x`` squared (``(rad/s)^2`` for ``s``); NaN as for
        :func:`peak_to_peak`.
    """
    y = oscillation(t, x, t_from, f_cut)
    if y.shape[0] == 0:
        return np.full(2, np.nan)
    return np.mean(y**2, axis=0)


def _dominant(y: np.ndarray, dt: float, f_min: float) -> np.ndarray:
    """Peak of the Welch spectrum of each column of ``y`` (n, k) above ``f_min`` (Hz)."""
    from scipy import signal

    n, k = y.shape
    out = np.full(k, np.nan)
    if n < 8:
        return out
    nperseg = min(n, 2 ** int(math.ceil(math.log2(WELCH_SEGMENT / dt))))
    ok = np.all(np.isfinite(y), axis=0)
    if not ok.any():
        return out
    f, p = signal.welch(y[:, ok], fs=1.0 / dt, window="hann", nperseg=nperseg, axis=0)
    band = f >= f_min
    p = np.where(band[:, None], p, 0.0)
    i = np.argmax(p, axis=0)
    res = np.full(i.shape, np.nan)
    df = f[1] - f[0]
    for c, ic in enumerate(i):
        if p[ic, c] <= 0:
            continue
        res[c] = f[ic]
        if 0 < ic < f.size - 1 and p[ic - 1, c] > 0 and p[ic + 1, c] > 0:
            a, b, g = np.log(p[ic - 1 : ic + 2, c])  # Gaussian (log-parabolic) peak
            den = a - 2 * b + g
            if den < 0:
                res[c] += 0.5 * (a - g) / den * df
    out[ok] = res
    return out


def dominant_frequency(
    t: np.ndarray, x: np.ndarray, t_from: float = 0.0, f_cut: float = CHATTER_F_CUT
) -> np.ndarray:
    """Chattering frequency: the peak of the spectrum of :func:`oscillation` above ``f_cut``.

    Welch's averaged periodogram (``scipy.signal.welch``, Hann window, segments of
    :data:`WELCH_SEGMENT` = 2 s rounded up to a power of two samples, or the whole window
    if shorter, half overlap), its largest bin at or above ``f_cut``, refined by the
    vertex of the parabola through the logarithm of that bin and its two neighbours
    (exact for a Gaussian peak; for a Hann window the error is a few hundredths of a bin).

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, s.
    x : ndarray, shape (n, 2)
        Per-joint signal; :func:`chattering` uses the sliding variable ``s``.
    t_from : float
        Start of the steady-state window, s.
    f_cut : float
        Cut-off frequency, Hz: the search starts there.

    Returns
    -------
    ndarray, shape (2,)
        Frequency per joint, Hz (not rad/s); NaN for a joint with NaN in the window, a
        fast part that is identically zero or fewer than 8 samples in the window.
    """
    y, dt = _fast_window("x", t, x, t_from, f_cut)
    if y is None:
        return np.full(2, np.nan)
    return _dominant(y, dt, float(f_cut))


def chattering(
    t: np.ndarray,
    q: np.ndarray,
    s: np.ndarray,
    t_from: float = 0.0,
    f_cut: float = CHATTER_F_CUT,
    q_ref: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """The steady-state chattering metrics of one recorded run (:data:`CHATTER_METRICS`).

    They need the trajectory (every control sample, or a stride whose Nyquist frequency
    lies above the chattering): the loop does not accumulate them.
    :func:`armlab.simulate` records every sample in memory for them and fills
    ``result.metrics`` whatever its ``record_every``.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, s.
    q : ndarray, shape (n, 2)
        Joint angles, rad.
    s : ndarray, shape (n, 2)
        Sliding variable, rad/s (all-NaN for controllers without one).
    t_from : float
        Start of the steady-state window, s (the scenario's ``sim.transient``).
    f_cut : float
        Cut-off frequency between motion and chattering, Hz.
    q_ref : ndarray, shape (n, 2), optional
        The reference angles at ``t``, rad.  With it the angle's chattering is that of the
        tracking error ``q - q_ref`` (as :func:`chattering_batch` with ``q_ref``, and the
        single run of :func:`armlab.simulate`): the filter's edge transient of a large
        slow motion (about ``5e-8`` of its acceleration in rad/s^2, in rad, at the window's
        ends) then does not count.  Without it, that of ``q``.

    Returns
    -------
    dict of str to ndarray, shape (2,)
        ``s_chatter_pp`` (rad/s, :func:`peak_to_peak` of ``s``), ``q_chatter_pp`` (rad, of
        ``q - q_ref``, or ``q``), ``chatter_frequency`` (Hz, :func:`dominant_frequency` of
        ``s``) and ``chatter_power`` ((rad/s)^2, :func:`chattering_index` of ``s``).
    """
    t, dt = _time(t)
    q = _joint("q", q, t.size)
    s = _joint("s", s, t.size)
    if q_ref is not None:
        q = q - _joint("q_ref", q_ref, t.size)
    m = _window(t, dt, t_from)
    out = {k: np.full(2, np.nan) for k in CHATTER_METRICS}
    if m.sum() < 2:
        return out
    hf_filter_sos(dt, f_cut)  # validates f_cut
    ys, keep = _columns_fast(s[m], dt, float(f_cut))
    yq, _ = _columns_fast(q[m], dt, float(f_cut))
    ys, yq = ys[keep], yq[keep]
    out["s_chatter_pp"] = np.max(ys, axis=0) - np.min(ys, axis=0)
    out["q_chatter_pp"] = np.max(yq, axis=0) - np.min(yq, axis=0)
    out["chatter_frequency"] = _dominant(ys, dt, float(f_cut))
    out["chatter_power"] = np.mean(ys**2, axis=0)
    return out


def chattering_batch(
    t: np.ndarray,
    trajectories: np.ndarray,
    t_from: float = 0.0,
    f_cut: float = CHATTER_F_CUT,
    q_ref: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """:func:`chattering` of every run of a recorded batch.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Recorded times, s (``BatchResult.t``).
    trajectories : ndarray, shape (16, n, N)
        ``BatchResult.trajectories`` (rows ``armlab.sim.loop.REC_FIELDS``: ``q1, q2`` are
        rows 0, 1 and ``s1, s2`` rows 10, 11), from ``simulate_batch(...,
        record_stride=k)``.  Runs that stopped early hold NaN after their end and get NaN.
    t_from, f_cut : float
        As for :func:`chattering`.
    q_ref : ndarray, shape (n, 2, N), optional
        The reference angles at the recorded times, rad: the angle's chattering is then
        that of ``q - q_ref`` (``-e``), which has no fast content from a reference that has
        an edge in its acceleration (the filter's edge transient of a large slow motion).

    Returns
    -------
    dict of str to ndarray, shape (N, 2)
        The keys of :data:`CHATTER_METRICS`, per run and joint.
    """
    t, dt = _time(t)
    r = np.asarray(trajectories, dtype=float)
    if r.ndim != 3 or r.shape[0] < 12 or r.shape[1] != t.size:
        raise ParameterError(
            f"`trajectories` must have shape (16, {t.size}, N) to match `t`, got {r.shape}"
        )
    n_runs = r.shape[2]
    m = _window(t, dt, t_from)
    out = {k: np.full((n_runs, 2), np.nan) for k in CHATTER_METRICS}
    if m.sum() < 2 or n_runs == 0:
        return out
    hf_filter_sos(dt, f_cut)
    # columns run-major: (n, 2, N) -> (n, N, 2) -> (n, 2N), joint fastest
    s = np.ascontiguousarray(r[10:12][:, m].transpose(1, 2, 0)).reshape(-1, 2 * n_runs)
    qq = r[0:2]
    if q_ref is not None:
        ref = np.asarray(q_ref, dtype=float)
        if ref.shape != (t.size, 2, n_runs):
            raise ParameterError(
                f"`q_ref` must have shape ({t.size}, 2, {n_runs}), got {ref.shape}"
            )
        qq = qq - ref.transpose(1, 0, 2)
    q = np.ascontiguousarray(qq[:, m].transpose(1, 2, 0)).reshape(-1, 2 * n_runs)
    ys, keep = _columns_fast(s, dt, float(f_cut))
    yq, _ = _columns_fast(q, dt, float(f_cut))
    ys, yq = ys[keep], yq[keep]
    with np.errstate(invalid="ignore"):
        out["s_chatter_pp"] = (np.max(ys, axis=0) - np.min(ys, axis=0)).reshape(n_runs, 2)
        out["q_chatter_pp"] = (np.max(yq, axis=0) - np.min(yq, axis=0)).reshape(n_runs, 2)
        out["chatter_frequency"] = _dominant(ys, dt, float(f_cut)).reshape(n_runs, 2)
        out["chatter_power"] = np.mean(ys**2, axis=0).reshape(n_runs, 2)
    return out


# --------------------------------------------------------------------------- summary


def summarize(
    t: np.ndarray,
    e: np.ndarray,
    tau: np.ndarray,
    s: np.ndarray,
    phi: float | np.ndarray,
    transient: float = 5.0,
    q: np.ndarray | None = None,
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
        Start of the steady-state window for ``*_after`` and chattering metrics, s.
    q : ndarray, shape (n, 2), optional
        Joint angles, rad, for ``q_chatter_pp``; without it the angle's chattering is
        that of ``-e`` (the same when the reference has no content above 10 Hz).

    Returns
    -------
    dict of str to ndarray, shape (2,)
        Keys and units as in :data:`METRIC_UNITS`: ``rms_error``, ``max_error``,
        ``rms_error_after``, ``max_error_after`` (samples with ``t >= transient``; NaN if
        the run is shorter), ``iae``, ``itae``, ``control_energy``, ``peak_torque``,
        ``torque_variation`` (:func:`torque_variation_rate`), ``hf_share``
        (:func:`hf_torque_share`, ``f_cut`` = 10 Hz), ``reaching_time`` and the
        chattering metrics of :func:`chattering` after ``transient`` (``s_chatter_pp``,
        ``q_chatter_pp``, ``chatter_frequency``, ``chatter_power``).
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
        **chattering(t, -e if q is None else q, s, transient),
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
