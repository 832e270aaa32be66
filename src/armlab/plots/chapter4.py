"""Thesis chapter 4 illustrations (figs. 4.1-4.6), data and drawings.

The ``*_trajectories`` / ``*_spiral`` / ``chattering_runs`` functions compute the data with
NumPy/SciPy only and return arrays; the ``draw_fig4_*`` functions draw them onto a
matplotlib :class:`~matplotlib.figure.Figure` and return it.  matplotlib is imported
inside the drawing functions only, and figures are built with
``matplotlib.figure.Figure`` directly (not ``pyplot``): they need no GUI backend, never
change the user's backend, are not kept alive by pyplot's figure registry, and save to
PNG headless.

The examples (docs/model.md section 5; errata 3, 5, 7):

* fig. 4.1: the double integrator ``xdd = u`` under ``u = -k x`` (default ``k = 2``
  1/s^2) keeps ``xdot^2 + k x^2 = c`` constant (erratum 7): closed ellipses, no
  convergence.
* fig. 4.2: the switching law ``u = -k1 x`` when ``x xdot < 0``, ``u = -k2 x`` otherwise
  (eq. 4.4 with erratum 7), ``0 < k1 < 1 < k2`` (default ``k1 = 0.5``, ``k2 = 2``).  Each
  piece is an ellipse arc; stitched together they spiral into the origin.  Starting on the
  x-axis at ``x0`` the ``k1`` arc reaches the xdot-axis at ``sqrt(k1) x0`` and the ``k2`` arc
  the x-axis again at ``sqrt(k1 / k2) x0``: the radius shrinks by ``sqrt(k1 / k2)`` (0.5 by
  default) between successive x-axis crossings.
* figs. 4.3 / 4.4: the per-joint error dynamics of the thesis controller (docs/model.md section 2)
  with an exact nominal model, in acceleration units: ``edd = -lambda edot - K sign(s)``,
  ``s = edot + lambda e``, hence ``sdot = -K sign(s)``.  The state reaches the sliding
  line ``edot = -lambda e`` at ``t_r = |s(0)| / K`` exactly, then slides along it
  (Filippov / equivalent control: ``sign`` replaced by its equivalent value 0, so
  ``edd = -lambda edot``) with ``e(t) = e(t_r) exp(-lambda (t - t_r))``.  Defaults
  ``lambda = 4`` 1/s (table 6.2), ``K = 5`` rad/s^2.
* figs. 4.5 / 4.6: a first-order sliding loop of one joint, ``J sdot = -(tau + d(t))``
  with ``tau = K switch(s / phi)`` computed every ``T`` and held (zero-order hold), the
  disturbance ``d = D sin(2 pi f_d t)`` entering the plant as ``tau + d``.  The held step
  is propagated exactly.  ``switch = sign`` chatters: once on the surface ``tau`` flips
  between ``+-K`` at the sample rate; ``switch = sat`` (boundary layer, erratum 5) is a
  linear gain ``K / phi`` inside the layer and the torque follows the equivalent torque
  ``-d`` smoothly (``T K / (J phi) = 0.05`` at the defaults, well below 2).  Defaults
  ``J = 1`` kg m^2, ``K = 5`` N m, ``phi = 0.1`` rad/s, ``T = 1e-3`` s, ``D = 2`` N m,
  ``f_d = 0.5`` Hz, ``s(0) = 0.5`` rad/s, 2 s.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from scipy.integrate import solve_ivp

from armlab.errors import ParameterError

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

__all__ = [
    "ChatteringRun",
    "PhaseTrajectory",
    "SlidingTrajectory",
    "chapter4_checks",
    "chapter4_figures",
    "chattering_runs",
    "draw_fig4_1",
    "draw_fig4_2",
    "draw_fig4_3",
    "draw_fig4_4",
    "draw_fig4_5",
    "draw_fig4_6",
    "ellipse_invariant_spread",
    "ellipse_trajectories",
    "sliding_decay_deviation",
    "sliding_reach_time_error",
    "sliding_trajectories",
    "spiral_radius_ratios",
    "switching_spiral",
    "total_variation",
    "x_axis_crossings",
]

RTOL = 1e-10
ATOL = 1e-12
_METHOD = "DOP853"

DEFAULT_K = 2.0
DEFAULT_ELLIPSE_STARTS = ((0.5, 0.0), (1.0, 0.0), (1.5, 0.0), (0.0, 2.5))
DEFAULT_K1 = 0.5
DEFAULT_K2 = 2.0
DEFAULT_LAMBDA = 4.0
DEFAULT_K_SLIDING = 5.0
DEFAULT_SLIDING_STARTS = ((1.0, 0.0), (-0.6, 0.0), (0.2, 3.0), (0.8, -5.0))


# --------------------------------------------------------------------------- data types


@dataclass(frozen=True)
class PhaseTrajectory:
    """A trajectory of the double integrator in the phase plane.

    Attributes
    ----------
    t : ndarray, shape (m,)
        Time, s.
    x : ndarray, shape (m,)
        Position, m.
    xdot : ndarray, shape (m,)
        Velocity, m/s.
    switch_t : ndarray
        Times at which the control law switched, s (empty for a fixed law).
    """

    t: np.ndarray
    x: np.ndarray
    xdot: np.ndarray
    switch_t: np.ndarray = field(default_factory=lambda: np.empty(0))

    @property
    def radius(self) -> np.ndarray:
        """Distance to the origin of ``(x, xdot)`` (numerically, m and m/s alike)."""
        return np.hypot(self.x, self.xdot)


@dataclass(frozen=True)
class SlidingTrajectory:
    """Error trajectory reaching and sliding on ``edot = -lambda e``.

    Attributes
    ----------
    t : ndarray, shape (m,)
        Time, s (includes ``t_reach``).
    e, edot : ndarray, shape (m,)
        Error (rad) and its rate (rad/s).
    t_reach : float
        Time at which ``s = edot + lambda e`` reached 0, s.
    e_reach : float
        Error at ``t_reach``, rad.
    s0 : float
        Initial sliding variable, rad/s.
    lam : float
        Slope of the sliding line, 1/s.
    K : float
        Switching gain, rad/s^2.
    """

    t: np.ndarray
    e: np.ndarray
    edot: np.ndarray
    t_reach: float
    e_reach: float
    s0: float
    lam: float
    K: float


@dataclass(frozen=True)
class ChatteringRun:
    """One sampled first-order sliding loop (figs. 4.5 / 4.6).

    Attributes
    ----------
    t : ndarray, shape (n,)
        Control instants ``k T``, s.
    s : ndarray, shape (n,)
        Sliding variable at the instants, rad/s.
    tau : ndarray, shape (n,)
        Switching torque held over ``[t[k], t[k] + T)``, N m.
    d : ndarray, shape (n,)
        Disturbance torque at the instants, N m.
    switch : str
        ``"sign"`` or ``"sat"``.
    phi : float
        Boundary-layer width, rad/s.
    """

    t: np.ndarray
    s: np.ndarray
    tau: np.ndarray
    d: np.ndarray
    switch: str
    phi: float


# --------------------------------------------------------------------------- fig. 4.1


def ellipse_trajectories(
    k: float = DEFAULT_K,
    starts: tuple[tuple[float, float], ...] = DEFAULT_ELLIPSE_STARTS,
    periods: float = 1.0,
    n_points: int = 400,
) -> list[PhaseTrajectory]:
    """Integrate ``xdd = -k x`` from each start (fig. 4.1).

    Parameters
    ----------
    k : float
        Feedback gain, 1/s^2, ``> 0``.
    starts : sequence of (x0, xdot0)
        Initial conditions, m and m/s.
    periods : float
        Duration in periods ``2 pi / sqrt(k)``.
    n_points : int
        Samples per trajectory.

    Returns
    -------
    list of PhaseTrajectory
        Integrated with ``solve_ivp`` (DOP853, rtol 1e-10, atol 1e-12).
    """
    k = _positive("k", k)
    t_end = _positive("periods", periods) * 2 * np.pi / np.sqrt(k)
    t_eval = np.linspace(0.0, t_end, int(n_points))
    out = []
    for x0, v0 in starts:
        sol = solve_ivp(
            lambda _t, y: (y[1], -k * y[0]),
            (0.0, t_end),
            (float(x0), float(v0)),
            method=_METHOD,
            t_eval=t_eval,
            rtol=RTOL,
            atol=ATOL,
        )
        out.append(PhaseTrajectory(sol.t, sol.y[0], sol.y[1]))
    return out


def ellipse_invariant_spread(
    k: float = DEFAULT_K,
    starts: tuple[tuple[float, float], ...] = DEFAULT_ELLIPSE_STARTS,
    periods: float = 1.0,
) -> np.ndarray:
    """Relative variation of ``c = xdot^2 + k x^2`` along each fig. 4.1 trajectory.

    Parameters
    ----------
    k, starts, periods
        As in :func:`ellipse_trajectories`.

    Returns
    -------
    ndarray, shape (len(starts),)
        ``(max c - min c) / c(0)`` per trajectory (dimensionless); 0 for an exact ellipse.
    """
    spreads = []
    for tr in ellipse_trajectories(k, starts, periods):
        c = tr.xdot**2 + k * tr.x**2
        spreads.append((c.max() - c.min()) / c[0])
    return np.asarray(spreads)


# --------------------------------------------------------------------------- fig. 4.2


def switching_spiral(
    k1: float = DEFAULT_K1,
    k2: float = DEFAULT_K2,
    x0: float = 1.0,
    xdot0: float = 0.0,
    n_quarters: int = 12,
    points_per_quarter: int = 200,
) -> PhaseTrajectory:
    """Double integrator under the switching law of eq. 4.4 (fig. 4.2).

    ``u = -k1 x`` while ``x xdot < 0`` and ``u = -k2 x`` while ``x xdot > 0``.  The run is
    integrated arc by arc: a ``k1`` arc ends when it meets the xdot-axis (``x = 0``), a
    ``k2`` arc when it meets the x-axis (``xdot = 0``), located by ``solve_ivp`` events
    (DOP853, rtol 1e-10, atol 1e-12); the law then switches and the crossed coordinate is
    set to exactly 0.

    Parameters
    ----------
    k1, k2 : float
        Gains, 1/s^2, with ``0 < k1 < 1 < k2``.
    x0, xdot0 : float
        Initial state, m and m/s, not the origin.
    n_quarters : int
        Number of arcs (quadrants visited).
    points_per_quarter : int
        Samples per arc.

    Returns
    -------
    PhaseTrajectory
        With ``switch_t`` the switching times, s.
    """
    k1 = _positive("k1", k1)
    k2 = _positive("k2", k2)
    if not (k1 < 1.0 < k2):
        raise ParameterError(f"`k1`, `k2` must satisfy 0 < k1 < 1 < k2, got {k1!r}, {k2!r}")
    y = np.array([float(x0), float(xdot0)])
    if not np.all(np.isfinite(y)) or not y.any():
        raise ParameterError(f"`x0`, `xdot0` must be finite and not both 0, got {y.tolist()!r}")
    p = y[0] * y[1]
    # which law acts first: on the x-axis the motion heads to the origin (k1 region)
    use_k1 = p < 0 or (p == 0 and y[1] == 0)

    def ev_x(_t, z):
        return z[0]

    def ev_v(_t, z):
        return z[1]

    ev_x.terminal = True
    ev_v.terminal = True

    ts, xs, vs, switches = [np.array([0.0])], [y[:1]], [y[1:]], []
    t0 = 0.0
    for _ in range(int(n_quarters)):
        k = k1 if use_k1 else k2
        event = ev_x if use_k1 else ev_v
        sol = solve_ivp(
            lambda _t, z, k=k: (z[1], -k * z[0]),
            (t0, t0 + np.pi / np.sqrt(k)),
            y,
            method=_METHOD,
            events=event,
            dense_output=True,
            rtol=RTOL,
            atol=ATOL,
        )
        if sol.status != 1:  # pragma: no cover - the event always occurs in half a period
            raise RuntimeError("switching_spiral: the arc did not reach the switching axis")
        t1 = float(sol.t_events[0][0])
        y1 = np.array(sol.y_events[0][0], dtype=float)
        y1[0 if use_k1 else 1] = 0.0
        tt = np.linspace(t0, t1, int(points_per_quarter) + 1)[1:]
        zz = sol.sol(tt)
        zz[:, -1] = y1
        ts.append(tt)
        xs.append(zz[0])
        vs.append(zz[1])
        switches.append(t1)
        t0, y = t1, y1
        use_k1 = not use_k1
    return PhaseTrajectory(
        np.concatenate(ts), np.concatenate(xs), np.concatenate(vs), np.asarray(switches)
    )


def x_axis_crossings(traj: PhaseTrajectory) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where a trajectory crosses the x-axis (``xdot = 0``), after its first sample.

    A crossing is a sample with ``xdot`` exactly 0 or a sign change of ``xdot`` between two
    samples (then linearly interpolated).

    Parameters
    ----------
    traj : PhaseTrajectory
        Trajectory to scan.

    Returns
    -------
    t : ndarray
        Crossing times, s.
    x : ndarray
        Positions at the crossings, m.
    radius : ndarray
        Distances to the origin at the crossings (``|x|``).
    """
    sg = np.sign(traj.xdot)
    t_c, x_c = [], []
    for i in range(1, sg.size):
        if sg[i] == 0:
            t_c.append(traj.t[i])
            x_c.append(traj.x[i])
        elif i + 1 < sg.size and sg[i] * sg[i + 1] < 0:
            f = traj.xdot[i] / (traj.xdot[i] - traj.xdot[i + 1])
            t_c.append(traj.t[i] + f * (traj.t[i + 1] - traj.t[i]))
            x_c.append(traj.x[i] + f * (traj.x[i + 1] - traj.x[i]))
    x_arr = np.asarray(x_c, dtype=float)
    return np.asarray(t_c, dtype=float), x_arr, np.abs(x_arr)


