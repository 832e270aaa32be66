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


# ---- unmodelled dynamics: the same written out again in plain Python ------------------
_M64 = (1 << 64) - 1


def _splitmix_uniform(seed: int, stream: int, index: int) -> float:
    """SplitMix64's finaliser (Steele et al. 2014) on ``seed + (stream+1) G + index N``."""
    x = (seed + (stream + 1) * 0x9E3779B97F4A7C15 + index * 0xD1B54A32D192ED03) & _M64
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & _M64
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & _M64
    x = x ^ (x >> 31)
    return (x >> 11) * 2.0**-53


def gauss(seed: int, stream: int, index: int, second: bool = False) -> float:
    """Box-Muller of two counter-based uniforms: its first output (``second``: its
    second, the sine)."""
    u1 = _splitmix_uniform(seed, 2 * stream, index)
    u2 = _splitmix_uniform(seed, 2 * stream + 1, index)
    trig = math.sin if second else math.cos
    return math.sqrt(-2.0 * math.log(1.0 - u1)) * trig(2.0 * math.pi * u2)


def simulate_oracle_unmodelled(plant, nominal, ref, *, q0, t_final, h, n_sub, K, lam, phi,
                               switch, unmodelled, qd0=(0.0, 0.0), seed=0, dist=None):  # fmt: skip
    """The SMC run with actuator, delays, sensor and Stribeck friction, from the physical
    equations of docs/model.md section 8 (actuator written in its own variables: torque,
    torque rate, or current and PI integral), one RK4 of the whole state per step.

    Returns a dict of (n, 2) arrays ``q qd tau tau_act q_meas qd_meas`` and ``t``.
    """
    act, sen, fr, dl = (unmodelled.actuator, unmodelled.sensor, unmodelled.friction,
                        unmodelled.delay)  # fmt: skip
    Tc = h * n_sub
    n_ctrl = int(round(t_final / Tc))
    model = act.model
    jr = np.array([act.gear_ratio[j] ** 2 * act.rotor_inertia[j] if model == "dc_motor" else 0.0
                   for j in range(2)])  # fmt: skip
    b = np.array([plant.b1, plant.b2])
    fc = np.array([plant.fc1, plant.fc2])
    dist = dist or (lambda t: np.zeros(2))

    def friction(qd):
        out = np.zeros(2)
        for j in range(2):
            level = fc[j]
            if fr.fs[j] > 0:
                level = fc[j] + (fr.fs[j] - fc[j]) * math.exp(-((qd[j] / fr.vs[j]) ** 2))
            eps = fr.coulomb_eps[j]
            sg = math.tanh(qd[j] / eps) if eps > 0 else float(np.sign(qd[j]))
            out[j] = level * sg + b[j] * qd[j]
        return out

    def torque(xa, u):
        """Torque at the joints from the actuator state (and its input, model none)."""
        if model == "none":
            return u.copy()
        if model == "dc_motor":
            return np.array([act.gear_ratio[j] * act.torque_constant[j] * xa[j, 0]
                             for j in range(2)])  # fmt: skip
        return xa[:, 0].copy()

    def act_rate(xa, u, qd):
        dx = np.zeros((2, 2))
        for j in range(2):
            if model == "first_order":
                dx[j, 0] = (u[j] - xa[j, 0]) / act.time_constant[j]
            elif model == "second_order":
                w, z = act.natural_frequency[j], act.damping[j]
                dx[j, 0] = xa[j, 1]
                dx[j, 1] = w * w * (u[j] - xa[j, 0]) - 2 * z * w * xa[j, 1]
            elif model == "dc_motor":
                R, L = act.resistance[j], act.inductance[j]
                n, kt, ke = act.gear_ratio[j], act.torque_constant[j], act.back_emf_constant[j]
                wc = act.current_loop_bandwidth[j]
                i, integral = xa[j]
                i_ref = u[j] / (n * kt)
                volt = L * wc * (i_ref - i) + R * wc * integral
                dx[j, 0] = (volt - R * i - ke * n * qd[j]) / L
                dx[j, 1] = i_ref - i
        return dx

    def f(t, q, qd, xa, u):
        tq = torque(xa, u)
        M = plant.mass_matrix(q) + np.diag(jr)
        rhs = tq + dist(t) - plant.coriolis_matrix(q, qd) @ qd - plant.gravity(q) - friction(qd)
        return qd, np.linalg.solve(M, rhs), act_rate(xa, u, qd)

    rate = np.array(act.rate_limit)

    def ramp(ur, ud, s):
        out = np.empty(2)
        for j in range(2):
            if rate[j] == math.inf:
                out[j] = ud[j]
            else:
                out[j] = ur[j] + min(max(ud[j] - ur[j], -rate[j] * s), rate[j] * s)
        return out

    quantum = [2 * math.pi / c if c > 0 else 0.0 for c in sen.counts_per_rev]
    alpha = [1 - math.exp(-2 * math.pi * fcut * Tc) for fcut in sen.velocity_cutoff]
    q = np.array(q0, dtype=float)
    qd = np.array(qd0, dtype=float)
    xa = np.zeros((2, 2))
    ur = np.zeros(2)
    vf = qd.copy()
    qm_prev = np.zeros(2)
    meas, cmds = [], []
    out = {k: [] for k in ("t", "q", "qd", "tau", "tau_act", "q_meas", "qd_meas")}
    for k in range(n_ctrl + 1):
        t = k * Tc
        qm, vm = np.empty(2), np.empty(2)
        for j in range(2):
            x = q[j]
            if quantum[j] > 0:
                x = quantum[j] * math.floor(x / quantum[j] + 0.5)
            if sen.angle_noise[j] > 0:
                x += sen.angle_noise[j] * gauss(seed, 4 + j, k)
            if sen.velocity == "difference":
                if k > 0:
                    vf[j] += alpha[j] * ((x - qm_prev[j]) / Tc - vf[j])
                v = vf[j]
            else:
                v = qd[j]
            if sen.rate_noise[j] > 0:
                v += sen.rate_noise[j] * gauss(seed, 4 + j, k, second=True)
            qm[j], vm[j] = x, v
        qm_prev = qm.copy()
        meas.append((qm, vm))
        qs, vs = meas[max(k - dl.measurement_periods, 0)]
        r, rd, rdd = (a[0] for a in ref.evaluate(np.array([t])))
        tau, _ = smc_torque(nominal, qs, vs, r, rd, rdd, K, lam, phi, switch)
        cmds.append(tau)
        kd = k - dl.command_periods
        ud = cmds[kd] if kd >= 0 else np.zeros(2)
        for key, v in (("t", t), ("q", q.copy()), ("qd", qd.copy()), ("tau", tau),
                       ("tau_act", torque(xa, ramp(ur, ud, 0.0))), ("q_meas", qs),
                       ("qd_meas", vs)):  # fmt: skip
            out[key].append(v)
        if k == n_ctrl:
            break
        for sub in range(n_sub):
            t0 = t + sub * h
            u1, u2, u4 = ramp(ur, ud, 0.0), ramp(ur, ud, h / 2), ramp(ur, ud, h)
            k1 = f(t0, q, qd, xa, u1)
            k2 = f(t0 + h / 2, q + h / 2 * k1[0], qd + h / 2 * k1[1], xa + h / 2 * k1[2], u2)
            k3 = f(t0 + h / 2, q + h / 2 * k2[0], qd + h / 2 * k2[1], xa + h / 2 * k2[2], u2)
            k4 = f(t0 + h, q + h * k3[0], qd + h * k3[1], xa + h * k3[2], u4)
            q = q + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            qd = qd + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
            xa = xa + h / 6 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2])
            ur = u4
    return {k: np.array(v) for k, v in out.items()}
