"""The LPRS against an independent simulation of relay feedback; the DF against the LPRS.

The reference simulation (``relay_sim``) integrates ``x' = A x + B u(t - theta)``,
``y = C x``, ``u = K sign(-y)`` exactly: between events the state moves by the matrix
exponential of the augmented system, the relay's switches are located by root finding on
the exact solution, and the delayed input changes at ``t_switch + theta`` split the steps.
Nothing of armlab's loop is used; only the plant's transfer function is shared, written
here again as polynomials.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import linalg, optimize, signal

from armlab.analysis import JointLoop, describing_function, lprs, lprs_oscillation
from armlab.errors import ParameterError

C_INV, LAM, K = 1.389, 4.0, 24.0  # joint 1 of the thesis arm at q0 = (0.2, 0.2), table 6.2


def plain_relay_tf(actuator: str, tau: float = 0.0, wn: float = 0.0, zeta: float = 0.0,
                   computed_torque: bool = False):  # fmt: skip
    """Numerators of ``sigma / u`` and ``q / u`` over one denominator, ``G = N / D``:
    ``c (s + lambda) N / (s^2 D)`` and ``c N / (s^2 D)`` (the plain relay), or with the
    computed-torque term and no delay ``c (s + lambda) N / (s (s D + lambda N))``."""
    if actuator == "none":
        g_num, g_den = [1.0], [1.0]
    elif actuator == "first_order":
        g_num, g_den = [1.0], [tau, 1.0]
    else:
        g_num, g_den = [wn**2], [1.0, 2 * zeta * wn, wn**2]
    if computed_torque:
        inner = np.polyadd(np.polymul([1.0, 0.0], g_den), LAM * np.asarray(g_num))
        den = np.polymul([1.0, 0.0], inner)
    else:
        den = np.polymul(g_den, [1.0, 0.0, 0.0])
    num_q = C_INV * np.asarray(g_num)
    num_s = np.polymul(num_q, [1.0, LAM])
    return num_s, num_q, den


def relay_sim(num_s, num_q, den, theta: float, k: float, t_end: float, h: float):
    """Times at which ``u`` switches from -K to +K, and every (t, sigma, q) sample: the
    fixed steps of ``h``, the input changes and the switches."""
    a, b, c_s, _ = signal.tf2ss(num_s, den)  # one realisation, two outputs on one state
    _, _, c_q, _ = signal.tf2ss(num_q, den)
    c_s, c_q = c_s[0], c_q[0]
    n = a.shape[0]
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n], aug[:n, n] = a, b[:, 0]
    # exp(aug dt) for dt = h 2^-j, j = 0..40: any dt in [0, h] is a product of these, by
    # its binary digits (to h 2^-40), with no expm call inside the loop
    phis = [linalg.expm(aug * (h * 2.0**-j)) for j in range(41)]

    def step(x, u, dt):
        z = np.append(x, u)
        if dt is None:
            z = phis[0] @ z
        else:
            r = dt / h
            for j in range(1, 41):
                if r >= 2.0**-j:
                    r -= 2.0**-j
                    z = phis[j] @ z
        return z[:n]

    # start near the operating point: sigma = 1e-3 rad/s and q = 0 (the least-squares state;
    # from exact rest the relay would switch infinitely often at t = 0)
    x = np.linalg.lstsq(np.vstack([c_s, c_q]), np.array([-1e-3, 0.0]), rcond=None)[0]
    t = 0.0
    relay = k  # sign(sigma)
    plant_u = relay
    pending: list[tuple[float, float]] = []  # (time, new plant input)
    rises: list[float] = []
    rec: list[tuple[float, float, float]] = []
    while t < t_end:
        t_next, dt_step = t + h, None
        if pending and pending[0][0] < t_next:
            t_next, dt_step = pending[0][0], pending[0][0] - t
        x_new = step(x, plant_u, dt_step)
        y_new = c_s @ x_new
        if -math.copysign(1.0, y_new) * relay < 0 and y_new != 0.0:
            x0, t0, u0 = x, t, plant_u
            dt = optimize.brentq(lambda d, x0=x0, u0=u0: c_s @ step(x0, u0, d), 0.0,
                                 t_next - t0, xtol=1e-15, rtol=1e-14)  # fmt: skip
            t, x = t0 + dt, step(x0, u0, dt)
            relay = -relay
            if relay > 0:
                rises.append(t)
            if theta == 0.0:
                plant_u = relay
            else:
                pending.append((t + theta, relay))
        else:
            t, x = t_next, x_new
            if pending and t >= pending[0][0]:
                plant_u = pending.pop(0)[1]
        rec.append((t, -(c_s @ x), c_q @ x))
    return np.asarray(rises), np.asarray(rec)


CASES = [
    ("none", {}, 1.0e-3, False),
    ("first_order", {"tau": 2e-3}, 0.5e-3, False),
    ("second_order", {"wn": 300.0, "zeta": 0.7}, 0.0, False),
    ("second_order", {"wn": 300.0, "zeta": 0.7}, 0.0, True),
]


@pytest.mark.parametrize(("actuator", "pars", "theta", "ct"), CASES)
def test_lprs_equals_simulated_relay(actuator, pars, theta, ct):
    loop = JointLoop(c=C_INV, lam=LAM, delay=theta, actuator=actuator, computed_torque=ct,
                     time_constant=pars.get("tau", 0.005),
                     natural_frequency=pars.get("wn", 300.0),
                     damping=pars.get("zeta", 0.7))  # fmt: skip
    pred = lprs_oscillation(loop, K)
    num_s, num_q, den = plain_relay_tf(actuator, **pars, computed_torque=ct)
    rises, rec = relay_sim(num_s, num_q, den, theta, K, 25 * pred.period, pred.period / 200)
    periods = np.diff(rises)[-10:]
    period = periods[-1]
    assert np.ptp(periods) < 1e-6 * period  # converged to the limit cycle
    # exact up to the truncation (omega_error) and the root finding of both sides
    assert abs(2 * math.pi / period - pred.omega) <= 1e-6 * pred.omega + pred.omega_error
    last = rec[(rec[:, 0] >= rises[-2]) & (rec[:, 0] <= rises[-1])]
    # amplitudes: samples every T/200 plus every event; a smooth crest is missed by at most
    # (2 pi / 200)^2 / 2 = 5e-4 of the amplitude.  The angle still drifts slowly (its mean
    # decays as exp(-lambda t) in the sliding mode): its straight line over the period goes.
    tt = (last[:, 0] - last[0, 0]) / (last[-1, 0] - last[0, 0])
    q = last[:, 2] - (last[-1, 2] - last[0, 2]) * tt
    assert 0.5 * np.ptp(last[:, 1]) == pytest.approx(pred.amplitude_s, rel=1e-3)
    assert 0.5 * np.ptp(q) == pytest.approx(pred.amplitude_q, rel=1e-3)


def test_df_against_lprs_integrator_with_delay():
    # W = c e^{-theta s} / s (lambda -> 0): the exact oscillation is a triangle of sigma
    # with period 4 theta and amplitude c K theta; its fundamental is 8 / pi^2 of the peak,
    # and the angle (a parabolic wave, the triangle's integral) 32 / pi^3 of its peak.
    theta = 1e-3
    loop = JointLoop(c=C_INV, lam=1e-6, delay=theta)
    df, ex = describing_function(loop, K), lprs_oscillation(loop, K)
    assert ex.omega == pytest.approx(math.pi / (2 * theta), rel=1e-6)
    assert ex.amplitude_s == pytest.approx(C_INV * K * theta, rel=1e-4)
    assert df.omega == pytest.approx(ex.omega, rel=1e-5)
    assert df.amplitude_s / ex.amplitude_s == pytest.approx(8 / math.pi**2, rel=1e-4)
    assert df.amplitude_q / ex.amplitude_q == pytest.approx(32 / math.pi**3, rel=1e-4)


def test_df_first_order_lag_limit():
    # docs/chattering.md section 3: for a first-order lag much slower than the delay
    # (tau >> theta, lambda -> 0) Im J ~ (pi^4/96)/x - (pi^2/8) x in x = Omega sqrt(tau
    # theta): LPRS at x = pi/sqrt(12), the DF at x = 1; amplitude ratios 8/(3 pi) (s, a
    # parabolic wave) and 4/(sqrt(3) pi) (the angle, one integral further)
    tau, theta = 100.0, 1e-6
    loop = JointLoop(c=C_INV, lam=1e-6, delay=theta, actuator="first_order", time_constant=tau)
    df, ex = describing_function(loop, K), lprs_oscillation(loop, K)
    x = math.sqrt(tau * theta)
    assert ex.omega * x == pytest.approx(math.pi / math.sqrt(12), rel=1e-3)
    assert df.omega * x == pytest.approx(1.0, rel=1e-3)
    assert df.omega / ex.omega == pytest.approx(2 * math.sqrt(3) / math.pi, rel=1e-3)
    assert df.amplitude_s / ex.amplitude_s == pytest.approx(8 / (3 * math.pi), rel=1e-3)
    assert df.amplitude_q / ex.amplitude_q == pytest.approx(4 / (math.sqrt(3) * math.pi),
                                                            rel=1e-3)  # fmt: skip


def _ratios(loop, k=K):
    df, ex = describing_function(loop, k), lprs_oscillation(loop, k)
    return df.omega / ex.omega, df.amplitude_s / ex.amplitude_s, df.amplitude_q / ex.amplitude_q


@pytest.mark.parametrize("c", [C_INV, 10.0])
def test_df_within_derived_bounds_of_lprs(c):
    # docs/chattering.md section 3: with a delay and / or a first-order lag the DF / LPRS
    # ratios lie between the two closed-form limits (relative degree 1: 1, 8/pi^2, 32/pi^3;
    # a slow lag: 2 sqrt(3)/pi, 8/(3 pi), 4/(sqrt(3) pi)), here over the thesis loop
    cases = [{"delay": d} for d in (1e-4, 1e-3, 5e-3)]
    cases += [{"actuator": "first_order", "time_constant": tau, "delay": d}
              for tau in (1e-4, 1e-3, 1e-2, 1e-1, 1.0) for d in (0.0, 3e-4, 2e-3)]  # fmt: skip
    w_hi = 2 * math.sqrt(3) / math.pi
    lo_s, hi = 8 / math.pi**2, 32 / math.pi**3
    lo_q = 4 / (math.sqrt(3) * math.pi)
    seen = []
    for kw in cases:
        w, a_s, a_q = _ratios(JointLoop(c=c, lam=LAM, period=1e-4, **kw))
        assert 1.0 - 1e-6 <= w <= w_hi, (kw, w)
        assert lo_s - 1e-4 <= a_s <= hi, (kw, a_s)
        assert lo_q <= a_q <= hi, (kw, a_q)
        seen.append((w, a_q))
    # and the range is used: the slow lag comes within 1 % of the derived limits
    assert max(w for w, _ in seen) > 0.99 * w_hi
    assert min(a for _, a in seen) < 1.01 * lo_q


def test_df_second_order_envelope():
    # docs/chattering.md section 3: no bound for second-order actuators; damping 0.7 keeps
    # the DF within -1 .. +2 % in frequency, s 0.8 .. 1, angle 0.95 .. 1.05; a lightly
    # damped fast actuator and an overdamped slow one put it far off
    for wn in (30.0, 300.0, 3000.0, 1e4):
        for d in (0.0, 5e-4, 5e-3):
            loop = JointLoop(c=C_INV, lam=LAM, period=1e-4, delay=d, actuator="second_order",
                             natural_frequency=wn)  # fmt: skip
            w, a_s, a_q = _ratios(loop)
            assert 0.99 <= w <= 1.02 and 0.8 <= a_s <= 1.0 and 0.95 <= a_q <= 1.05, (wn, d)
    w, _, a_q = _ratios(JointLoop(c=C_INV, lam=LAM, delay=5e-4, actuator="second_order",
                                  natural_frequency=1e4, damping=0.3))  # fmt: skip
    assert w < 0.93 and a_q > 1.2
    w, _, a_q = _ratios(JointLoop(c=C_INV, lam=LAM, delay=5e-3, actuator="second_order",
                                  natural_frequency=56.0, damping=1.5))  # fmt: skip
    assert w > 1.04 and a_q < 0.89


def test_lprs_series_and_errors():
    loop = JointLoop(c=C_INV, lam=LAM, delay=1e-3)
    ex = lprs_oscillation(loop, K)
    j = lprs(loop, ex.omega)
    assert abs(j.imag) <= ex.tail + 1e-12
    assert ex.gain == pytest.approx(-1 / (2 * j.real))
    assert ex.omega_error < 1e-4 * ex.omega
    with pytest.raises(ParameterError, match="no self-oscillation"):
        lprs_oscillation(JointLoop(c=C_INV, lam=LAM), K)  # ideal sliding: no delay, no lag
    with pytest.raises(ParameterError, match="`K`"):
        describing_function(loop, -1.0)
    with pytest.raises(ParameterError, match="`actuator`"):
        JointLoop(c=1.0, actuator="dc")
    with pytest.raises(ParameterError, match="`delay`"):
        JointLoop(c=1.0, delay=-1e-3)


def test_loop_from_arm_gains():
    from armlab.model import TwoLinkArm

    arm = TwoLinkArm()
    minv = np.linalg.inv(arm.mass_matrix(np.array([0.2, 0.2])))
    alone = JointLoop.from_arm(arm, (0.2, 0.2), 1)
    assert alone.c == pytest.approx(minv[1, 1])
    both = JointLoop.from_arm(arm, (0.2, 0.2), 0, coupled_gains=(24.0, 19.0))
    assert both.c == pytest.approx((abs(minv[0, 0]) * 24 + abs(minv[0, 1]) * 19) / 24)
    with pytest.raises(ParameterError, match="`coupled_gains`"):
        JointLoop.from_arm(arm, (0.2, 0.2), 0, coupled_gains=(24.0, -1.0))
    with pytest.raises(ParameterError, match="`joint`"):
        JointLoop.from_arm(arm, (0.2, 0.2), 2)