def spiral_radius_ratios(traj: PhaseTrajectory | None = None) -> np.ndarray:
    """Ratio of the radius at each x-axis crossing to the one before (fig. 4.2).

    Parameters
    ----------
    traj : PhaseTrajectory, optional
        Default :func:`switching_spiral` with its defaults.

    Returns
    -------
    ndarray
        ``r[j + 1] / r[j]`` over successive crossings; ``sqrt(k1 / k2)`` in closed form.
    """
    if traj is None:
        traj = switching_spiral()
    _, _, r = x_axis_crossings(traj)
    return r[1:] / r[:-1]


# --------------------------------------------------------------------------- figs. 4.3 / 4.4


def sliding_trajectories(
    lam: float = DEFAULT_LAMBDA,
    K: float = DEFAULT_K_SLIDING,
    starts: tuple[tuple[float, float], ...] = DEFAULT_SLIDING_STARTS,
    t_end: float = 2.5,
    n_points: int = 500,
) -> list[SlidingTrajectory]:
    """Reaching and sliding phases of ``edd = -lambda edot - K sign(s)`` (figs. 4.3, 4.4).

    Reaching phase: ``sign(s)`` is constant (= ``sign(s(0))``) until the terminal event
    ``s = 0``.  Sliding phase: the equivalent dynamics ``edd = -lambda edot`` from the
    reaching point.  Both with ``solve_ivp`` (DOP853, rtol 1e-10, atol 1e-12).

    Parameters
    ----------
    lam : float
        Slope of the sliding line, 1/s.
    K : float
        Switching gain, rad/s^2.
    starts : sequence of (e0, edot0)
        Initial error (rad) and rate (rad/s).
    t_end : float
        Duration, s, longer than every reaching time ``|s0| / K``.
    n_points : int
        Samples on the uniform grid (``t_reach`` is added).

    Returns
    -------
    list of SlidingTrajectory
    """
    lam = _positive("lam", lam)
    K = _positive("K", K)
    t_end = _positive("t_end", t_end)

    def on_line(_t, z):
        return z[1] + lam * z[0]

    on_line.terminal = True
    out = []
    for e0, v0 in starts:
        y0 = np.array([float(e0), float(v0)])
        s0 = float(y0[1] + lam * y0[0])
        if abs(s0) / K >= t_end:
            raise ParameterError(
                f"`t_end` must exceed the reaching time |s0|/K = {abs(s0) / K!r} s, got {t_end!r}"
            )
        sigma = float(np.sign(s0))
        if sigma != 0.0:
            reach = solve_ivp(
                lambda _t, z, sigma=sigma: (z[1], -lam * z[1] - K * sigma),
                (0.0, t_end),
                y0,
                method=_METHOD,
                events=on_line,
                dense_output=True,
                rtol=RTOL,
                atol=ATOL,
            )
            t_r = float(reach.t_events[0][0])
            y_r = np.array(reach.y_events[0][0], dtype=float)
        else:
            reach, t_r, y_r = None, 0.0, y0
        slide = solve_ivp(
            lambda _t, z: (z[1], -lam * z[1]),
            (t_r, t_end),
            y_r,
            method=_METHOD,
            dense_output=True,
            rtol=RTOL,
            atol=ATOL,
        )
        t = np.union1d(np.linspace(0.0, t_end, int(n_points)), [t_r])
        z = np.empty((2, t.size))
        before = t < t_r
        if reach is not None:
            z[:, before] = reach.sol(t[before])
        z[:, ~before] = slide.sol(t[~before])
        z[:, t == t_r] = y_r[:, None]
        out.append(SlidingTrajectory(t, z[0], z[1], t_r, float(y_r[0]), s0, lam, K))
    return out


