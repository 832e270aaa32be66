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
held (zero-order hold).  The RK4 step of a block is compiled once for every law, not
inlined into each law's loop (:mod:`armlab.sim.plant_step`: it vectorises there on its
own, and each law's loop compiles in about two thirds of the time); it also takes the
sines and cosines of the new state, which the law and the next step's first stage share.
Disturbances are evaluated at the RK4 stage times ``t``, ``t + h/2`` and ``t + h``; when a
batch has only constant ones they are set once.  The loop is compiled with floating-point
contraction (``fastmath={"contract"}``: a * b + c as one fused multiply-add, one rounding
instead of two); nothing else of fast-math is allowed.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange, types

from armlab.disturbance.layout import (
    D_CONST,
    D_GAU_HOLD,
    D_GAU_MU,
    D_GAU_SD,
    D_SIN_A,
    D_SIN_P,
    D_SIN_W,
    D_STEP_T,
    D_STEP_V,
    D_TAB,
    D_UNI_HI,
    D_UNI_HOLD,
    D_UNI_LO,
    F_GAU,
    F_SIN,
    F_STEP,
    F_TAB,
    F_UNI,
)  # fmt: skip
from armlab.model.dynamics import accel, accel_ext
from armlab.model.sensing import reading
from armlab.model.unmodelled import (
    N_UF,
    U_ALPHA,
    U_C7,
    U_CDELAY,
    U_DIFF,
    U_DYN,
    U_FS,
    U_IEPS,
    U_IVS,
    U_JR,
    U_MDELAY,
    U_QNOISE,
    U_QUANT,
    U_RATE,
    U_RNOISE,
)  # fmt: skip
from armlab.numerics.fastmath import clip, fmax, sincos
from armlab.numerics.rng import hash_normal, hash_normal_pair_fast, hash_uniform
from armlab.sim.plant_step import rk4_block, rk4_block_ext
from armlab.sim.workspace import (
    _AC,
    _BK,
    _C1,
    _C2,
    _CP,
    _CS,
    _DA1,
    _DA2,
    _DH1,
    _DH2,
    _DN1,
    _DN2,
    _DPAR,
    _OUT,
    _PHI,
    _PL,
    _Q1,
    _Q2,
    _QM,
    _QP,
    _REF,
    _RND,
    _RS,
    _S1,
    _S2,
    _TA,
    _TAU1,
    _TAU2,
    _TC,
    _TMAX,
    _TS,
    _UC,
    _UD,
    _UP,
    _UR,
    _VF,
    _W1,
    _W2,
    _ZA,
    _ZHP,
    BLOCK,
    CP_MAX,
    CS_MAX,
    N_ROWS_ALL,
    N_ROWS_EXT,
)  # fmt: skip

# Rows of the recorded trajectory, ``rec[field, sample, arm]``.
REC_FIELDS = (
    "q1", "q2", "qd1", "qd2", "qdd1", "qdd2", "tau1", "tau2", "tau_sw1", "tau_sw2",
    "s1", "s2", "d1", "d2", "est1", "est2",
)  # fmt: skip

# Rows of the extended recording ``xrec[field, sample, arm]`` (what the law measured, after
# the sensor and the measurement delay, and the torque applied to the joint).
XREC_FIELDS = ("q1_meas", "q2_meas", "qd1_meas", "qd2_meas", "tau_act1", "tau_act2")

# Rows of the per-joint metric accumulators, ``acc[row, joint, arm]``.
ACC_FIELDS = (
    "sum_e2", "max_e", "sum_e2_after", "max_e_after", "sum_abs_e", "sum_t_abs_e",
    "sum_tau2", "peak_tau", "sum_dtau", "sum_hp2", "last_outside",
)  # fmt: skip
A_SUM_E2, A_MAX_E, A_SUM_E2_AFTER, A_MAX_E_AFTER, A_SUM_ABS_E, A_SUM_T_ABS_E = range(6)
A_SUM_TAU2, A_PEAK_TAU, A_SUM_DTAU, A_SUM_HP2, A_LAST_OUTSIDE = range(6, 11)

# Status codes of ``status[arm]``.
OK, NONFINITE, LIMIT = 0, 1, 2


