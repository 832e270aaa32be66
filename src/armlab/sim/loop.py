"""The one stepping loop of armlab: N arms, fixed-step RK4, sampled controller.

This file is the single source of the loop.  It is compiled once per controller law:
:mod:`armlab.sim.kernels` writes a copy of this source whose only difference is the
import line marked ``CONTROL_LAW`` below, so that numba can inline the law into the loop
and cache the machine code on disk.  Imported as it is, the loop runs the open-loop law.

Layout: every per-arm quantity is stored structure-of-arrays, one row per field and one
column per arm (``plant`` is (9, N), ``x0`` is (4, N), ...), so that the innermost loop runs
over arms and vectorises.  Arms are processed in blocks of ``BLOCK``; each block copies its
columns into one block-local workspace (see "the block workspace" below), runs its whole
time loop there (keeping its state in cache) and copies the results back; blocks run in
parallel threads.

Per control period ``Tc = n_sub h`` the loop: calls the law, clips the torque to
``tau_max``, accumulates the metrics (one loop over the arms for the three), records on
request, and then integrates the plant ``n_sub`` RK4 steps of ``h`` seconds with the torque
held (zero-order hold).  Each RK4 step also takes the sines and cosines of its new state,
which the law and the next step's first stage share.  Disturbances are evaluated at the
RK4 stage times ``t``, ``t + h/2`` and ``t + h``.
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


# ---- the block workspace -------------------------------------------------------------
# All per-arm floats of a block live in one flat array ``W = np.zeros(N_ROWS * _RS)``:
# row ``r`` of arm ``j`` (``0 <= j < nb <= BLOCK``) is ``W[r * _RS + j]``.  The distances
# between rows are then compile-time constants, so LLVM proves that an arm loop's loads
# and stores never overlap and vectorises it without runtime alias checks (with one array
# per row it needed a check per pair of arrays and gave up).  The row stride ``_RS`` is
# ``BLOCK`` plus one cache line, not a multiple of 4 KiB: rows 4 KiB apart make every
# load that follows a store to another row wait for it (4K aliasing), which cost up to a
# third of the loop's time.  The controller's ``P`` and ``X`` stay 2-D (the law indexes
# ``P[row, i]``), allocated in the block with ``_RS`` columns for the same reasons.  The
# names below are offsets, ``row * _RS``:
#
#   rows     offset     content
#   0-8      _PL        plant, PLANT_FIELDS order (a1 a2 a3 g1 g2 b1 b2 fc1 fc2)
#   9-10     _TMAX      torque limit of joint 1, 2
#   11-12    _PHI       boundary-layer width of joint 1, 2 (metric last_outside)
#   13-18    _REF       reference at the sample: r1 r2 rd1 rd2 rdd1 rdd2
#   19-22    _Q1.._W2   state q1 q2 qd1 qd2
#   23-26    _S1.._C2   sin q1, cos q1, sin q2, cos q2 of the state (updated with it)
#   27-28    _TAU1,2    torque, held over the control period
#   29-34    _OUT       law outputs tau_sw1 tau_sw2 s1 s2 est1 est2
#   35-40    _DA1..     disturbance at t (_DA1, _DA2), t + h/2 (_DH*), t + h (_DN*)
#   41-44    _RND       held random value of kind (0 uniform, 1 normal), joint jt: row 2 kind + jt
#   45-52    _ZHP       high-pass filter delays of joint jt, delay d: row 4 jt + d
#   53-74    _AC        metric accumulators of joint jt, ACC_FIELDS row a: row 11 jt + a
#   75-100   _DPAR      disturbance parameters, DIST_FIELDS row r of joint jt: row 2 r + jt
_RS = BLOCK + 8  # row stride (float64 elements)
_PL = 0 * _RS
_TMAX = 9 * _RS
_PHI = 11 * _RS
_REF = 13 * _RS
_Q1, _Q2, _W1, _W2 = 19 * _RS, 20 * _RS, 21 * _RS, 22 * _RS
_S1, _C1, _S2, _C2 = 23 * _RS, 24 * _RS, 25 * _RS, 26 * _RS
_TAU1, _TAU2 = 27 * _RS, 28 * _RS
_OUT = 29 * _RS
_DA1, _DA2, _DH1, _DH2, _DN1, _DN2 = (r * _RS for r in range(35, 41))
_RND = 41 * _RS
_ZHP = 45 * _RS
_AC = 53 * _RS
_DPAR = 75 * _RS
N_ROWS = 101


@njit(cache=True, inline="always", error_model="numpy")
def _dp(r, jt):
    """Offset of the disturbance parameter ``DIST_FIELDS[r]`` of joint ``jt`` in ``W``."""
    return _DPAR + (2 * r + jt) * _RS


@njit(cache=True, error_model="numpy")
def _run_block(
    i0, i1, plant, cpar, cstate, x0, ref, ref_idx, dtab, dtab_idx, dpar, seeds, dflags,
    tau_max, phi, h, n_sub, n_ctrl, k_after, sos, limits, rec_stride, rec, acc, status, fail,
):  # fmt: skip
    # The steps below are closures: numba inlines them here and, unlike calls to other
    # functions, they add no reference counting of the arrays they use (an atomic
    # increment and decrement per array and call, which dominated small blocks).
    nb = i1 - i0
    Tc = h * n_sub
    hh = 0.5 * h
    h6 = h / 6.0
    # ---- block-local workspace (row map at the top of the module) ----
    W = np.zeros(N_ROWS * _RS)
    cp = np.zeros((cpar.shape[0], _RS))
    cs = np.zeros((cstate.shape[0], _RS))
    for j in range(nb):
        i = i0 + j
        for r in range(cpar.shape[0]):
            cp[r, j] = cpar[r, i]
        for r in range(cstate.shape[0]):
            cs[r, j] = cstate[r, i]
        for r in range(9):
            W[_PL + r * _RS + j] = plant[r, i]
        for jt in range(2):
            W[_TMAX + jt * _RS + j] = tau_max[jt, i]
            W[_PHI + jt * _RS + j] = phi[jt, i]
            W[_AC + (11 * jt + A_LAST_OUTSIDE) * _RS + j] = -1.0
            for r in range(13):
                W[_dp(r, jt) + j] = dpar[r, jt, i]
        W[_Q1 + j] = x0[0, i]
        W[_Q2 + j] = x0[1, i]
        W[_W1 + j] = x0[2, i]
        W[_W2 + j] = x0[3, i]
        s1, c1 = sincos(x0[0, i])
        s2, c2 = sincos(x0[1, i])
        W[_S1 + j] = s1
        W[_C1 + j] = c1
        W[_S2 + j] = s2
        W[_C2 + j] = c2
    ridx = ref_idx[i0:i1]
    shared_ref = ref.shape[0] == 1
    one_table = dtab.shape[0] == 1
    f_tab = dflags[F_TAB] != 0
    f_step = dflags[F_STEP] != 0
    f_sin = dflags[F_SIN] != 0
    f_uni = dflags[F_UNI] != 0
    f_gau = dflags[F_GAU] != 0
    rnd_n = np.full((2, 2, BLOCK), -1, dtype=np.int64)
    alive = np.ones(nb, dtype=np.bool_)
    # high-pass coefficients b0 b1 b2 a1 a2 of the two biquads
    sb00, sb01, sb02, sa01, sa02 = sos[0, 0], sos[0, 1], sos[0, 2], sos[0, 4], sos[0, 5]
    sb10, sb11, sb12, sa11, sa12 = sos[1, 0], sos[1, 1], sos[1, 2], sos[1, 4], sos[1, 5]
    q_lim = limits[0]
    qd_lim = limits[1]
    n_rec = rec.shape[1]

    def disturbance(m):
        """Disturbance torques (N m) at ``t = m h / 2`` into ``_DN*``, the old ones to ``_DH*``."""
        t = 0.5 * m * h
        for j in range(nb):
            W[_DH1 + j] = W[_DN1 + j]
            W[_DH2 + j] = W[_DN2 + j]
            W[_DN1 + j] = W[_dp(D_CONST, 0) + j]
            W[_DN2 + j] = W[_dp(D_CONST, 1) + j]
        if f_tab:
            if one_table:  # one table for the block: broadcast its value
                g1 = dtab[0, m, 0]
                g2 = dtab[0, m, 1]
                for j in range(nb):
                    W[_DN1 + j] += W[_dp(D_TAB, 0) + j] * g1
                    W[_DN2 + j] += W[_dp(D_TAB, 1) + j] * g2
            else:
                for j in range(nb):
                    tb = dtab_idx[i0 + j]
                    W[_DN1 + j] += W[_dp(D_TAB, 0) + j] * dtab[tb, m, 0]
                    W[_DN2 + j] += W[_dp(D_TAB, 1) + j] * dtab[tb, m, 1]
        if f_step:
            for j in range(nb):
                on1 = 1.0 if t >= W[_dp(D_STEP_T, 0) + j] else 0.0
                on2 = 1.0 if t >= W[_dp(D_STEP_T, 1) + j] else 0.0
                W[_DN1 + j] += W[_dp(D_STEP_V, 0) + j] * on1
                W[_DN2 + j] += W[_dp(D_STEP_V, 1) + j] * on2
        if f_sin:
            for j in range(nb):
                W[_DN1 + j] += W[_dp(D_SIN_A, 0) + j] * math.sin(
                    W[_dp(D_SIN_W, 0) + j] * t + W[_dp(D_SIN_P, 0) + j]
                )
                W[_DN2 + j] += W[_dp(D_SIN_A, 1) + j] * math.sin(
                    W[_dp(D_SIN_W, 1) + j] * t + W[_dp(D_SIN_P, 1) + j]
                )
        if f_uni or f_gau:
            for j in range(nb):
                i = i0 + j
                for jt in range(2):
                    a = 0.0
                    if f_uni:
                        n = int(math.floor(t / W[_dp(D_UNI_HOLD, jt) + j]))
                        if n != rnd_n[0, jt, j]:
                            u = hash_uniform(seeds[i], jt, n)
                            lo = W[_dp(D_UNI_LO, jt) + j]
                            W[_RND + jt * _RS + j] = lo + (W[_dp(D_UNI_HI, jt) + j] - lo) * u
                            rnd_n[0, jt, j] = n
                        a += W[_RND + jt * _RS + j]
                    if f_gau:
                        n = int(math.floor(t / W[_dp(D_GAU_HOLD, jt) + j]))
                        if n != rnd_n[1, jt, j]:
                            z = hash_normal(seeds[i], 2 + jt, n)
                            W[_RND + (2 + jt) * _RS + j] = (
                                W[_dp(D_GAU_MU, jt) + j] + W[_dp(D_GAU_SD, jt) + j] * z
                            )
                            rnd_n[1, jt, j] = n
                        a += W[_RND + (2 + jt) * _RS + j]
                    W[_DN1 + jt * _RS + j] += a

    def accumulate(a, z, j, t, after, first, e, u, du, sv, ph):
        """Add one sample of one joint of arm ``j`` to its metrics (rows of ``ACC_FIELDS``).

        ``a`` / ``z`` are the offsets of the joint's accumulators / filter delays, ``e`` the
        error, ``u`` the torque, ``du`` its change, ``sv`` the sliding variable, ``ph`` the
        boundary-layer width.
        """
        ae = abs(e)
        W[a + A_SUM_E2 * _RS + j] += e * e
        W[a + A_SUM_E2_AFTER * _RS + j] += after * e * e
        W[a + A_SUM_ABS_E * _RS + j] += ae
        W[a + A_SUM_T_ABS_E * _RS + j] += t * ae
        W[a + A_MAX_E * _RS + j] = max(W[a + A_MAX_E * _RS + j], ae)
        W[a + A_MAX_E_AFTER * _RS + j] = max(W[a + A_MAX_E_AFTER * _RS + j], after * ae)
        W[a + A_SUM_TAU2 * _RS + j] += u * u
        W[a + A_PEAK_TAU * _RS + j] = max(W[a + A_PEAK_TAU * _RS + j], abs(u))
        W[a + A_SUM_DTAU * _RS + j] += first * du
        lo = W[a + A_LAST_OUTSIDE * _RS + j]
        W[a + A_LAST_OUTSIDE * _RS + j] = t if abs(sv) > ph else lo
        # 4th-order Butterworth high-pass: two biquads in transposed direct form II
        y = sb00 * u + W[z + j]
        W[z + j] = sb01 * u - sa01 * y + W[z + _RS + j]
        W[z + _RS + j] = sb02 * u - sa02 * y
        y2 = sb10 * y + W[z + 2 * _RS + j]
        W[z + 2 * _RS + j] = sb11 * y - sa11 * y2 + W[z + 3 * _RS + j]
        W[z + 3 * _RS + j] = sb12 * y - sa12 * y2
        W[a + A_SUM_HP2 * _RS + j] += y2 * y2

    def control(t, after, first):
        """Law, torque clip and metrics of every arm at sample time ``t``: one loop."""
        for j in range(nb):
            x1 = W[_Q1 + j]
            x2 = W[_Q2 + j]
            s1 = W[_S1 + j]
            c1 = W[_C1 + j]
            s2 = W[_S2 + j]
            c2 = W[_C2 + j]
            r1 = W[_REF + j]
            r2 = W[_REF + _RS + j]
            u1, u2, sw1, sw2, sv1, sv2, e1, e2 = control_law(
                cp, cs, j, t, Tc, x1, x2, W[_W1 + j], W[_W2 + j], s1, c1, s2, c2,
                s1 * c2 + c1 * s2, c1 * c2 - s1 * s2, r1, r2, W[_REF + 2 * _RS + j],
                W[_REF + 3 * _RS + j], W[_REF + 4 * _RS + j], W[_REF + 5 * _RS + j],
            )  # fmt: skip
            m1 = W[_TMAX + j]
            m2 = W[_TMAX + _RS + j]
            u1 = m1 if u1 > m1 else (-m1 if u1 < -m1 else u1)
            u2 = m2 if u2 > m2 else (-m2 if u2 < -m2 else u2)
            W[_OUT + j] = sw1
            W[_OUT + _RS + j] = sw2
            W[_OUT + 2 * _RS + j] = sv1
            W[_OUT + 3 * _RS + j] = sv2
            W[_OUT + 4 * _RS + j] = e1
            W[_OUT + 5 * _RS + j] = e2
            du1 = abs(u1 - W[_TAU1 + j])
            du2 = abs(u2 - W[_TAU2 + j])
            W[_TAU1 + j] = u1
            W[_TAU2 + j] = u2
            accumulate(_AC, _ZHP, j, t, after, first, r1 - x1, u1, du1, sv1, W[_PHI + j])
            accumulate(_AC + 11 * _RS, _ZHP + 4 * _RS, j, t, after, first, r2 - x2, u2,
                       du2, sv2, W[_PHI + _RS + j])  # fmt: skip

    def rk4():
        """One classical RK4 step of ``h`` s for every arm, torque held.

        Also takes the sines and cosines of the new state (for the next step or the law)
        and moves the disturbance at ``t + h`` to the rows of ``t``.
        """
        for j in range(nb):
            pa1 = W[_PL + j]
            pa2 = W[_PL + _RS + j]
            pa3 = W[_PL + 2 * _RS + j]
            pg1 = W[_PL + 3 * _RS + j]
            pg2 = W[_PL + 4 * _RS + j]
            pb1 = W[_PL + 5 * _RS + j]
            pb2 = W[_PL + 6 * _RS + j]
            pf1 = W[_PL + 7 * _RS + j]
            pf2 = W[_PL + 8 * _RS + j]
            x1 = W[_Q1 + j]
            x2 = W[_Q2 + j]
            v1 = W[_W1 + j]
            v2 = W[_W2 + j]
            s1 = W[_S1 + j]
            c1 = W[_C1 + j]
            s2 = W[_S2 + j]
            c2 = W[_C2 + j]
            t1 = W[_TAU1 + j]
            t2 = W[_TAU2 + j]
            dh1 = W[_DH1 + j]
            dh2 = W[_DH2 + j]
            dn1 = W[_DN1 + j]
            dn2 = W[_DN2 + j]
            # stage 1
            k1a, k1b = accel(pa1, pa2, pa3, pg1, pg2, pb1, pb2, pf1, pf2,
                             c1, s2, c2, c1 * c2 - s1 * s2, v1, v2,
                             t1 + W[_DA1 + j], t2 + W[_DA2 + j])  # fmt: skip
            # stage 2
            u1 = v1 + hh * k1a
            u2 = v2 + hh * k1b
            s1, c1 = sincos(x1 + hh * v1)
            s2, c2 = sincos(x2 + hh * v2)
            k2a, k2b = accel(pa1, pa2, pa3, pg1, pg2, pb1, pb2, pf1, pf2,
                             c1, s2, c2, c1 * c2 - s1 * s2, u1, u2,
                             t1 + dh1, t2 + dh2)  # fmt: skip
            # stage 3
            z1 = v1 + hh * k2a
            z2 = v2 + hh * k2b
            s1, c1 = sincos(x1 + hh * u1)
            s2, c2 = sincos(x2 + hh * u2)
            k3a, k3b = accel(pa1, pa2, pa3, pg1, pg2, pb1, pb2, pf1, pf2,
                             c1, s2, c2, c1 * c2 - s1 * s2, z1, z2,
                             t1 + dh1, t2 + dh2)  # fmt: skip
            # stage 4
            p1 = v1 + h * k3a
            p2 = v2 + h * k3b
            s1, c1 = sincos(x1 + h * z1)
            s2, c2 = sincos(x2 + h * z2)
            k4a, k4b = accel(pa1, pa2, pa3, pg1, pg2, pb1, pb2, pf1, pf2,
                             c1, s2, c2, c1 * c2 - s1 * s2, p1, p2,
                             t1 + dn1, t2 + dn2)  # fmt: skip
            y1 = x1 + h6 * (v1 + 2.0 * (u1 + z1) + p1)
            y2 = x2 + h6 * (v2 + 2.0 * (u2 + z2) + p2)
            W[_Q1 + j] = y1
            W[_Q2 + j] = y2
            W[_W1 + j] = v1 + h6 * (k1a + 2.0 * (k2a + k3a) + k4a)
            W[_W2 + j] = v2 + h6 * (k1b + 2.0 * (k2b + k3b) + k4b)
            s1, c1 = sincos(y1)
            s2, c2 = sincos(y2)
            W[_S1 + j] = s1
            W[_C1 + j] = c1
            W[_S2 + j] = s2
            W[_C2 + j] = c2
            W[_DA1 + j] = dn1
            W[_DA2 + j] = dn2

    disturbance(0)
    for j in range(nb):
        W[_DA1 + j] = W[_DN1 + j]
        W[_DA2 + j] = W[_DN2 + j]

    for k in range(n_ctrl + 1):
        t = k * Tc
        after = 1.0 if k >= k_after else 0.0
        first = 1.0 if k > 0 else 0.0
        # ---- reference of every arm at this sample ----
        if shared_ref:
            g0 = ref[0, k, 0]
            g1 = ref[0, k, 1]
            g2 = ref[0, k, 2]
            g3 = ref[0, k, 3]
            g4 = ref[0, k, 4]
            g5 = ref[0, k, 5]
            for j in range(nb):
                W[_REF + j] = g0
                W[_REF + _RS + j] = g1
                W[_REF + 2 * _RS + j] = g2
                W[_REF + 3 * _RS + j] = g3
                W[_REF + 4 * _RS + j] = g4
                W[_REF + 5 * _RS + j] = g5
        else:
            for j in range(nb):
                ri = ridx[j]
                for c in range(6):
                    W[_REF + c * _RS + j] = ref[ri, k, c]
        # ---- controller, torque limits, metrics ----
        control(t, after, first)
        # ---- recording (decimated, on request) ----
        if n_rec > 0 and k % rec_stride == 0 and k // rec_stride < n_rec:
            kr = k // rec_stride
            for j in range(nb):
                i = i0 + j
                a1, a2 = accel(
                    W[_PL + j], W[_PL + _RS + j], W[_PL + 2 * _RS + j],
                    W[_PL + 3 * _RS + j], W[_PL + 4 * _RS + j], W[_PL + 5 * _RS + j],
                    W[_PL + 6 * _RS + j], W[_PL + 7 * _RS + j], W[_PL + 8 * _RS + j],
                    W[_C1 + j], W[_S2 + j], W[_C2 + j],
                    W[_C1 + j] * W[_C2 + j] - W[_S1 + j] * W[_S2 + j], W[_W1 + j], W[_W2 + j],
                    W[_TAU1 + j] + W[_DA1 + j], W[_TAU2 + j] + W[_DA2 + j],
                )  # fmt: skip
                rec[0, kr, i] = W[_Q1 + j]
                rec[1, kr, i] = W[_Q2 + j]
                rec[2, kr, i] = W[_W1 + j]
                rec[3, kr, i] = W[_W2 + j]
                rec[4, kr, i] = a1
                rec[5, kr, i] = a2
                rec[6, kr, i] = W[_TAU1 + j]
                rec[7, kr, i] = W[_TAU2 + j]
                for f in range(4):
                    rec[8 + f, kr, i] = W[_OUT + f * _RS + j]
                rec[12, kr, i] = W[_DA1 + j]
                rec[13, kr, i] = W[_DA2 + j]
                rec[14, kr, i] = W[_OUT + 4 * _RS + j]
                rec[15, kr, i] = W[_OUT + 5 * _RS + j]
        if k == n_ctrl:
            break
        # ---- plant: n_sub RK4 steps with the torque held ----
        for sub in range(n_sub):
            m = 2 * (k * n_sub + sub)
            disturbance(m + 1)
            disturbance(m + 2)
            rk4()
        # ---- divergence: mark, keep the failing state, restart the arm at rest ----
        n_bad = 0
        for j in range(nb):
            size = abs(W[_Q1 + j]) + abs(W[_Q2 + j])
            rate = abs(W[_W1 + j]) + abs(W[_W2 + j])
            n_bad += 0 if (size <= q_lim and rate <= qd_lim) else 1
        if n_bad > 0:
            t_next = (k + 1) * Tc
            for j in range(nb):
                q1 = W[_Q1 + j]
                q2 = W[_Q2 + j]
                w1 = W[_W1 + j]
                w2 = W[_W2 + j]
                bad_f = not (np.isfinite(q1) and np.isfinite(q2)
                             and np.isfinite(w1) and np.isfinite(w2))  # fmt: skip
                bad_l = (abs(q1) > q_lim or abs(q2) > q_lim
                         or abs(w1) > qd_lim or abs(w2) > qd_lim)  # fmt: skip
                if bad_f or bad_l:
                    i = i0 + j
                    if alive[j]:
                        alive[j] = False
                        status[i] = NONFINITE if bad_f else LIMIT
                        fail[0, i] = t_next
                        fail[1, i] = q1
                        fail[2, i] = q2
                        fail[3, i] = w1
                        fail[4, i] = w2
                    s0, c0 = sincos(0.0)
                    W[_Q1 + j] = 0.0
                    W[_Q2 + j] = 0.0
                    W[_W1 + j] = 0.0
                    W[_W2 + j] = 0.0
                    W[_S1 + j] = s0
                    W[_C1 + j] = c0
                    W[_S2 + j] = s0
                    W[_C2 + j] = c0
    for j in range(nb):
        i = i0 + j
        for r in range(11):
            acc[r, 0, i] = W[_AC + r * _RS + j]
            acc[r, 1, i] = W[_AC + (11 + r) * _RS + j]
        for r in range(cstate.shape[0]):
            cstate[r, i] = cs[r, j]
        x0[0, i] = W[_Q1 + j]
        x0[1, i] = W[_Q2 + j]
        x0[2, i] = W[_W1 + j]
        x0[3, i] = W[_W2 + j]


@njit(cache=True, parallel=True, nogil=True, error_model="numpy")
def run_batch(
    plant, cpar, cstate, x0, ref, ref_idx, dtab, dtab_idx, dpar, seeds, dflags,
    tau_max, phi, h, n_sub, n_ctrl, k_after, sos, limits, rec_stride, rec, acc, status, fail,
    n_threads,
):  # fmt: skip
    """Run N arms; see the module docstring.  ``x0`` is overwritten with the final state.

    Blocks hold at most ``BLOCK`` arms; fewer arms than ``BLOCK`` per thread are split
    evenly (in multiples of 8, the widest SIMD width) so that every thread has work.  An
    arm's arithmetic does not depend on its block, so results do not either.
    """
    n = plant.shape[1]
    per_thread = (n + n_threads - 1) // n_threads
    size = min(BLOCK, max(8, (per_thread + 7) // 8 * 8))
    n_blocks = (n + size - 1) // size
    for b in prange(n_blocks):
        i0 = b * size
        i1 = min(n, i0 + size)
        _run_block(
            i0, i1, plant, cpar, cstate, x0, ref, ref_idx, dtab, dtab_idx, dpar, seeds, dflags,
            tau_max, phi, h, n_sub, n_ctrl, k_after, sos, limits, rec_stride, rec, acc, status,
            fail,
        )  # fmt: skip