def sliding_decay_deviation(trajs: list[SlidingTrajectory] | None = None) -> float:
    """Largest deviation of the sliding-phase error from the exponential law.

    Parameters
    ----------
    trajs : list of SlidingTrajectory, optional
        Default :func:`sliding_trajectories` with its defaults.

    Returns
    -------
    float
        ``max |e(t) - e(t_r) exp(-lambda (t - t_r))|`` over ``t >= t_r`` and all
        trajectories, rad.
    """
    if trajs is None:
        trajs = sliding_trajectories()
    dev = 0.0
    for tr in trajs:
        m = tr.t >= tr.t_reach
        law = tr.e_reach * np.exp(-tr.lam * (tr.t[m] - tr.t_reach))
        dev = max(dev, float(np.max(np.abs(tr.e[m] - law))))
    return dev


def sliding_reach_time_error(trajs: list[SlidingTrajectory] | None = None) -> float:
    """Largest deviation of the reaching time from its closed form ``|s0| / K``.

    Parameters
    ----------
    trajs : list of SlidingTrajectory, optional
        Default :func:`sliding_trajectories` with its defaults.

    Returns
    -------
    float
        ``max |t_reach - |s0| / K|`` over the trajectories, s (``sdot = -K sign s``).
    """
    if trajs is None:
        trajs = sliding_trajectories()
    return max(abs(tr.t_reach - abs(tr.s0) / tr.K) for tr in trajs)