# ---- the extended variant (unmodelled dynamics) ----------------------------------------
# With UNMODELLED True (a copy of this module written by :mod:`armlab.sim.kernels` for the
# batches that use an actuator, delay, sensor or Stribeck friction, see
# :mod:`armlab.model.unmodelled`) the loop also runs, per arm: the sensor (quantisation,
# noise, difference velocity) and the measurement delay around the law, the command delay
# after it, and the plant with its actuator state in the same RK4 step
# (:func:`armlab.sim.plant_step.rk4_block_ext`, compiled once for every law).  Its rows
# follow the plain ones (:mod:`armlab.sim.workspace`).  The plain variant (UNMODELLED
# False) compiles none of it: numba prunes the branches on this constant, so the plain
# loop's code and numbers are those without the feature.
UNMODELLED = False  # UNMODELLED
_NW = N_ROWS_EXT if UNMODELLED else N_ROWS_ALL

# The law is called as ``control_law(W, j, t, Tc)``: it reads its measurements, reference,
# parameters and state from the rows above and writes the commanded torque (``_UC``), its
# switching part, sliding variable and estimate (``_OUT``) and its state (``_CS``).  Laws
# are written by name and rewritten into this form by :mod:`armlab.sim.lawgen`.  In the
# generic copy of this module (:mod:`armlab.sim.kernels`, one compiled loop for every law)
# GENERIC is True and the law is the run-time argument ``law_fn`` instead of the inlined
# global ``control_law``.
GENERIC = False  # GENERIC
#: The numba signature of a law in the loop's form.
LAW_SIGNATURE = types.void(types.float64[:, ::1], types.intp, types.float64, types.float64)


@njit(cache=True, inline="always", error_model="numpy")
def _open_loop(W, i, t, Tc):
    """Open loop, no torque: the law of this module as it is (written in the loop's form)."""
    for r in range(2):
        W[_UC + r, i] = 0.0
        W[_OUT + r, i] = 0.0
        W[_OUT + 2 + r, i] = math.nan
        W[_OUT + 4 + r, i] = math.nan


