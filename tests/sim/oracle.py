"""A plain-Python implementation of one simulation, the oracle for the compiled loop.

It shares nothing with :mod:`armlab.sim.loop` but the model class: dynamics through
``TwoLinkArm.forward_dynamics`` (NumPy), libm sin/cos, the thesis SMC written out again
from docs/model.md section 2, and its own RK4 with zero-order hold.

The plant's friction comes with ``forward_dynamics``: ``F = b qd + fc sign(qd)`` from
``TwoLinkArm.friction`` (``np.sign``, so no Coulomb torque at ``qd = 0``, the model's
convention; the loop's ``armlab.model.dynamics.sgn`` agrees), not from the loop's code.
``tests/sim/test_invariants.py`` checks it against the manipulator equation.
"""

from __future__ import annotations

import math

import numpy as np

from armlab.model import TwoLinkArm


def smc_torque(nominal: TwoLinkArm, q, qd, r, rd, rdd, K, lam, phi, switch):
    e = r - q
    ed = rd - qd
    s = ed + lam * e
    M = nominal.mass_matrix(q)
    C = nominal.coriolis_matrix(q, qd)
    G = nominal.gravity(q)
    tau_nom = M @ (rdd + lam * ed) + C @ qd + G
    x = s / phi
    if switch == "sign":
        w = np.sign(x)
    elif switch == "sat":
        w = np.clip(x, -1.0, 1.0)
    else:
        w = np.tanh(x)
    return tau_nom + K * w, s


def simulate_oracle(plant, nominal, ref, dist, *, q0, t_final, h, n_sub, K, lam, phi, switch,
                    qd0=(0.0, 0.0)):  # fmt: skip
    """Return sample times, q (n, 2) and tau (n, 2) of the SMC run."""
    n_ctrl = int(round(t_final / (h * n_sub)))
    q = np.array(q0, dtype=float)
    qd = np.array(qd0, dtype=float)
    ts, qs, taus = [], [], []
    for k in range(n_ctrl + 1):
        t = k * h * n_sub
        r, rd, rdd = (a[0] for a in ref.evaluate(np.array([t])))
        tau, _ = smc_torque(nominal, q, qd, r, rd, rdd, K, lam, phi, switch)
        ts.append(t)
        qs.append(q.copy())
        taus.append(tau.copy())
        if k == n_ctrl:
            break
        for sub in range(n_sub):
            t0 = t + sub * h

            def f(tt, qq, vv, tau=tau):
                return vv, plant.forward_dynamics(qq, vv, tau + dist(tt))

            k1q, k1v = f(t0, q, qd)
            k2q, k2v = f(t0 + h / 2, q + h / 2 * k1q, qd + h / 2 * k1v)
            k3q, k3v = f(t0 + h / 2, q + h / 2 * k2q, qd + h / 2 * k2v)
            k4q, k4v = f(t0 + h, q + h * k3q, qd + h * k3v)
            q = q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
            qd = qd + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    assert math.isfinite(q[0])
    return np.array(ts), np.array(qs), np.array(taus)