# --------------------------------------------------------------------------- figs. 4.5 / 4.6


def chattering_runs(
    K: float = 5.0,
    J: float = 1.0,
    phi: float = 0.1,
    T: float = 1e-3,
    t_end: float = 2.0,
    s0: float = 0.5,
    D: float = 2.0,
    f_d: float = 0.5,
) -> dict[str, ChatteringRun]:
    """The sampled loop ``J sdot = -(tau + d)``, ``tau = K switch(s / phi)`` (figs. 4.5, 4.6).

    Exact zero-order-hold propagation: ``s[k+1] = s[k] - (T tau[k] + int d dt) / J`` with
    ``int_{kT}^{(k+1)T} D sin(w t) dt = D (cos w t_k - cos w t_{k+1}) / w``.

    Parameters
    ----------
    K : float
        Switching gain, N m, ``> D`` so that the surface is reached.
    J : float
        Inertia, kg m^2.
    phi : float
        Boundary-layer width of ``sat``, rad/s.
    T : float
        Control period, s.
    t_end : float
        Duration, s.
    s0 : float
        Initial sliding variable, rad/s.
    D, f_d : float
        Disturbance amplitude (N m) and frequency (Hz).

    Returns
    -------
    dict
        ``{"sign": ChatteringRun, "sat": ChatteringRun}``.
    """
    K, J, phi, T, t_end = (
        _positive(n, v) for n, v in (("K", K), ("J", J), ("phi", phi), ("T", T), ("t_end", t_end))
    )
    if not (0.0 <= D < K):
        raise ParameterError(f"`D` must satisfy 0 <= D < K = {K!r}, got {D!r}")
    n = int(round(t_end / T))
    t = np.arange(n + 1) * T
    w = 2 * np.pi * float(f_d)
    d = D * np.sin(w * t)
    d_int = D * (np.cos(w * t[:-1]) - np.cos(w * t[1:])) / w if w > 0 else np.zeros(n)
    runs = {}
    for name in ("sign", "sat"):
        s = np.empty(n)
        tau = np.empty(n)
        sk = float(s0)
        for k in range(n):
            x = sk / phi
            u = K * (np.sign(x) if name == "sign" else min(1.0, max(-1.0, x)))
            s[k] = sk
            tau[k] = u
            sk = sk - (T * u + d_int[k]) / J
        runs[name] = ChatteringRun(t[:-1].copy(), s, tau, d[:-1].copy(), name, phi)
    return runs