control_law = _open_loop  # CONTROL_LAW


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _run_block(
    i0, i1, plant, cpar, cstate, x0, ref, ref_idx, dtab, dtab_idx, dpar, seeds, dflags,
    tau_max, phi, h, n_sub, n_ctrl, k_after, sos, limits, rec_stride, rec, acc, status, fail,
    upar, xrec, law_fn,
):  # fmt: skip
    # The steps below are closures: numba inlines them here and, unlike calls to other
    # functions, they add no reference counting of the arrays they use (an atomic
    # increment and decrement per array and call, which dominated small blocks).
    nb = min(max(i1 - i0, 0), BLOCK)
    Tc = h * n_sub
    # ---- block-local workspace (row map at the top of the module) ----
    W = np.zeros((_NW, _RS))
    cs = W[_CS:_CP]
    cp = W[_CP:_UC]
    for j in range(nb):
        i = i0 + j
        for r in range(cpar.shape[0]):
            cp[r, j] = cpar[r, i]
        for r in range(cstate.shape[0]):
            cs[r, j] = cstate[r, i]
        for r in range(9):
            W[_PL + r, j] = plant[r, i]
        for jt in range(2):
            W[_TMAX + jt, j] = tau_max[jt, i]
            W[_PHI + jt, j] = phi[jt, i]
            W[_AC + 11 * jt + A_LAST_OUTSIDE, j] = -1.0
            for r in range(13):
                W[_DPAR + 2 * r + jt, j] = dpar[r, jt, i]
        W[_Q1, j] = x0[0, i]
        W[_Q2, j] = x0[1, i]
        W[_W1, j] = x0[2, i]
        W[_W2, j] = x0[3, i]
        s1, c1 = sincos(x0[0, i])
        s2, c2 = sincos(x0[1, i])
        W[_S1, j] = s1
        W[_C1, j] = c1
        W[_S2, j] = s2
        W[_C2, j] = c2
        if UNMODELLED:
            for r in range(2 * N_UF):
                W[_UP + r, j] = upar[r, i]
            W[_VF, j] = x0[2, i]  # the velocity filter starts at the initial rate
            W[_VF + 1, j] = x0[3, i]
    ridx = ref_idx[i0:i1]
    shared_ref = ref.shape[0] == 1
    one_table = dtab.shape[0] == 1
    f_tab = dflags[F_TAB] != 0
    f_step = dflags[F_STEP] != 0
    f_sin = dflags[F_SIN] != 0
    f_uni = dflags[F_UNI] != 0
    f_gau = dflags[F_GAU] != 0
    varying = f_tab or f_step or f_sin or f_uni or f_gau
    friction = False  # any arm of the block with viscous or Coulomb friction
    for j in range(nb):
        for r in range(5, 9):
            friction = friction or W[_PL + r, j] != 0.0
    rnd_n = np.full((2, 2, BLOCK), -1, dtype=np.int64)
    alive = np.ones(nb, dtype=np.bool_)
    # high-pass coefficients b0 b1 b2 a1 a2 of the two biquads
    sb00, sb01, sb02, sa01, sa02 = sos[0, 0], sos[0, 1], sos[0, 2], sos[0, 4], sos[0, 5]
    sb10, sb11, sb12, sa11, sa12 = sos[1, 0], sos[1, 1], sos[1, 2], sos[1, 4], sos[1, 5]
    q_lim = limits[0]
    qd_lim = limits[1]
    n_rec = rec.shape[1]
    # extended variant: what the block's arms use, and the delay ring buffers
    n_cd = 0  # most command / measurement delay periods of the block
    n_md = 0
    noisy = False  # any arm with sensor noise
    sensing = False  # any arm with a sensor model or a measurement delay
    plant_ext = False  # any arm with an actuator, Stribeck friction, regularised sign, ...
    cd_all = True  # every arm and joint of the block has the delay n_cd (n_md)
    md_all = True
    if UNMODELLED:
        for j in range(nb):
            for jt in range(2):
                n_cd = max(n_cd, int(W[_UP + 2 * U_CDELAY + jt, j]))
                n_md = max(n_md, int(W[_UP + 2 * U_MDELAY + jt, j]))
                sd = W[_UP + 2 * U_QNOISE + jt, j] + W[_UP + 2 * U_RNOISE + jt, j]
                noisy = noisy or sd != 0.0
                sensing = sensing or (sd != 0.0 or W[_UP + 2 * U_QUANT + jt, j] != 0.0
                                      or W[_UP + 2 * U_DIFF + jt, j] != 0.0)  # fmt: skip
                P = _UP + jt  # any plant part beyond the plain arm's (else: the plain step)
                plant_ext = plant_ext or (
                    W[P + 2 * U_DYN, j] != 0.0 or W[P + 2 * U_RATE, j] != math.inf
                    or W[P + 2 * U_FS, j] != W[_PL + 7 + jt, j] or W[P + 2 * U_IEPS, j] != 0.0
                    or W[P + 2 * U_JR, j] != 0.0
                )  # fmt: skip
        sensing = sensing or n_md > 0
        for j in range(nb):  # a delay the same for every arm and joint is the usual case
            for jt in range(2):
                cd_all = cd_all and int(W[_UP + 2 * U_CDELAY + jt, j]) == n_cd
                md_all = md_all and int(W[_UP + 2 * U_MDELAY + jt, j]) == n_md
    cbuf = np.zeros((n_cd + 1, 2, BLOCK))  # commands of the last n_cd + 1 samples
    mbuf = np.zeros((n_md + 1, 4, BLOCK))  # measurements of the last n_md + 1 samples

    def disturbance(m):
        """Disturbance torques (N m) at ``t = m h / 2`` into ``_DN*``, the old ones to ``_DH*``."""
        t = 0.5 * m * h
        for j in range(nb):
            W[_DH1, j] = W[_DN1, j]
            W[_DH2, j] = W[_DN2, j]
            W[_DN1, j] = W[_DPAR + 2 * D_CONST, j]
            W[_DN2, j] = W[_DPAR + 2 * D_CONST + 1, j]
        if f_tab:
            if one_table:  # one table for the block: broadcast its value
                g1 = dtab[0, m, 0]
                g2 = dtab[0, m, 1]
                for j in range(nb):
                    W[_DN1, j] += W[_DPAR + 2 * D_TAB, j] * g1
                    W[_DN2, j] += W[_DPAR + 2 * D_TAB + 1, j] * g2
            else:
                for j in range(nb):
                    tb = dtab_idx[i0 + j]
                    W[_DN1, j] += W[_DPAR + 2 * D_TAB, j] * dtab[tb, m, 0]
                    W[_DN2, j] += W[_DPAR + 2 * D_TAB + 1, j] * dtab[tb, m, 1]
        if f_step:
            for j in range(nb):
                on1 = 1.0 if t >= W[_DPAR + 2 * D_STEP_T, j] else 0.0
                on2 = 1.0 if t >= W[_DPAR + 2 * D_STEP_T + 1, j] else 0.0
                W[_DN1, j] += W[_DPAR + 2 * D_STEP_V, j] * on1
                W[_DN2, j] += W[_DPAR + 2 * D_STEP_V + 1, j] * on2
        if f_sin:
            for j in range(nb):
                W[_DN1, j] += W[_DPAR + 2 * D_SIN_A, j] * math.sin(
                    W[_DPAR + 2 * D_SIN_W, j] * t + W[_DPAR + 2 * D_SIN_P, j]
                )
                W[_DN2, j] += W[_DPAR + 2 * D_SIN_A + 1, j] * math.sin(
                    W[_DPAR + 2 * D_SIN_W + 1, j] * t + W[_DPAR + 2 * D_SIN_P + 1, j]
                )
        if f_uni or f_gau:
            for j in range(nb):
                i = i0 + j
                for jt in range(2):
                    a = 0.0
                    if f_uni:
                        n = int(math.floor(t / W[_DPAR + 2 * D_UNI_HOLD + jt, j]))
                        if n != rnd_n[0, jt, j]:
                            u = hash_uniform(seeds[i], jt, n)
                            lo = W[_DPAR + 2 * D_UNI_LO + jt, j]
                            W[_RND + jt, j] = lo + (W[_DPAR + 2 * D_UNI_HI + jt, j] - lo) * u
                            rnd_n[0, jt, j] = n
                        a += W[_RND + jt, j]
                    if f_gau:
                        n = int(math.floor(t / W[_DPAR + 2 * D_GAU_HOLD + jt, j]))
                        if n != rnd_n[1, jt, j]:
                            z = hash_normal(seeds[i], 2 + jt, n)
                            mu = W[_DPAR + 2 * D_GAU_MU + jt, j]
                            W[_RND + 2 + jt, j] = mu + W[_DPAR + 2 * D_GAU_SD + jt, j] * z
                            rnd_n[1, jt, j] = n
                        a += W[_RND + 2 + jt, j]
                    W[_DN1 + jt, j] += a

    def accumulate(a, z, j, t, after, first, e, u, du, sv, ph):
        """Add one sample of one joint of arm ``j`` to its metrics (rows of ``ACC_FIELDS``).

        ``a`` / ``z`` are the offsets of the joint's accumulators / filter delays, ``e`` the
        error, ``u`` the torque, ``du`` its change, ``sv`` the sliding variable, ``ph`` the
        boundary-layer width.
        """
        ae = abs(e)
        W[a + A_SUM_E2, j] += e * e
        W[a + A_SUM_E2_AFTER, j] += after * e * e
        W[a + A_SUM_ABS_E, j] += ae
        W[a + A_SUM_T_ABS_E, j] += t * ae
        W[a + A_MAX_E, j] = fmax(W[a + A_MAX_E, j], ae)
        W[a + A_MAX_E_AFTER, j] = fmax(W[a + A_MAX_E_AFTER, j], after * ae)
        W[a + A_SUM_TAU2, j] += u * u
        W[a + A_PEAK_TAU, j] = fmax(W[a + A_PEAK_TAU, j], abs(u))
        W[a + A_SUM_DTAU, j] += first * du
        lo = W[a + A_LAST_OUTSIDE, j]
        W[a + A_LAST_OUTSIDE, j] = t if abs(sv) > ph else lo
        # 4th-order Butterworth high-pass: two biquads in transposed direct form II
        y = sb00 * u + W[z, j]
        W[z, j] = sb01 * u - sa01 * y + W[z + 1, j]
        W[z + 1, j] = sb02 * u - sa02 * y
        y2 = sb10 * y + W[z + 2, j]
        W[z + 2, j] = sb11 * y - sa11 * y2 + W[z + 3, j]
        W[z + 3, j] = sb12 * y - sa12 * y2
        W[a + A_SUM_HP2, j] += y2 * y2

    def sense(j, k, jt, noisy):
        """Extended variant: the sensor output of joint ``jt`` of arm ``j`` at sample ``k``
        (:func:`armlab.model.sensing.reading`) into ``_QM``.
        Branch-free per arm, so that its arm loop vectorises: ``noisy`` (the block's) and
        ``jt`` are constants of each loop that calls it (a branch on the one, or a loop
        over the other, inside the arm loop kept it scalar)."""
        zq = 0.0
        zr = 0.0
        if noisy:  # angle and rate noise: the two normals of one Box-Muller pair
            zq, zr = hash_normal_pair_fast(seeds[i0 + j], 4 + jt, k)
        qm, v, vf = reading(
            W[_Q1 + jt, j], W[_W1 + jt, j], W[_UP + 2 * U_QUANT + jt, j],
            W[_UP + 2 * U_QNOISE + jt, j], W[_UP + 2 * U_RNOISE + jt, j],
            W[_UP + 2 * U_DIFF + jt, j] != 0.0, W[_UP + 2 * U_ALPHA + jt, j],
            W[_VF + jt, j], W[_QP + jt, j], zq, zr, k, Tc,
        )  # fmt: skip
        W[_VF + jt, j] = vf
        W[_QP + jt, j] = qm
        W[_QM + jt, j] = qm
        W[_QM + 2 + jt, j] = v

    def back(slot, d, n):
        """The ring-buffer slot ``d`` samples before ``slot`` in a buffer of ``n + 1``."""
        rs = slot - d
        return rs + (n + 1) if rs < 0 else rs

    def delay_measurement(j, k, slot):
        """Extended variant: the measurement of arm ``j`` at sample ``k`` into slot
        ``slot`` of the ring buffer, and the delayed one into ``_QM``."""
        for r in range(4):
            mbuf[slot, r, j] = W[_QM + r, j]
        for jt in range(2):
            d = int(W[_UP + 2 * U_MDELAY + jt, j])
            rs = back(slot, d, n_md) if k >= d else 0
            W[_QM + jt, j] = mbuf[rs, jt, j]
            W[_QM + 2 + jt, j] = mbuf[rs, 2 + jt, j]

    def measured_in(j):
        """Extended variant: the true state and its trig rows of arm ``j`` to ``_BK`` and
        ``_TS`` (free between RK4 steps), and what the law measured (``_QM``) into the
        state rows, with the trig rows of the measured angles."""
        # (the true trig values are selected as loaded values: ``a if c else W[row, j]``
        # is a conditional load, which kept this loop scalar, at 30 ns per arm)
        x1 = W[_Q1, j]
        x2 = W[_Q2, j]
        s1 = W[_S1, j]
        c1 = W[_C1, j]
        s2 = W[_S2, j]
        c2 = W[_C2, j]
        W[_BK, j] = x1
        W[_BK + 1, j] = x2
        W[_BK + 2, j] = W[_W1, j]
        W[_BK + 3, j] = W[_W2, j]
        W[_TS, j] = s1
        W[_TS + 1, j] = c1
        W[_TS + 2, j] = s2
        W[_TS + 3, j] = c2
        m1 = W[_QM, j]
        m2 = W[_QM + 1, j]
        W[_Q1, j] = m1
        W[_Q2, j] = m2
        W[_W1, j] = W[_QM + 2, j]
        W[_W2, j] = W[_QM + 3, j]
        ms1, mc1 = sincos(m1)
        ms2, mc2 = sincos(m2)
        W[_S1, j] = ms1 if m1 != x1 else s1
        W[_C1, j] = mc1 if m1 != x1 else c1
        W[_S2, j] = ms2 if m2 != x2 else s2
        W[_C2, j] = mc2 if m2 != x2 else c2

    def control(t, after, first, k):
        """Law, torque clip and metrics of every arm at sample time ``t``.  The plain
        variant does all of it in one arm loop; the extended one runs the sensor, the
        measurement delay and the command delay in arm loops of their own around it (each
        vectorises on its own; together with the law in one loop, none did)."""
        mslot = k % (n_md + 1)  # ring-buffer slots of this sample (extended variant)
        cslot = k % (n_cd + 1)
        if UNMODELLED:  # the true angles wait in _BK (for the metrics)
            if sensing:
                if noisy:
                    for j in range(nb):
                        sense(j, k, 0, True)
                        sense(j, k, 1, True)
                else:
                    for j in range(nb):
                        sense(j, k, 0, False)
                        sense(j, k, 1, False)
                if n_md > 0 and md_all:  # one slot for the block: copies that vectorise
                    rs = back(mslot, n_md, n_md) if k >= n_md else 0
                    for j in range(nb):
                        for r in range(4):
                            mbuf[mslot, r, j] = W[_QM + r, j]
                    for j in range(nb):
                        for r in range(4):
                            W[_QM + r, j] = mbuf[rs, r, j]
                elif n_md > 0:
                    for j in range(nb):
                        delay_measurement(j, k, mslot)
                for j in range(nb):
                    measured_in(j)
            else:
                for j in range(nb):
                    W[_BK, j] = W[_Q1, j]
                    W[_BK + 1, j] = W[_Q2, j]
        for j in range(nb):
            # (a branch on the block's ``sensing`` here would keep this loop scalar)
            x1 = W[_BK, j] if UNMODELLED else W[_Q1, j]
            x2 = W[_BK + 1, j] if UNMODELLED else W[_Q2, j]
            r1 = W[_REF, j]
            r2 = W[_REF + 1, j]
            if GENERIC:
                law_fn(W, j, t, Tc)
            else:
                control_law(W, j, t, Tc)
            u1 = clip(W[_UC, j], -W[_TMAX, j], W[_TMAX, j])
            u2 = clip(W[_UC + 1, j], -W[_TMAX + 1, j], W[_TMAX + 1, j])
            sv1 = W[_OUT + 2, j]
            sv2 = W[_OUT + 3, j]
            du1 = abs(u1 - W[_TAU1, j])
            du2 = abs(u2 - W[_TAU2, j])
            W[_TAU1, j] = u1
            W[_TAU2, j] = u2
            accumulate(_AC, _ZHP, j, t, after, first, r1 - x1, u1, du1, sv1, W[_PHI, j])
            accumulate(_AC + 11, _ZHP + 4, j, t, after, first, r2 - x2, u2,
                       du2, sv2, W[_PHI + 1, j])  # fmt: skip
        if UNMODELLED:
            if sensing:  # the true state back
                for j in range(nb):
                    for r in range(4):
                        W[_Q1 + r, j] = W[_BK + r, j]
                        W[_S1 + r, j] = W[_TS + r, j]
            if n_cd == 0:  # what enters the actuator now: the command, or the delayed one
                for j in range(nb):
                    W[_UD, j] = W[_TAU1, j]
                    W[_UD + 1, j] = W[_TAU2, j]
            elif cd_all:  # one slot for the block
                rs = back(cslot, n_cd, n_cd)
                for j in range(nb):
                    cbuf[cslot, 0, j] = W[_TAU1, j]
                    cbuf[cslot, 1, j] = W[_TAU2, j]
                if k >= n_cd:
                    for j in range(nb):
                        W[_UD, j] = cbuf[rs, 0, j]
                        W[_UD + 1, j] = cbuf[rs, 1, j]
                else:
                    for j in range(nb):
                        W[_UD, j] = 0.0
                        W[_UD + 1, j] = 0.0
            else:
                for j in range(nb):
                    cbuf[cslot, 0, j] = W[_TAU1, j]
                    cbuf[cslot, 1, j] = W[_TAU2, j]
                    for jt in range(2):
                        d = int(W[_UP + 2 * U_CDELAY + jt, j])
                        rs = back(cslot, d, n_cd)
                        W[_UD + jt, j] = cbuf[rs, jt, j] if k >= d else 0.0

    def rk4():
        """One RK4 step of ``h`` s for every arm, torque held
        (:mod:`armlab.sim.plant_step`: every arm in a fast mode, in one vectorised loop,
        without friction terms if no arm of the block has friction, then the few it was
        not valid for in the exact mode)."""
        if UNMODELLED and plant_ext:
            rk4_block_ext(W, nb, h)
        else:
            rk4_block(W, nb, h, friction)
        if varying:  # the disturbance at t + h is that at t of the next step
            for j in range(nb):
                W[_DA1, j] = W[_DN1, j]
                W[_DA2, j] = W[_DN2, j]

    disturbance(0)
    for j in range(nb):
        W[_DA1, j] = W[_DN1, j]
        W[_DA2, j] = W[_DN2, j]
        W[_DH1, j] = W[_DN1, j]  # constant disturbances stay in these rows
        W[_DH2, j] = W[_DN2, j]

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
                W[_REF, j] = g0
                W[_REF + 1, j] = g1
                W[_REF + 2, j] = g2
                W[_REF + 3, j] = g3
                W[_REF + 4, j] = g4
                W[_REF + 5, j] = g5
        else:
            for j in range(nb):
                ri = ridx[j]
                for c in range(6):
                    W[_REF + c, j] = ref[ri, k, c]
        # ---- controller, torque limits, metrics ----
        control(t, after, first, k)
        # ---- recording (decimated, on request) ----
        if n_rec > 0 and k % rec_stride == 0 and k // rec_stride < n_rec:
            kr = k // rec_stride
            for j in range(nb):
                i = i0 + j
                if UNMODELLED:
                    for jt in range(2):  # the torque at the joint at this sample
                        dyn = W[_UP + 2 * U_DYN + jt, j]
                        tz = W[_UP + 2 * U_C7 + jt, j] * W[_ZA + 2 * jt, j]
                        inf_rate = W[_UP + 2 * U_RATE + jt, j] == math.inf
                        ud = W[_UD + jt, j]  # (every row loaded: no conditional load)
                        ur = W[_UR + jt, j]
                        ua = ud if inf_rate else ur
                        W[_TA + jt, j] = tz if dyn != 0.0 else ua
                        if not sensing:  # the law got the true state
                            W[_QM + jt, j] = W[_Q1 + jt, j]
                            W[_QM + 2 + jt, j] = W[_W1 + jt, j]
                    P = _UP
                    a1, a2 = accel_ext(
                        W[_PL, j], W[_PL + 1, j], W[_PL + 2, j],
                        W[_PL + 3, j], W[_PL + 4, j], W[_PL + 5, j],
                        W[_PL + 6, j], W[_PL + 7, j], W[_PL + 8, j],
                        W[P + 2 * U_FS, j], W[P + 2 * U_FS + 1, j], W[P + 2 * U_IVS, j],
                        W[P + 2 * U_IVS + 1, j], W[P + 2 * U_IEPS, j], W[P + 2 * U_IEPS + 1, j],
                        W[P + 2 * U_JR, j], W[P + 2 * U_JR + 1, j],
                        W[_C1, j], W[_S2, j], W[_C2, j],
                        W[_C1, j] * W[_C2, j] - W[_S1, j] * W[_S2, j], W[_W1, j], W[_W2, j],
                        W[_TA, j] + W[_DA1, j], W[_TA + 1, j] + W[_DA2, j],
                    )  # fmt: skip
                    for f in range(4):
                        xrec[f, kr, i] = W[_QM + f, j]
                    xrec[4, kr, i] = W[_TA, j]
                    xrec[5, kr, i] = W[_TA + 1, j]
                else:
                    a1, a2 = accel(
                        W[_PL, j], W[_PL + 1, j], W[_PL + 2, j],
                        W[_PL + 3, j], W[_PL + 4, j], W[_PL + 5, j],
                        W[_PL + 6, j], W[_PL + 7, j], W[_PL + 8, j],
                        W[_C1, j], W[_S2, j], W[_C2, j],
                        W[_C1, j] * W[_C2, j] - W[_S1, j] * W[_S2, j], W[_W1, j], W[_W2, j],
                        W[_TAU1, j] + W[_DA1, j], W[_TAU2, j] + W[_DA2, j],
                    )  # fmt: skip
                rec[0, kr, i] = W[_Q1, j]
                rec[1, kr, i] = W[_Q2, j]
                rec[2, kr, i] = W[_W1, j]
                rec[3, kr, i] = W[_W2, j]
                rec[4, kr, i] = a1
                rec[5, kr, i] = a2
                rec[6, kr, i] = W[_TAU1, j]
                rec[7, kr, i] = W[_TAU2, j]
                for f in range(4):
                    rec[8 + f, kr, i] = W[_OUT + f, j]
                rec[12, kr, i] = W[_DA1, j]
                rec[13, kr, i] = W[_DA2, j]
                rec[14, kr, i] = W[_OUT + 4, j]
                rec[15, kr, i] = W[_OUT + 5, j]
        if k == n_ctrl:
            break
        # ---- plant: n_sub RK4 steps with the torque held ----
        swap = UNMODELLED and not plant_ext
        if swap:  # the plain step's torque rows hold the delayed command meanwhile
            for j in range(nb):
                W[_TC, j] = W[_TAU1, j]
                W[_TC + 1, j] = W[_TAU2, j]
                W[_TAU1, j] = W[_UD, j]
                W[_TAU2, j] = W[_UD + 1, j]
        for sub in range(n_sub):
            m = 2 * (k * n_sub + sub)
            if varying:
                for mm in range(m + 1, m + 3):  # t + h/2, t + h (one copy of the code)
                    disturbance(mm)
            rk4()
        if swap:
            for j in range(nb):
                W[_TAU1, j] = W[_TC, j]
                W[_TAU2, j] = W[_TC + 1, j]
        # ---- divergence: mark, keep the failing state, restart the arm at rest ----
        n_bad = 0
        for j in range(nb):
            size = abs(W[_Q1, j]) + abs(W[_Q2, j])
            rate = abs(W[_W1, j]) + abs(W[_W2, j])
            n_bad += 0 if (size <= q_lim and rate <= qd_lim) else 1
        if n_bad > 0:
            t_next = (k + 1) * Tc
            for j in range(nb):
                q1 = W[_Q1, j]
                q2 = W[_Q2, j]
                w1 = W[_W1, j]
                w2 = W[_W2, j]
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
                    W[_Q1, j] = 0.0
                    W[_Q2, j] = 0.0
                    W[_W1, j] = 0.0
                    W[_W2, j] = 0.0
                    W[_S1, j] = s0
                    W[_C1, j] = c0
                    W[_S2, j] = s0
                    W[_C2, j] = c0
                    if UNMODELLED:  # the actuator restarts at rest too
                        for r in range(4):
                            W[_ZA + r, j] = 0.0
                        W[_UR, j] = 0.0
                        W[_UR + 1, j] = 0.0
    for j in range(nb):
        i = i0 + j
        for r in range(11):
            acc[r, 0, i] = W[_AC + r, j]
            acc[r, 1, i] = W[_AC + 11 + r, j]
        for r in range(cstate.shape[0]):
            cstate[r, i] = cs[r, j]
        x0[0, i] = W[_Q1, j]
        x0[1, i] = W[_Q2, j]
        x0[2, i] = W[_W1, j]
        x0[3, i] = W[_W2, j]


@njit(cache=True, parallel=True, nogil=True, error_model="numpy")
def run_batch(
    plant, cpar, cstate, x0, ref, ref_idx, dtab, dtab_idx, dpar, seeds, dflags,
    tau_max, phi, h, n_sub, n_ctrl, k_after, sos, limits, rec_stride, rec, acc, status, fail,
    upar, xrec, n_threads, law_fn,
):  # fmt: skip
    """Run N arms; see the module docstring.  ``x0`` is overwritten with the final state.

    Blocks hold at most ``BLOCK`` arms; fewer arms than ``BLOCK`` per thread are split
    evenly (in multiples of 8, the widest SIMD width) so that every thread has work.  An
    arm's arithmetic does not depend on its block, so results do not either.
    """
    if cpar.shape[0] > CP_MAX or cstate.shape[0] > CS_MAX:
        raise ValueError("controller has more parameter or state rows than the loop holds")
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
            fail, upar, xrec, law_fn,
        )  # fmt: skip
