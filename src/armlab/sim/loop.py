"""The one stepping loop of armlab: N arms, fixed-step RK4, sampled controller.

This file is the single source of the loop.  It is compiled once per controller law:
:mod:`armlab.sim.kernels` writes a copy of this source whose only difference is the
import line marked ``CONTROL_LAW`` below, so that numba can inline the law into the loop
and cache the machine code on disk.  Imported as it is, the loop runs the open-loop law.

Layout: every per-arm quantity is stored structure-of-arrays, one row per field and one
column per arm (``plant`` is (9, N), ``x0`` is (4, N), ...), so that the innermost loop runs
over arms and vectorises.  Arms are processed in blocks of ``BLOCK``; each block runs its
whole time loop (keeping its state in cache), blocks run in parallel threads.

Per control period ``Tc = n_sub h`` the loop: takes the sines and cosines of the measured
angles (shared with RK4's first stage), calls the law, clips the torque to ``tau_max``,
accumulates the metrics, records on request, and then integrates the plant ``n_sub`` RK4
steps of ``h`` seconds with the torque held (zero-order hold).  Disturbances are evaluated
at the RK4 stage times ``t``, ``t + h/2`` and ``t + h``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from armlab.control._law import zero_law as control_law  # CONTROL_LAW
from armlab.model.dynamics import accel
from armlab.numerics.fastmath import sincos
from armlab.numerics.rng import hash_normal, hash_uniform

BLOCK = 512

# Rows of the recorded trajectory, ``rec[field, sample, arm]``.
REC_FIELDS = (
    "q1", "q2", "qd1", "qd2", "qdd1", "qdd2", "tau1", "tau2", "tau_sw1", "tau_sw2",
    "s1", "s2", "d1", "d2", "est1", "est2",
)  # fmt: skip

# Rows of the per-joint metric accumulators, ``acc[row, joint, arm]``.
ACC_FIELDS = (
    "sum_e2", "max_e", "sum_e2_after", "max_e_after", "sum_abs_e", "sum_t_abs_e",
    "sum_tau2", "peak_tau", "sum_dtau", "sum_hp2", "last_outside",
)  # fmt: skip
A_SUM_E2, A_MAX_E, A_SUM_E2_AFTER, A_MAX_E_AFTER, A_SUM_ABS_E, A_SUM_T_ABS_E = range(6)
A_SUM_TAU2, A_PEAK_TAU, A_SUM_DTAU, A_SUM_HP2, A_LAST_OUTSIDE = range(6, 11)

# Rows of the per-joint disturbance parameters, ``dpar[row, joint, arm]``.
DIST_FIELDS = (
    "table_scale", "const", "step_time", "step_value", "sin_amp", "sin_omega", "sin_phase",
    "uniform_low", "uniform_high", "uniform_hold", "normal_mean", "normal_std", "normal_hold",
)  # fmt: skip
(
    D_TAB, D_CONST, D_STEP_T, D_STEP_V, D_SIN_A, D_SIN_W, D_SIN_P,
    D_UNI_LO, D_UNI_HI, D_UNI_HOLD, D_GAU_MU, D_GAU_SD, D_GAU_HOLD,
) = range(13)  # fmt: skip
# Which kinds a batch uses, ``dflags[kind]``.
F_TAB, F_STEP, F_SIN, F_UNI, F_GAU = range(5)

# Status codes of ``status[arm]``.
OK, NONFINITE, LIMIT = 0, 1, 2


@njit(cache=True, error_model="numpy")
def _disturbance(m, h, i0, nb, dtab, dtab_idx, dpar, seeds, dflags, rnd_n, rnd_v, out1, out2):
    """Disturbance torques (N m) of arms ``i0 .. i0+nb`` at ``t = m h / 2`` into ``out``."""
    t = 0.5 * m * h
    for j in range(nb):
        i = i0 + j
        out1[j] = dpar[D_CONST, 0, i]
        out2[j] = dpar[D_CONST, 1, i]
    if dflags[F_TAB]:
        for j in range(nb):
            i = i0 + j
            tb = dtab_idx[i]
            out1[j] += dpar[D_TAB, 0, i] * dtab[tb, m, 0]
            out2[j] += dpar[D_TAB, 1, i] * dtab[tb, m, 1]
    if dflags[F_STEP]:
        for j in range(nb):
            i = i0 + j
            out1[j] += dpar[D_STEP_V, 0, i] * (1.0 if t >= dpar[D_STEP_T, 0, i] else 0.0)
            out2[j] += dpar[D_STEP_V, 1, i] * (1.0 if t >= dpar[D_STEP_T, 1, i] else 0.0)
    if dflags[F_SIN]:
        for j in range(nb):
            i = i0 + j
            out1[j] += dpar[D_SIN_A, 0, i] * math.sin(dpar[D_SIN_W, 0, i] * t + dpar[D_SIN_P, 0, i])
            out2[j] += dpar[D_SIN_A, 1, i] * math.sin(dpar[D_SIN_W, 1, i] * t + dpar[D_SIN_P, 1, i])
    if dflags[F_UNI] or dflags[F_GAU]:
        for j in range(nb):
            i = i0 + j
            for jt in range(2):
                acc = 0.0
                if dflags[F_UNI]:
                    n = int(math.floor(t / dpar[D_UNI_HOLD, jt, i]))
                    if n != rnd_n[0, jt, j]:
                        u = hash_uniform(seeds[i], jt, n)
                        lo = dpar[D_UNI_LO, jt, i]
                        rnd_v[0, jt, j] = lo + (dpar[D_UNI_HI, jt, i] - lo) * u
                        rnd_n[0, jt, j] = n
                    acc += rnd_v[0, jt, j]
                if dflags[F_GAU]:
                    n = int(math.floor(t / dpar[D_GAU_HOLD, jt, i]))
                    if n != rnd_n[1, jt, j]:
                        z = hash_normal(seeds[i], 2 + jt, n)
                        rnd_v[1, jt, j] = dpar[D_GAU_MU, jt, i] + dpar[D_GAU_SD, jt, i] * z
                        rnd_n[1, jt, j] = n
                    acc += rnd_v[1, jt, j]
                if jt == 0:
                    out1[j] += acc
                else:
                    out2[j] += acc


@njit(cache=True, error_model="numpy")
def _run_block(
    i0, i1, plant, cpar, cstate, x0, ref, ref_idx, dtab, dtab_idx, dpar, seeds, dflags,
    tau_max, phi, h, n_sub, n_ctrl, k_after, sos, limits, rec_stride, rec, acc, status, fail,
):  # fmt: skip
    nb = i1 - i0
    Tc = h * n_sub
    # block-local contiguous copies: the arm loops below index them by j in range(nb)
    pl = np.ascontiguousarray(plant[:, i0:i1])
    cp = np.ascontiguousarray(cpar[:, i0:i1])
    cs = np.ascontiguousarray(cstate[:, i0:i1])
    tmax = np.ascontiguousarray(tau_max[:, i0:i1])
    ph = np.ascontiguousarray(phi[:, i0:i1])
    ridx = np.ascontiguousarray(ref_idx[i0:i1])
    shared_ref = ref.shape[0] == 1
    q1 = x0[0, i0:i1].copy()
    q2 = x0[1, i0:i1].copy()
    w1 = x0[2, i0:i1].copy()
    w2 = x0[3, i0:i1].copy()
    tau1 = np.zeros(nb)
    tau2 = np.zeros(nb)
    # sines and cosines of the measured state, shared by the law and RK4's first stage
    ts1 = np.empty(nb)
    tc1 = np.empty(nb)
    ts2 = np.empty(nb)
    tc2 = np.empty(nb)
    out = np.empty((6, nb))  # tau_sw1, tau_sw2, s1, s2, est1, est2
    rr = np.empty((6, nb))  # reference r1, r2, rd1, rd2, rdd1, rdd2
    smp = np.empty((4, nb))  # e1, e2, |tau1 - tau1_prev|, |tau2 - tau2_prev|
    da1 = np.empty(nb)  # disturbance at t
    da2 = np.empty(nb)
    dh1 = np.empty(nb)  # at t + h/2
    dh2 = np.empty(nb)
    dn1 = np.empty(nb)  # at t + h
    dn2 = np.empty(nb)
    rnd_n = np.full((2, 2, nb), -1, dtype=np.int64)
    rnd_v = np.zeros((2, 2, nb))
    zhp = np.zeros((4, 2, nb))  # high-pass filter state, 2 biquads x 2 delays
    ac = np.zeros((11, 2, nb))
    ac[A_LAST_OUTSIDE] = -1.0
    alive = np.ones(nb, dtype=np.bool_)
    n_rec = rec.shape[1]
    _disturbance(0, h, i0, nb, dtab, dtab_idx, dpar, seeds, dflags, rnd_n, rnd_v, da1, da2)

    for k in range(n_ctrl + 1):
        t = k * Tc
        after = 1.0 if k >= k_after else 0.0
        first = 1.0 if k > 0 else 0.0
        # ---- reference of every arm at this sample (shared: one load, broadcast) ----
        if shared_ref:
            for c in range(6):
                g = ref[0, k, c]
                for j in range(nb):
                    rr[c, j] = g
        else:
            for j in range(nb):
                ri = ridx[j]
                for c in range(6):
                    rr[c, j] = ref[ri, k, c]
        # ---- controller, torque limits, metrics (vectorised over arms) ----
        _control(nb, t, Tc, cp, cs, rr, tmax, q1, q2, w1, w2, ts1, tc1, ts2, tc2, tau1, tau2,
                 out, smp)  # fmt: skip
        _metrics(nb, t, after, first, tau1, tau2, out, smp, ph, ac, zhp, sos)
        # ---- recording (decimated, on request) ----
        if n_rec > 0 and k % rec_stride == 0 and k // rec_stride < n_rec:
            kr = k // rec_stride
            for j in range(nb):
                i = i0 + j
                a1, a2 = accel(
                    pl[0, j], pl[1, j], pl[2, j], pl[3, j], pl[4, j], pl[5, j], pl[6, j],
                    pl[7, j], pl[8, j], tc1[j], ts2[j], tc2[j], tc1[j] * tc2[j] - ts1[j] * ts2[j],
                    w1[j], w2[j], tau1[j] + da1[j], tau2[j] + da2[j],
                )  # fmt: skip
                rec[0, kr, i] = q1[j]
                rec[1, kr, i] = q2[j]
                rec[2, kr, i] = w1[j]
                rec[3, kr, i] = w2[j]
                rec[4, kr, i] = a1
                rec[5, kr, i] = a2
                rec[6, kr, i] = tau1[j]
                rec[7, kr, i] = tau2[j]
                for f in range(4):
                    rec[8 + f, kr, i] = out[f, j]
                rec[12, kr, i] = da1[j]
                rec[13, kr, i] = da2[j]
                rec[14, kr, i] = out[4, j]
                rec[15, kr, i] = out[5, j]
        if k == n_ctrl:
            break
        # ---- plant: n_sub RK4 steps with the torque held ----
        for sub in range(n_sub):
            m = 2 * (k * n_sub + sub)
            _disturbance(m + 1, h, i0, nb, dtab, dtab_idx, dpar, seeds, dflags, rnd_n, rnd_v, dh1, dh2)
            _disturbance(m + 2, h, i0, nb, dtab, dtab_idx, dpar, seeds, dflags, rnd_n, rnd_v, dn1, dn2)
            if sub > 0:
                for j in range(nb):
                    ts1[j], tc1[j] = sincos(q1[j])
                    ts2[j], tc2[j] = sincos(q2[j])
            _rk4(nb, h, pl, q1, q2, w1, w2, ts1, tc1, ts2, tc2, tau1, tau2,
                 da1, da2, dh1, dh2, dn1, dn2)  # fmt: skip
            for j in range(nb):
                da1[j] = dn1[j]
                da2[j] = dn2[j]
        # ---- divergence: mark, keep the failing state, restart the arm at rest ----
        n_bad = 0
        for j in range(nb):
            size = abs(q1[j]) + abs(q2[j])
            rate = abs(w1[j]) + abs(w2[j])
            n_bad += 0 if (size <= limits[0] and rate <= limits[1]) else 1
        if n_bad > 0:
            t_next = (k + 1) * Tc
            for j in range(nb):
                bad_f = not (np.isfinite(q1[j]) and np.isfinite(q2[j])
                             and np.isfinite(w1[j]) and np.isfinite(w2[j]))  # fmt: skip
                bad_l = (abs(q1[j]) > limits[0] or abs(q2[j]) > limits[0]
                         or abs(w1[j]) > limits[1] or abs(w2[j]) > limits[1])  # fmt: skip
                if bad_f or bad_l:
                    i = i0 + j
                    if alive[j]:
                        alive[j] = False
                        status[i] = NONFINITE if bad_f else LIMIT
                        fail[0, i] = t_next
                        fail[1, i] = q1[j]
                        fail[2, i] = q2[j]
                        fail[3, i] = w1[j]
                        fail[4, i] = w2[j]
                    q1[j] = 0.0
                    q2[j] = 0.0
                    w1[j] = 0.0
                    w2[j] = 0.0
    for j in range(nb):
        i = i0 + j
        for r in range(11):
            acc[r, 0, i] = ac[r, 0, j]
            acc[r, 1, i] = ac[r, 1, j]
        for r in range(cs.shape[0]):
            cstate[r, i] = cs[r, j]
        x0[0, i] = q1[j]
        x0[1, i] = q2[j]
        x0[2, i] = w1[j]
        x0[3, i] = w2[j]


@njit(cache=True, error_model="numpy")
def _control(nb, t, Tc, cp, cs, rr, tmax, q1, q2, w1, w2, ts1, tc1, ts2, tc2,
             tau1, tau2, out, smp):  # fmt: skip
    """Call the law for every arm of the block and clip its torque to the limits.

    Writes the new torque to ``tau``, the law's other outputs to ``out`` and the samples
    the metrics need (errors and torque increments) to ``smp``.
    """
    for j in range(nb):
        x1 = q1[j]
        x2 = q2[j]
        s1, c1 = sincos(x1)
        s2, c2 = sincos(x2)
        ts1[j] = s1
        tc1[j] = c1
        ts2[j] = s2
        tc2[j] = c2
        r1 = rr[0, j]
        r2 = rr[1, j]
        u1, u2, sw1, sw2, sv1, sv2, e1, e2 = control_law(
            cp, cs, j, t, Tc, x1, x2, w1[j], w2[j], s1, c1, s2, c2,
            s1 * c2 + c1 * s2, c1 * c2 - s1 * s2, r1, r2, rr[2, j], rr[3, j], rr[4, j], rr[5, j],
        )  # fmt: skip
        m1 = tmax[0, j]
        m2 = tmax[1, j]
        u1 = m1 if u1 > m1 else (-m1 if u1 < -m1 else u1)
        u2 = m2 if u2 > m2 else (-m2 if u2 < -m2 else u2)
        out[0, j] = sw1
        out[1, j] = sw2
        out[2, j] = sv1
        out[3, j] = sv2
        out[4, j] = e1
        out[5, j] = e2
        smp[0, j] = r1 - x1
        smp[1, j] = r2 - x2
        smp[2, j] = abs(u1 - tau1[j])
        smp[3, j] = abs(u2 - tau2[j])
        tau1[j] = u1
        tau2[j] = u2


@njit(cache=True, error_model="numpy")
def _metrics(nb, t, after, first, tau1, tau2, out, smp, ph, ac, zhp, sos):
    """Accumulate the metrics of one sample (rows of ``ACC_FIELDS``).

    Split into short loops over arms: each touches few arrays, so that LLVM's runtime
    alias checks stay within its limits and every loop vectorises.
    """
    for jt in range(2):
        e = smp[jt]
        for j in range(nb):
            x = e[j]
            ae = abs(x)
            ac[A_SUM_E2, jt, j] += x * x
            ac[A_SUM_E2_AFTER, jt, j] += after * x * x
            ac[A_SUM_ABS_E, jt, j] += ae
            ac[A_SUM_T_ABS_E, jt, j] += t * ae
        for j in range(nb):
            ae = abs(e[j])
            ac[A_MAX_E, jt, j] = max(ac[A_MAX_E, jt, j], ae)
            ac[A_MAX_E_AFTER, jt, j] = max(ac[A_MAX_E_AFTER, jt, j], after * ae)
        u = tau1 if jt == 0 else tau2
        du = smp[2 + jt]
        for j in range(nb):
            ac[A_SUM_TAU2, jt, j] += u[j] * u[j]
            ac[A_PEAK_TAU, jt, j] = max(ac[A_PEAK_TAU, jt, j], abs(u[j]))
            ac[A_SUM_DTAU, jt, j] += first * du[j]
        sv = out[2 + jt]
        for j in range(nb):
            lo = ac[A_LAST_OUTSIDE, jt, j]
            ac[A_LAST_OUTSIDE, jt, j] = t if abs(sv[j]) > ph[jt, j] else lo
        # 4th-order Butterworth high-pass: two biquads in transposed direct form II
        z0 = zhp[0, jt]
        z1 = zhp[1, jt]
        z2 = zhp[2, jt]
        z3 = zhp[3, jt]
        hp = ac[A_SUM_HP2, jt]
        for j in range(nb):
            x = u[j]
            y = sos[0, 0] * x + z0[j]
            z0[j] = sos[0, 1] * x - sos[0, 4] * y + z1[j]
            z1[j] = sos[0, 2] * x - sos[0, 5] * y
            y2 = sos[1, 0] * y + z2[j]
            z2[j] = sos[1, 1] * y - sos[1, 4] * y2 + z3[j]
            z3[j] = sos[1, 2] * y - sos[1, 5] * y2
            hp[j] += y2 * y2


@njit(cache=True, error_model="numpy")
def _rk4(nb, h, pl, q1, q2, w1, w2, ts1, tc1, ts2, tc2, tau1, tau2,
         da1, da2, dh1, dh2, dn1, dn2):  # fmt: skip
    """One classical RK4 step of ``h`` s for every arm of the block, torque held."""
    hh = 0.5 * h
    h6 = h / 6.0
    for j in range(nb):
        pa1 = pl[0, j]
        pa2 = pl[1, j]
        pa3 = pl[2, j]
        pg1 = pl[3, j]
        pg2 = pl[4, j]
        pb1 = pl[5, j]
        pb2 = pl[6, j]
        pf1 = pl[7, j]
        pf2 = pl[8, j]
        x1 = q1[j]
        x2 = q2[j]
        v1 = w1[j]
        v2 = w2[j]
        s1 = ts1[j]
        c1 = tc1[j]
        s2 = ts2[j]
        c2 = tc2[j]
        # stage 1
        k1a, k1b = accel(pa1, pa2, pa3, pg1, pg2, pb1, pb2, pf1, pf2,
                         c1, s2, c2, c1 * c2 - s1 * s2, v1, v2,
                         tau1[j] + da1[j], tau2[j] + da2[j])  # fmt: skip
        # stage 2
        u1 = v1 + hh * k1a
        u2 = v2 + hh * k1b
        s1, c1 = sincos(x1 + hh * v1)
        s2, c2 = sincos(x2 + hh * v2)
        k2a, k2b = accel(pa1, pa2, pa3, pg1, pg2, pb1, pb2, pf1, pf2,
                         c1, s2, c2, c1 * c2 - s1 * s2, u1, u2,
                         tau1[j] + dh1[j], tau2[j] + dh2[j])  # fmt: skip
        # stage 3
        z1 = v1 + hh * k2a
        z2 = v2 + hh * k2b
        s1, c1 = sincos(x1 + hh * u1)
        s2, c2 = sincos(x2 + hh * u2)
        k3a, k3b = accel(pa1, pa2, pa3, pg1, pg2, pb1, pb2, pf1, pf2,
                         c1, s2, c2, c1 * c2 - s1 * s2, z1, z2,
                         tau1[j] + dh1[j], tau2[j] + dh2[j])  # fmt: skip
        # stage 4
        p1 = v1 + h * k3a
        p2 = v2 + h * k3b
        s1, c1 = sincos(x1 + h * z1)
        s2, c2 = sincos(x2 + h * z2)
        k4a, k4b = accel(pa1, pa2, pa3, pg1, pg2, pb1, pb2, pf1, pf2,
                         c1, s2, c2, c1 * c2 - s1 * s2, p1, p2,
                         tau1[j] + dn1[j], tau2[j] + dn2[j])  # fmt: skip
        q1[j] = x1 + h6 * (v1 + 2.0 * (u1 + z1) + p1)
        q2[j] = x2 + h6 * (v2 + 2.0 * (u2 + z2) + p2)
        w1[j] = v1 + h6 * (k1a + 2.0 * (k2a + k3a) + k4a)
        w2[j] = v2 + h6 * (k1b + 2.0 * (k2b + k3b) + k4b)


@njit(cache=True, parallel=True, error_model="numpy")
def run_batch(
    plant, cpar, cstate, x0, ref, ref_idx, dtab, dtab_idx, dpar, seeds, dflags,
    tau_max, phi, h, n_sub, n_ctrl, k_after, sos, limits, rec_stride, rec, acc, status, fail,
):  # fmt: skip
    """Run N arms; see the module docstring.  ``x0`` is overwritten with the final state."""
    n = plant.shape[1]
    n_blocks = (n + BLOCK - 1) // BLOCK
    for b in prange(n_blocks):
        i0 = b * BLOCK
        i1 = min(n, i0 + BLOCK)
        _run_block(
            i0, i1, plant, cpar, cstate, x0, ref, ref_idx, dtab, dtab_idx, dpar, seeds, dflags,
            tau_max, phi, h, n_sub, n_ctrl, k_after, sos, limits, rec_stride, rec, acc, status,
            fail,
        )  # fmt: skip