def total_variation(tau: np.ndarray) -> float:
    """Total variation ``sum |tau[k] - tau[k-1]|`` of a sampled torque, N m."""
    tau = np.asarray(tau, dtype=float)
    return float(np.sum(np.abs(np.diff(tau))))


# --------------------------------------------------------------------------- checks


def chapter4_checks() -> dict[str, float]:
    """The numbers the report quotes for chapter 4 (default examples).

    Returns
    -------
    dict of str to float
        ``ellipse_invariant_spread`` (max relative variation of ``xdot^2 + k x^2``, 1);
        ``spiral_radius_ratio_expected`` (``sqrt(k1 / k2)``), ``spiral_radius_ratio_<j>``
        (radius at x-axis crossing ``j + 1`` over crossing ``j``), ``spiral_radius_ratio_max``
        and ``spiral_radius_ratio_max_error``; ``sliding_reach_time_error`` (s) and
        ``sliding_decay_deviation`` (rad); ``tv_sign``, ``tv_sat`` (total variation of the
        torque, N m), ``tv_rate_sign``, ``tv_rate_sat`` (N m/s) and ``tv_ratio`` (sign / sat).
    """
    out: dict[str, float] = {}
    out["ellipse_invariant_spread"] = float(np.max(ellipse_invariant_spread()))
    ratios = spiral_radius_ratios(switching_spiral())
    expected = float(np.sqrt(DEFAULT_K1 / DEFAULT_K2))
    out["spiral_radius_ratio_expected"] = expected
    for j, r in enumerate(ratios, start=1):
        out[f"spiral_radius_ratio_{j}"] = float(r)
    out["spiral_radius_ratio_max"] = float(np.max(ratios))
    out["spiral_radius_ratio_max_error"] = float(np.max(np.abs(ratios - expected)))
    trajs = sliding_trajectories()
    out["sliding_reach_time_error"] = float(sliding_reach_time_error(trajs))
    out["sliding_decay_deviation"] = float(sliding_decay_deviation(trajs))
    runs = chattering_runs()
    for name, run in runs.items():
        tv = total_variation(run.tau)
        out[f"tv_{name}"] = tv
        out[f"tv_rate_{name}"] = float(tv / (run.t[-1] - run.t[0]))
    out["tv_ratio"] = out["tv_sign"] / out["tv_sat"]
    return out


# --------------------------------------------------------------------------- drawing


def _figure(fig: Figure | None, nrows: int = 1, figsize=(6.4, 4.8), sharex: bool = False):
    from matplotlib.figure import Figure

    if fig is None:
        fig = Figure(figsize=figsize, layout="constrained")
    axes = fig.subplots(nrows, 1, sharex=sharex, squeeze=False)[:, 0]
    return fig, axes


def _axes_cross(ax) -> None:
    ax.axhline(0.0, color="0.6", lw=0.8, zorder=0)
    ax.axvline(0.0, color="0.6", lw=0.8, zorder=0)


def draw_fig4_1(
    trajs: list[PhaseTrajectory] | None = None, k: float = DEFAULT_K, fig: Figure | None = None
) -> Figure:
    """Draw thesis fig. 4.1: phase portraits of ``xdd = -k x`` (closed ellipses).

    Parameters
    ----------
    trajs : list of PhaseTrajectory, optional
        Default :func:`ellipse_trajectories` ``(k)``.
    k : float
        Gain used for the legend, 1/s^2.
    fig : Figure, optional
        Figure to draw on (a new one by default).

    Returns
    -------
    Figure
    """
    if trajs is None:
        trajs = ellipse_trajectories(k)
    fig, (ax,) = _figure(fig)
    _axes_cross(ax)
    for tr in trajs:
        c = tr.xdot[0] ** 2 + k * tr.x[0] ** 2
        ax.plot(tr.x, tr.xdot, lw=1.5, label=f"$c$ = {c:.3g}")
        ax.plot(tr.x[0], tr.xdot[0], "ko", ms=4)
    ax.set_xlabel("position $x$ (m)")
    ax.set_ylabel(r"velocity $\dot x$ (m/s)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(title=rf"$\dot x^2 + {k:g}\,x^2 = c$", fontsize="small")
    fig.suptitle(rf"Thesis fig. 4.1 — double integrator, $u = -{k:g}\,x$: closed ellipses")
    return fig


def draw_fig4_2(
    traj: PhaseTrajectory | None = None,
    k1: float = DEFAULT_K1,
    k2: float = DEFAULT_K2,
    fig: Figure | None = None,
) -> Figure:
    """Draw thesis fig. 4.2: the switched double integrator spiralling into the origin.

    Parameters
    ----------
    traj : PhaseTrajectory, optional
        Default :func:`switching_spiral` ``(k1, k2)``.
    k1, k2 : float
        Gains used for the labels, 1/s^2.
    fig : Figure, optional
        Figure to draw on.

    Returns
    -------
    Figure
    """
    if traj is None:
        traj = switching_spiral(k1, k2)
    fig, (ax,) = _figure(fig)
    _axes_cross(ax)
    ax.plot(traj.x, traj.xdot, lw=1.5, color="C0", label="trajectory")
    _, xc, _ = x_axis_crossings(traj)
    ax.plot(xc, np.zeros_like(xc), "o", color="C3", ms=4, label="x-axis crossings")
    ax.plot(traj.x[0], traj.xdot[0], "ko", ms=4, label="start")
    ax.set_xlabel("position $x$ (m)")
    ax.set_ylabel(r"velocity $\dot x$ (m/s)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(
        title=rf"$u=-{k1:g}x$ if $x\dot x<0$, else $u=-{k2:g}x$",
        fontsize="small",
        loc="upper right",
    )
    fig.suptitle("Thesis fig. 4.2 — switching law: spiral into the origin")
    return fig


def draw_fig4_3(trajs: list[SlidingTrajectory] | None = None, fig: Figure | None = None) -> Figure:
    """Draw thesis fig. 4.3: phase portrait with the sliding line ``edot = -lambda e``.

    Parameters
    ----------
    trajs : list of SlidingTrajectory, optional
        Default :func:`sliding_trajectories`.
    fig : Figure, optional
        Figure to draw on.

    Returns
    -------
    Figure
    """
    if trajs is None:
        trajs = sliding_trajectories()
    lam = trajs[0].lam
    fig, (ax,) = _figure(fig)
    _axes_cross(ax)
    emax = max(float(np.max(np.abs(tr.e))) for tr in trajs) * 1.15
    el = np.array([-emax, emax])
    ax.plot(el, -lam * el, "k--", lw=1.2, label=rf"$s = 0$: $\dot e = -{lam:g}\,e$")
    for i, tr in enumerate(trajs):
        ax.plot(tr.e, tr.edot, lw=1.5, color=f"C{i}")
        ax.plot(tr.e[0], tr.edot[0], "o", color=f"C{i}", ms=4)
        ax.plot(tr.e_reach, -lam * tr.e_reach, "x", color=f"C{i}", ms=7)
    ax.plot([], [], "kx", label="reaching point")
    ax.set_xlabel("error $e$ (rad)")
    ax.set_ylabel(r"error rate $\dot e$ (rad/s)")
    ax.legend(fontsize="small")
    fig.suptitle("Thesis fig. 4.3 — phase portrait of the sliding surface s = 0")
    return fig


def draw_fig4_4(trajs: list[SlidingTrajectory] | None = None, fig: Figure | None = None) -> Figure:
    """Draw thesis fig. 4.4: error decay ``e(t_r) exp(-lambda (t - t_r))`` on the line.

    Parameters
    ----------
    trajs : list of SlidingTrajectory, optional
        Default :func:`sliding_trajectories`.
    fig : Figure, optional
        Figure to draw on.

    Returns
    -------
    Figure
    """
    if trajs is None:
        trajs = sliding_trajectories()
    fig, (ax,) = _figure(fig)
    ax.axhline(0.0, color="0.6", lw=0.8, zorder=0)
    for i, tr in enumerate(trajs):
        ax.plot(tr.t, tr.e, lw=1.5, color=f"C{i}")
        m = tr.t >= tr.t_reach
        law = tr.e_reach * np.exp(-tr.lam * (tr.t[m] - tr.t_reach))
        ax.plot(tr.t[m], law, ":", color="k", lw=1.2)
        ax.axvline(tr.t_reach, color=f"C{i}", lw=0.6, ls="--")
    ax.plot([], [], "k:", label=r"$e(t_r)\,e^{-\lambda (t - t_r)}$")
    ax.plot([], [], "k--", lw=0.6, label="reaching time $t_r$")
    ax.set_xlabel("time $t$ (s)")
    ax.set_ylabel("error $e$ (rad)")
    ax.legend(fontsize="small")
    fig.suptitle(rf"Thesis fig. 4.4 — error dynamics on s = 0, $\lambda$ = {trajs[0].lam:g} 1/s")
    return fig


def _draw_chattering(run: ChatteringRun, fig: Figure | None, title: str) -> Figure:
    fig, (ax_t, ax_s) = _figure(fig, nrows=2, figsize=(6.4, 5.6), sharex=True)
    ax_t.plot(run.t, run.tau, lw=0.6, color="C0", label=r"switching torque $\tau$")
    ax_t.plot(run.t, -run.d, "k--", lw=1.0, label=r"equivalent torque $-d$")
    ax_t.set_ylabel(r"torque $\tau$ (N m)")
    ax_t.legend(fontsize="small", loc="upper right")
    if run.switch == "sign":
        # zoom on 20 samples: the torque flips between +-K at the sample rate
        k0 = run.t.size // 2
        sl = slice(k0, k0 + 20)
        ins = ax_t.inset_axes((0.62, 0.08, 0.34, 0.36))
        ins.step(run.t[sl], run.tau[sl], where="post", lw=0.8, color="C0")
        ins.set_title("zoom, 20 samples", fontsize="x-small")
        ins.tick_params(labelsize="xx-small")
        ax_t.legend(fontsize="small", loc="upper left")
    ax_s.plot(run.t, run.s, lw=0.8, color="C1", label="$s$")
    if run.switch == "sat":
        ax_s.axhspan(
            -run.phi, run.phi, color="0.9", zorder=0, label=rf"$|s| \leq \phi$ = {run.phi:g}"
        )
    else:
        ax_s.axhline(0.0, color="0.6", lw=0.8, zorder=0)
    ax_s.set_xlabel("time $t$ (s)")
    ax_s.set_ylabel("sliding variable $s$ (rad/s)")
    ax_s.legend(fontsize="small", loc="upper right")
    fig.suptitle(title)
    return fig


def draw_fig4_5(run: ChatteringRun | None = None, fig: Figure | None = None) -> Figure:
    """Draw thesis fig. 4.5: chattering torque with ``sign`` (sampled at ``T``).

    Parameters
    ----------
    run : ChatteringRun, optional
        Default ``chattering_runs()["sign"]``.
    fig : Figure, optional
        Figure to draw on.

    Returns
    -------
    Figure
    """
    if run is None:
        run = chattering_runs()["sign"]
    return _draw_chattering(run, fig, "Thesis fig. 4.5 — chattering in SMC (sign)")


def draw_fig4_6(run: ChatteringRun | None = None, fig: Figure | None = None) -> Figure:
    """Draw thesis fig. 4.6: smooth torque with a boundary layer (``sat``).

    Parameters
    ----------
    run : ChatteringRun, optional
        Default ``chattering_runs()["sat"]``.
    fig : Figure, optional
        Figure to draw on.

    Returns
    -------
    Figure
    """
    if run is None:
        run = chattering_runs()["sat"]
    return _draw_chattering(
        run, fig, rf"Thesis fig. 4.6 — SMC with boundary layer (sat, $\phi$ = {run.phi:g} rad/s)"
    )


def chapter4_figures() -> dict[str, Figure]:
    """All chapter-4 figures with the default examples, keyed ``"fig4_1"`` ... ``"fig4_6"``."""
    sliding = sliding_trajectories()
    runs = chattering_runs()
    return {
        "fig4_1": draw_fig4_1(),
        "fig4_2": draw_fig4_2(),
        "fig4_3": draw_fig4_3(sliding),
        "fig4_4": draw_fig4_4(sliding),
        "fig4_5": draw_fig4_5(runs["sign"]),
        "fig4_6": draw_fig4_6(runs["sat"]),
    }


# --------------------------------------------------------------------------- helpers


def _positive(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"`{name}` must be a number, got {value!r}") from None
    if not np.isfinite(v) or v <= 0:
        raise ParameterError(f"`{name}` must be finite and > 0, got {value!r}")
    return v
