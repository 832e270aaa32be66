"""The environments' step: N arms advanced one action period in one compiled call (numba).

Every arm keeps its whole state between calls in a persistent workspace ``WS`` of shape
``(n_blocks, N_ROWS, _RS)``: block ``b`` is the block workspace of :mod:`armlab.sim.loop`
(its row map, its row stride) for arms ``b BLOCK .. b BLOCK + BLOCK - 1``, followed by the
environment's own rows (``_E_*`` below).  Arm ``i`` is column ``i % BLOCK`` of block
``i // BLOCK``.  A controller's law in the loop's form (``LAW_SIGNATURE``) therefore reads
and writes ``WS[b]`` exactly as it does the loop's workspace, and the plant advances with
the plain RK4 step of a block (:func:`armlab.sim.plant_step.rk4_block`, the loop's
arithmetic): a residual environment with zero action repeats :func:`armlab.sim.simulate`
bit for bit.

Per action, for every arm (:func:`step_arms`, blocks on numba threads):

1. torque ``u = clip(tau_law + s a, -tau_lim, tau_lim)`` held over the period, where
   ``a`` is the action clipped to [-1, 1], ``s`` the action scale (N m) and ``tau_law``
   the law's torque in residual mode (0 otherwise), the law reading the measured state
   (below) in the state rows, as in the loop's ``control``;
2. ``n_sub`` RK4 steps of ``h`` s, the disturbance evaluated at the stage times from its
   parameters (:func:`armlab.gym.disturbance.disturbance_at`); in float32 with
   ``single`` (the environments' ``precision="float32"``, :mod:`armlab.sim.rk4_float32`:
   the block's rows rounded into a float32 block, stepped there, the state written back);
3. divergence (a state beyond the limits or not finite): the arm goes back to its state
   at the start of the period and its episode terminates;
4. the step counter, the reference at the new instant, the sensor's measurement at the new
   instant, the reward (of the true state) and the observation (of the measured one).

The sensor (argument ``sens``, rows ``S_*``: the scenario's ``[sensor]``,
:class:`armlab.model.unmodelled.Sensor`) is the loop's ``measure`` without the
measurement delay: at control sample ``k`` the angle is rounded to the encoder grid
``dq floor(q / dq + 0.5)``, gets Gaussian noise, the first normal of
``hash_normal_pair_fast(seed, 4 + joint, k)``; the rate (the plant's, or the backward
difference of the measured angle through the filter ``vf += alpha (raw - vf)``, held at
the initial rate at ``k = 0``) gets the second; ``seed`` is the episode's disturbance seed.  The
same arithmetic in the same order as the loop's, so that a residual environment with zero
action and a sensor repeats :func:`armlab.sim.simulate` bit for bit too.  With every
sensor entry 0 the measurement is the true state.

The actuator, the delays and Stribeck friction (argument ``X``, rows ``_X_*`` below, and
``xflags``; :mod:`armlab.model.unmodelled`, ``docs/gym.md``) are the loop's extended
variant (:mod:`armlab.sim.loop` with ``UNMODELLED``), again with its arithmetic in its
order: after step 1 the command enters a ring buffer of the last ``n_cd + 1`` commands and
the one of ``n_cd`` actions ago (0 before) goes to the actuator (:func:`command_arms`);
step 2 is :func:`armlab.sim.plant_step.rk4_block_ext` (actuator state, rate limit, rotor
inertia, Stribeck, regularised sign) where the loop takes it, else :func:`rk4_block`
with the delayed command in the torque rows; in step 4 the sensor's output enters a ring
buffer of the last ``n_md + 1`` measurements and the law and the observation get the one
of ``n_md`` actions ago (the first before; :func:`delay_measurement_arms`).  A diverged
arm's actuator keeps its state of the period's start, with its joints; a new episode
starts it at rest.  Without these parts ``X`` has no rows and none of it runs.

Arms flagged in ``reset`` start a new episode instead (after the physics, whose result
they discard): state, controller state and counter from their initial rows, reward 0.
That is Gymnasium's next-step autoreset; :func:`step_arms` with ``do_step = False`` resets
only (``env.reset``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from armlab.disturbance.layout import F_TAB
from armlab.gym.disturbance import disturbance_at
from armlab.model.sensing import reading
from armlab.model.unmodelled import N_UF, U_C7, U_CDELAY, U_DYN, U_MDELAY, U_RATE
from armlab.numerics.fastmath import clip, sincos
from armlab.numerics.rng import hash_normal_pair_fast
from armlab.sim.loop import (
    _C1,
    _C2,
    _CS,
    _DA1,
    _DA2,
    _DH1,
    _DN1,
    _DN2,
    _DPAR,
    _OUT,
    _PL,
    _Q1,
    _Q2,
    _REF,
    _RS,
    _S1,
    _S2,
    _TAU1,
    _TAU2,
    _TMAX,
    _UC,
    _W1,
    _W2,
    BLOCK,
    CS_MAX,
    LAW_SIGNATURE,
    N_ROWS_ALL,
)  # fmt: skip
from armlab.sim.plant_step import rk4_block, rk4_block_ext
from armlab.sim.rk4_float32 import F_ROWS, F_RS, load_block, rk4_block32, store_block
from armlab.sim.workspace import _UD, _UP, _UR, _ZA, N_ROWS_EXT

# ---- the environment's rows, after the loop's ---------------------------------------
_E_K = N_ROWS_ALL  # step counter of the episode (a whole number, as float)
_E_X0 = _E_K + 1  # 4 rows: initial q1 q2 qd1 qd2 of the episode
_E_CS0 = _E_X0 + 4  # CS_MAX rows: initial controller state
_E_SCALE = _E_CS0 + CS_MAX  # 2 rows: action scale of joint 1, 2 (N m per unit action)
_E_LEN = _E_SCALE + 2  # 2 rows: link lengths l1, l2 (m)
_E_TGT = _E_LEN + 2  # 2 rows: Cartesian target x, y of the tip (m), ArmReach
_E_QT = _E_TGT + 2  # 2 rows: joint set-point (rad) of the target (the residual law's reference)
_E_PREV = _E_QT + 2  # 4 rows: state at the start of the period (restored on divergence)
_E_QM = _E_PREV + 4  # 4 rows: measured q1 q2 (rad), qd1 qd2 (rad/s) at the current sample
_E_VF = _E_QM + 4  # 2 rows: velocity filter output (rad/s), difference velocity
_E_QP = _E_VF + 2  # 2 rows: the previous measured angle (rad)
_E_MT = _E_QP + 2  # 4 rows: sin, cos of measured q1, sin, cos of measured q2 (a sensor on)
N_ROWS = _E_MT + 4

#: Rows of the ``sens`` argument (column: joint), :func:`armlab.model.unmodelled.loop_rows`'
#: values: encoder step (rad, 0: none), angle noise SD (rad), rate noise SD (rad/s),
#: 1.0 for the difference velocity, the velocity filter's coefficient ``alpha``.
S_QUANT, S_QNOISE, S_RNOISE, S_DIFF, S_ALPHA = range(5)
N_SENS = 5

# ---- the extended rows: actuator, delays, Stribeck (argument ``X``) -------------------
# A second persistent array ``X`` of shape ``(n_blocks, rows, _RS)`` (arm ``i``: column
# ``i % BLOCK`` of block ``i // BLOCK``, as ``WS``), only for scenarios with an
# ``[actuator]``, a ``[delay]`` or Stribeck / regularised-sign friction (else it has no
# rows and the step never reads it):
_X_UP = 0  # 2 N_UF rows: the loop's parameters, U_FIELDS row r of joint jt at 2 r + jt
_X_ZA = _X_UP + 2 * N_UF  # 4 rows: actuator state za1 zb1 za2 zb2
_X_UR = _X_ZA + 4  # 2 rows: rate-limited command (actuator input, N m)
_X_UD = _X_UR + 2  # 2 rows: command entering the actuator this period (after the delay)
_X_TA = _X_UD + 2  # 2 rows: torque at the joint at the start of the period (N m)
_X_CB = _X_TA + 2  # 2 (n_cd + 1) rows: commands of the last n_cd + 1 samples, slot s at 2 s
#: Fixed rows of ``X``; then the command ring (2 rows per slot), then the measurement ring
#: (4 rows per slot: q1 q2 qd1 qd2), slot ``k % (n + 1)`` for sample ``k``.
N_XROWS = _X_CB

#: Entries of the ``xflags`` argument: any part (``X`` in use), the plant's RK4 step is
#: the extended one (actuator, rate limit, rotor inertia, Stribeck, regularised sign),
#: the command delay and the measurement delay (action periods).
XF_ON, XF_PLANT, XF_CD, XF_MD = range(4)


def x_rows(n_cd: int, n_md: int) -> int:
    """Rows of ``X`` with command delay ``n_cd`` and measurement delay ``n_md`` (periods)."""
    return N_XROWS + 2 * (n_cd + 1) + 4 * (n_md + 1)


#: Tasks: track the scenario's reference, reach a Cartesian target.
TRACK, REACH = 0, 1
#: Entries of the ``weights`` argument.
W_E1, W_E2, W_U, W_D, W_FAIL = range(5)
#: Observation size of both tasks.
OBS_SIZE = 12


@njit(LAW_SIGNATURE, cache=True, error_model="numpy")
def no_law(W, i, t, Tc):
    """The law of a plain (not residual) environment: never called, it only fills the
    law argument so that one compiled step serves every mode."""
    W[_UC, i] = 0.0
    W[_UC + 1, i] = 0.0


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def measure_arms(P, i0, nb, seeds, sens, noisy, Tc, every, only):
    """The sensor's output at each arm's current control sample (its step counter ``k``)
    into the rows ``_E_QM`` of the block workspace ``P`` (and the filter's ``_E_VF``,
    ``_E_QP``, the measured trig rows ``_E_MT``), for every arm of the block (``every``)
    or those of ``only[i0 + j]``: the loop's sensor without the delay, through the same
    :func:`armlab.model.sensing.reading` (module docstring), branch-free per arm so that
    the loop over all arms vectorises.  Compiled on its own (inlined into the step it added a
    third to the step's compile time)."""
    nb = min(max(nb, 0), BLOCK)
    # in a local array of constant shape (compile-time row distances: the arm loop
    # vectorises without alias checks, as the step's physics): rows 0-3 the state,
    # 4-7 its sines and cosines, 8 the counter, 9-10 the filter, 11-12 the previous
    # measured angle, 13-16 the measurement, 17-20 its sines and cosines
    L = np.empty((21, _RS))
    for j in range(nb):
        for r in range(8):
            L[r, j] = P[_Q1 + r, j]
        L[8, j] = P[_E_K, j]
        for r in range(2):
            L[9 + r, j] = P[_E_VF + r, j]
            L[11 + r, j] = P[_E_QP + r, j]

    def one(j):
        k = int(L[8, j])
        seed = seeds[i0 + j]
        for jt in range(2):
            q = L[jt, j]
            zq = 0.0
            zr = 0.0
            if noisy:  # the two normals of one Box-Muller pair, as the loop
                zq, zr = hash_normal_pair_fast(seed, 4 + jt, k)
            qm, v, vf = reading(
                q, L[2 + jt, j], sens[S_QUANT, jt], sens[S_QNOISE, jt], sens[S_RNOISE, jt],
                sens[S_DIFF, jt] != 0.0, sens[S_ALPHA, jt], L[9 + jt, j], L[11 + jt, j],
                zq, zr, k, Tc,
            )  # fmt: skip
            L[9 + jt, j] = vf
            L[11 + jt, j] = qm
            L[13 + jt, j] = qm
            L[15 + jt, j] = v
            # sin, cos of the measured angle (the true state's where it is the true angle,
            # as the loop's ``control``)
            ms, mc = sincos(qm)
            ts = L[4 + 2 * jt, j]  # (loaded first: a conditional load keeps a loop scalar)
            tc = L[5 + 2 * jt, j]
            L[17 + 2 * jt, j] = ms if qm != q else ts
            L[18 + 2 * jt, j] = mc if qm != q else tc

    if every:
        for j in range(nb):
            one(j)
    else:
        for j in range(nb):
            if only[i0 + j]:
                one(j)
    for j in range(nb):
        if every or only[i0 + j]:
            for r in range(2):
                P[_E_VF + r, j] = L[9 + r, j]
                P[_E_QP + r, j] = L[11 + r, j]
            for r in range(4):
                P[_E_QM + r, j] = L[13 + r, j]
                P[_E_MT + r, j] = L[17 + r, j]


@njit(cache=True, inline="always")
def _back(slot, d, n):
    """The ring-buffer slot ``d`` samples before ``slot`` in a buffer of ``n + 1`` (the
    loop's ``back``)."""
    rs = slot - d
    return rs + (n + 1) if rs < 0 else rs


@njit(cache=True, error_model="numpy")
def command_arms(P, X, nb, n_cd):
    """The command delay and the torque at the joint, after the period's command is in
    ``_TAU*`` of block ``P``: the command into its ring slot of ``X`` (sample ``k``,
    the arm's step counter), the command of sample ``k - d`` into ``_X_UD`` (0 before
    ``k = d``) and the torque at the joint at sample ``k`` into ``_X_TA`` (``c7 za`` for
    a dynamic actuator, else the rate-limited command, else ``_X_UD``), as the loop's
    ``control`` and its recording.  Compiled on its own, as :func:`measure_arms`."""
    nb = min(max(nb, 0), BLOCK)
    for j in range(nb):
        k = int(P[_E_K, j])
        slot = k % (n_cd + 1)
        for jt in range(2):
            u = P[_TAU1 + jt, j]
            X[_X_CB + 2 * slot + jt, j] = u
            d = int(X[_X_UP + 2 * U_CDELAY + jt, j])
            rs = _back(slot, d, n_cd)
            ud = X[_X_CB + 2 * rs + jt, j] if k >= d else 0.0
            X[_X_UD + jt, j] = ud if n_cd > 0 else u
            dyn = X[_X_UP + 2 * U_DYN + jt, j]
            inf_rate = X[_X_UP + 2 * U_RATE + jt, j] == math.inf
            ud = X[_X_UD + jt, j]  # (every row loaded before the selects: no conditional
            ur = X[_X_UR + jt, j]  # loads, which keep a loop scalar)
            tz = X[_X_UP + 2 * U_C7 + jt, j] * X[_X_ZA + 2 * jt, j]
            ua = ud if inf_rate else ur
            X[_X_TA + jt, j] = tz if dyn != 0.0 else ua


@njit(cache=True, error_model="numpy")
def delay_measurement_arms(P, X, i0, nb, n_cd, n_md, every, only):
    """The measurement delay of the arms measured at this instant (``every`` or
    ``only[i0 + j]``, as :func:`measure_arms`): the sensor's output in ``_E_QM`` into the
    ring slot of sample ``k``, and the one of sample ``k - d`` (that of sample 0 before
    ``k = d``) back into ``_E_QM``, with the sines and cosines of its angles in ``_E_MT``
    (the true state's where it is the true angle): the loop's ``delay_measurement`` and
    ``measured_in``."""
    nb = min(max(nb, 0), BLOCK)
    mb = _X_CB + 2 * (n_cd + 1)
    for j in range(nb):
        if not (every or only[i0 + j]):
            continue
        k = int(P[_E_K, j])
        slot = k % (n_md + 1)
        for r in range(4):
            X[mb + 4 * slot + r, j] = P[_E_QM + r, j]
        for jt in range(2):
            d = int(X[_X_UP + 2 * U_MDELAY + jt, j])
            rs = _back(slot, d, n_md) if k >= d else 0
            P[_E_QM + jt, j] = X[mb + 4 * rs + jt, j]
            P[_E_QM + 2 + jt, j] = X[mb + 4 * rs + 2 + jt, j]
    # the sines and cosines of every arm, in a branch-free loop of their own (an arm not
    # measured now gets the values it has: its angles are those of its last instant)
    for j in range(nb):
        for jt in range(2):
            m = P[_E_QM + jt, j]
            ms, mc = sincos(m)
            x = P[_Q1 + jt, j]
            ts = P[_S1 + 2 * jt, j]  # (loaded first: no conditional load)
            tc = P[_C1 + 2 * jt, j]
            P[_E_MT + 2 * jt, j] = ms if m != x else ts
            P[_E_MT + 2 * jt + 1, j] = mc if m != x else tc


@njit(cache=True, error_model="numpy")
def ext_rows(W, X, i0, nb, mode, mask):
    """Move the extended rows between the persistent ``X`` of a block and the physics'
    local workspace ``W`` (:data:`armlab.sim.workspace.N_ROWS_EXT` rows), for arm
    column ``j`` with ``mask[i0 + j]``: ``mode`` 0: parameters, actuator state and
    delayed command into ``W`` (every arm); 1: the actuator state back into ``X`` (the
    arms that did not diverge: a diverged arm keeps its state of the period's start, as
    its joints do); 2: the actuator at rest (a new episode: no torque, no current, no
    command)."""
    nb = min(max(nb, 0), BLOCK)
    for j in range(nb):
        if mode == 0:
            for r in range(2 * N_UF):
                W[_UP + r, j] = X[_X_UP + r, j]
            for r in range(4):
                W[_ZA + r, j] = X[_X_ZA + r, j]
            for r in range(2):
                W[_UR + r, j] = X[_X_UR + r, j]
                W[_UD + r, j] = X[_X_UD + r, j]
        elif not mask[i0 + j]:
            continue
        elif mode == 1:
            for r in range(4):
                X[_X_ZA + r, j] = W[_ZA + r, j]
            for r in range(2):
                X[_X_UR + r, j] = W[_UR + r, j]
        else:
            for r in range(_X_ZA, N_XROWS):
                X[r, j] = 0.0


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _step_block(
    b, WS, X, n, seeds, act, reset, do_step, ref, dtab, dflags, sens, xflags, h, n_sub,
    n_ctrl, limits, task, weights, residual, single, law_fn, obs, rew, term, trunc,
):  # fmt: skip
    # ``P`` is the block's persistent workspace, in the loop's row map; the physics runs in
    # ``W`` (below): ``P`` itself for the plain plant (no copies of its rows in and out,
    # which cost a tenth of a step), else a local copy with the extended rows.
    P = WS[b]
    i0 = b * BLOCK
    nb = min(max(n - i0, 0), BLOCK)
    Tc = h * n_sub
    f_tab = dflags[F_TAB] != 0
    varying = False
    for f in range(dflags.shape[0]):
        varying = varying or dflags[f] != 0
    n_tab = dtab.shape[0]
    q_lim = limits[0]
    qd_lim = limits[1]
    noisy = False  # noise on any signal
    sensing = False  # the measurement may differ from the true state
    for jt in range(2):
        sd = sens[S_QNOISE, jt] + sens[S_RNOISE, jt]
        noisy = noisy or sd != 0.0
        sensing = sensing or sd != 0.0 or sens[S_QUANT, jt] != 0.0 or sens[S_DIFF, jt] != 0.0
    # the extended parts (rows of X, module docstring)
    ext = xflags[XF_ON] != 0
    plant_ext = xflags[XF_PLANT] != 0
    n_cd = xflags[XF_CD]
    n_md = xflags[XF_MD]
    delayed = ext and (plant_ext or n_cd > 0)  # the plant's torque is X's _X_UD
    sensing = sensing or n_md > 0
    XB = X[b]
    # (``rk4_block`` checks the row stride of what it gets, so its arm loops vectorise on
    # ``P`` as on any block workspace; the copy's command rows hold the delayed command)
    W = np.empty((N_ROWS_EXT, _RS)) if delayed else P

    def advance(j, m):
        """The disturbance (N m) of arm column ``j`` at half-step ``m`` into ``_DN*``, the
        old one into ``_DH*`` (as the loop's ``disturbance``)."""
        mm = min(m, n_tab - 1)
        for jt in range(2):
            tab = dtab[mm, jt] if f_tab else 0.0
            W[_DH1 + jt, j] = W[_DN1 + jt, j]
            W[_DN1 + jt, j] = disturbance_at(W, j, jt, seeds[i0 + j], m, h, dflags, tab)

    def state_from(j, src):
        """The state of arm column ``j`` from the 4 rows at ``src``, with its trig rows."""
        for r in range(4):
            P[_Q1 + r, j] = P[src + r, j]
        s1, c1 = sincos(P[_Q1, j])
        s2, c2 = sincos(P[_Q2, j])
        P[_S1, j] = s1
        P[_C1, j] = c1
        P[_S2, j] = s2
        P[_C2, j] = c2

    def load_reference(j, k):
        """The reference at sample ``k`` into the reference rows (ArmReach: the set-point)."""
        if task == TRACK:
            kk = min(k, ref.shape[0] - 1)
            for c in range(6):
                P[_REF + c, j] = ref[kk, c]
        else:
            P[_REF, j] = P[_E_QT, j]
            P[_REF + 1, j] = P[_E_QT + 1, j]
            for c in range(2, 6):
                P[_REF + c, j] = 0.0

    def measured_trig(j):
        """sin q1, cos q1, sin q2, cos q2 of the measured angles of arm column ``j``."""
        if sensing:
            return P[_E_MT, j], P[_E_MT + 1, j], P[_E_MT + 2, j], P[_E_MT + 3, j]
        return P[_S1, j], P[_C1, j], P[_S2, j], P[_C2, j]

    def observe(j, a1, a2):
        """Observation (of the measured state) and reward (of the true state) of arm
        column ``j`` after an action ``a`` (unitless)."""
        i = i0 + j
        s1, c1, s2, c2 = measured_trig(j)
        obs[i, 0] = c1
        obs[i, 1] = c2
        obs[i, 2] = s1
        obs[i, 3] = s2
        obs[i, 4] = P[_E_QM + 2, j]
        obs[i, 5] = P[_E_QM + 3, j]
        pen = weights[W_U] * (a1 * a1 + a2 * a2)
        if task == TRACK:
            e1 = P[_REF, j] - P[_Q1, j]
            e2 = P[_REF + 1, j] - P[_Q2, j]
            obs[i, 6] = P[_REF, j]
            obs[i, 7] = P[_REF + 1, j]
            obs[i, 8] = P[_REF + 2, j]
            obs[i, 9] = P[_REF + 3, j]
            obs[i, 10] = P[_REF, j] - P[_E_QM, j]
            obs[i, 11] = P[_REF + 1, j] - P[_E_QM + 1, j]
            return -(weights[W_E1] * e1 * e1 + weights[W_E2] * e2 * e2) - pen
        l1 = P[_E_LEN, j]
        l2 = P[_E_LEN + 1, j]
        px = l1 * c1 + l2 * (c1 * c2 - s1 * s2)
        py = l1 * s1 + l2 * (s1 * c2 + c1 * s2)
        obs[i, 6] = P[_E_TGT, j]
        obs[i, 7] = P[_E_TGT + 1, j]
        obs[i, 8] = px
        obs[i, 9] = py
        obs[i, 10] = P[_E_TGT, j] - px
        obs[i, 11] = P[_E_TGT + 1, j] - py
        if sensing:  # the reward's tip: the true one
            ts1 = P[_S1, j]
            tc1 = P[_C1, j]
            ts2 = P[_S2, j]
            tc2 = P[_C2, j]
            px = l1 * tc1 + l2 * (tc1 * tc2 - ts1 * ts2)
            py = l1 * ts1 + l2 * (ts1 * tc2 + tc1 * ts2)
        dx = P[_E_TGT, j] - px
        dy = P[_E_TGT + 1, j] - py
        return -weights[W_D] * (dx * dx + dy * dy) - pen

    ok = np.ones(BLOCK, dtype=np.bool_)
    if do_step:
        # ---- 1. torque of the period ----
        for j in range(nb):  # the state at the period's start (restored on divergence)
            for r in range(4):
                P[_E_PREV + r, j] = P[_Q1 + r, j]
        if residual:  # the law's torque into _UC (a loop of its own: the others vectorise)
            for j in range(nb):
                ts1 = P[_S1, j]
                tc1 = P[_C1, j]
                ts2 = P[_S2, j]
                tc2 = P[_C2, j]
                if sensing:  # the law reads the measured state, then the true one is back
                    ms1, mc1, ms2, mc2 = measured_trig(j)
                    for r in range(4):
                        P[_Q1 + r, j] = P[_E_QM + r, j]
                    P[_S1, j] = ms1
                    P[_C1, j] = mc1
                    P[_S2, j] = ms2
                    P[_C2, j] = mc2
                law_fn(P, j, P[_E_K, j] * Tc, Tc)
                if sensing:
                    for r in range(4):
                        P[_Q1 + r, j] = P[_E_PREV + r, j]
                    P[_S1, j] = ts1
                    P[_C1, j] = tc1
                    P[_S2, j] = ts2
                    P[_C2, j] = tc2
        # (every arm has the action scale and torque limit of column 0: one scenario)
        sc1 = P[_E_SCALE, 0]
        sc2 = P[_E_SCALE + 1, 0]
        lim1 = P[_TMAX, 0]
        lim2 = P[_TMAX + 1, 0]
        for j in range(nb):
            i = i0 + j
            a1 = clip(act[i, 0], -1.0, 1.0)
            a2 = clip(act[i, 1], -1.0, 1.0)
            uc1 = P[_UC, j]  # (loaded, then selected: a conditional load keeps a loop scalar)
            uc2 = P[_UC + 1, j]
            u1 = uc1 if residual else 0.0
            u2 = uc2 if residual else 0.0
            u1 = clip(u1 + sc1 * a1, -lim1, lim1)
            u2 = clip(u2 + sc2 * a2, -lim2, lim2)
            P[_TAU1, j] = u1
            P[_TAU2, j] = u2
        if delayed:  # the command delay; what enters the actuator (or the plain plant)
            command_arms(P, XB, nb, n_cd)
        # ---- 2. the plant over the period, in W (the disturbance at t is in _DA*) ----
        friction = False  # (one plant for every arm: column 0's)
        for r in range(5, 9):
            friction = friction or P[_PL + r, 0] != 0.0
        if delayed:
            for j in range(nb):
                for r in range(9):
                    W[_PL + r, j] = P[_PL + r, j]
                for r in range(8):  # q1 q2 qd1 qd2 and the sines and cosines
                    W[_Q1 + r, j] = P[_Q1 + r, j]
                W[_TAU1, j] = XB[_X_UD, j]
                W[_TAU2, j] = XB[_X_UD + 1, j]
                for r in range(6):  # the disturbance at t, t + h/2, t + h
                    W[_DA1 + r, j] = P[_DA1 + r, j]
                if varying:
                    for r in range(26):
                        W[_DPAR + r, j] = P[_DPAR + r, j]
        if plant_ext:
            ext_rows(W, XB, i0, nb, 0, reset)
        single = single and not plant_ext  # (the environment refuses the pair)
        F = np.empty((F_ROWS if single else 0, F_RS), dtype=np.float32)  # float32 physics
        if single:
            load_block(F, W, nb, False)
        for sub in range(n_sub):
            if varying:
                for j in range(nb):
                    m = 2 * (int(P[_E_K, j]) * n_sub + sub)
                    for mm in range(m + 1, m + 3):  # t + h/2, t + h (one copy of the code)
                        advance(j, mm)
                if single:
                    load_block(F, W, nb, True)
            if single:
                rk4_block32(F, nb, np.float32(h), friction)
            elif plant_ext:  # the loop's own RK4 steps: with the actuator state, or plain
                rk4_block_ext(W, nb, h)
            else:
                rk4_block(W, nb, h, friction)
            if varying:
                for j in range(nb):
                    W[_DA1, j] = W[_DN1, j]
                    W[_DA2, j] = W[_DN2, j]
        if single:
            store_block(W, F, nb)
        if delayed:
            for j in range(nb):
                for r in range(8):
                    P[_Q1 + r, j] = W[_Q1 + r, j]
                for r in range(6):
                    P[_DA1 + r, j] = W[_DA1 + r, j]
        # ---- 3. divergence, 4. counter and reference ----
        n_bad = 0  # (branch-free, so that the loop vectorises; the rare diverged arms after)
        for j in range(nb):
            good = ((abs(P[_Q1, j]) <= q_lim) & (abs(P[_Q2, j]) <= q_lim)
                    & (abs(P[_W1, j]) <= qd_lim) & (abs(P[_W2, j]) <= qd_lim))  # fmt: skip
            ok[j] = good
            n_bad += 0 if good else 1
            P[_E_K, j] += 1.0
        if n_bad > 0:
            for j in range(nb):
                if not ok[j]:
                    state_from(j, _E_PREV)
        for j in range(nb):
            load_reference(j, int(P[_E_K, j]))
        if plant_ext:
            ext_rows(W, XB, 0, nb, 1, ok)
    # ---- new episodes ----
    for j in range(nb):
        if not reset[i0 + j]:
            continue
        state_from(j, _E_X0)
        for r in range(CS_MAX):
            P[_CS + r, j] = P[_E_CS0 + r, j]
        P[_E_K, j] = 0.0
        P[_TAU1, j] = 0.0
        P[_TAU2, j] = 0.0
        for r in range(6):
            P[_OUT + r, j] = 0.0
        P[_UC, j] = 0.0
        P[_UC + 1, j] = 0.0
        for jt in range(2):
            tab = dtab[0, jt] if f_tab else 0.0
            d = disturbance_at(P, j, jt, seeds[i0 + j], 0, h, dflags, tab)
            P[_DA1 + jt, j] = d
            P[_DH1 + jt, j] = d
            P[_DN1 + jt, j] = d
        load_reference(j, 0)
        P[_E_VF, j] = P[_E_X0 + 2, j]  # the velocity filter starts at the initial rate
        P[_E_VF + 1, j] = P[_E_X0 + 3, j]
        P[_E_QP, j] = 0.0
        P[_E_QP + 1, j] = 0.0
    if ext:
        ext_rows(W, XB, i0, nb, 2, reset)
    # ---- the sensor at the new instant of the arms stepped or reset (once per instant) ----
    if sensing:
        measure_arms(P, i0, nb, seeds, sens, noisy, Tc, do_step, reset)
        if n_md > 0:  # what the law and the policy get: the measurement of d periods ago
            delay_measurement_arms(P, XB, i0, nb, n_cd, n_md, do_step, reset)
    else:
        for j in range(nb):
            for r in range(4):
                P[_E_QM + r, j] = P[_Q1 + r, j]
    # ---- observation and reward of every arm ----
    for j in range(nb):
        i = i0 + j
        stepped = do_step and not reset[i]
        a1 = clip(act[i, 0], -1.0, 1.0) if stepped else 0.0
        a2 = clip(act[i, 1], -1.0, 1.0) if stepped else 0.0
        r = observe(j, a1, a2)
        k = int(P[_E_K, j])
        if not ok[j]:
            r -= weights[W_FAIL] * max(n_ctrl - k + 1, 1)
        rew[i] = r if stepped else 0.0
        term[i] = stepped and not ok[j]
        trunc[i] = stepped and ok[j] and k >= n_ctrl


@njit(cache=True, parallel=True, nogil=True, error_model="numpy")
def step_arms(
    WS, X, n, seeds, act, reset, do_step, ref, dtab, dflags, sens, xflags, h, n_sub, n_ctrl,
    limits, task, weights, residual, single, law_fn, obs, rew, term, trunc,
):  # fmt: skip
    """Advance (``do_step``) and/or reset (``reset[i]``) the first ``n`` arms of ``WS``.

    Parameters
    ----------
    WS : (n_blocks, N_ROWS, _RS) float64
        Persistent workspace (module docstring); every arm has the plant, torque limit
        and action scale of the first (an environment's arms share one scenario), which
        the step reads once per block (friction too).
    X : (n_blocks, rows, _RS) float64
        Persistent extended rows (actuator, delays, Stribeck; :func:`x_rows` rows, rows
        ``_X_*``); no rows and never read when ``xflags[XF_ON]`` is 0.
    n : int
        Number of arms.
    seeds : (n,) uint64
        Seed of each arm's random disturbance terms this episode.
    act : (n, 2) float64
        Actions (unitless, clipped to [-1, 1]).
    reset : (n,) bool
        Arms that start a new episode (their action is ignored).
    do_step : bool
        Advance the other arms by one action period (else: reset only).
    ref : (n_ctrl + 1, 6) float64
        Reference at the action instants: q1 q2 (rad), qd1 qd2 (rad/s), qdd1 qdd2 (rad/s^2).
    dtab : (n_half, 2) float64
        Tabulated disturbance on the half-step grid (N m); any shape with 2 columns if
        ``dflags[F_TAB]`` is 0.
    dflags : (5,) int64
        Disturbance kinds in use (:mod:`armlab.disturbance.layout`).
    sens : (N_SENS, 2) float64
        The sensor, rows ``S_*`` (module docstring); all 0: the true state is observed.
    xflags : (4,) int64
        ``XF_ON`` (``X`` in use), ``XF_PLANT`` (the extended RK4 step), ``XF_CD``,
        ``XF_MD`` (command and measurement delay, action periods).
    h : float
        RK4 step (s); the action period is ``n_sub h``.
    n_sub, n_ctrl : int
        RK4 steps per action; actions per episode (truncation).
    limits : (2,) float64
        Divergence limits on ``|q|`` (rad) and ``|qd|`` (rad/s).
    task : int
        :data:`TRACK` or :data:`REACH`.
    weights : (5,) float64
        Reward weights ``W_E1, W_E2`` (1/rad^2), ``W_U`` (per unit action squared),
        ``W_D`` (1/m^2), ``W_FAIL`` (per action left in the episode).
    residual : bool
        Add the law's torque (``law_fn``, in the loop's form) to the action's.
    single : bool
        Step the plant in float32 (:mod:`armlab.sim.rk4_float32`; the plain arm only: not
        with ``xflags[XF_PLANT]``), the state rounded to float32 at every RK4 step.
    obs : (n, OBS_SIZE) float32, rew : (n,) float64, term, trunc : (n,) bool
        Outputs, written for every arm (an arm neither reset nor stepped gets its current
        observation and reward 0).
    """
    n_blocks = (n + BLOCK - 1) // BLOCK
    for b in prange(n_blocks):
        _step_block(b, WS, X, n, seeds, act, reset, do_step, ref, dtab, dflags, sens, xflags,
                    h, n_sub, n_ctrl, limits, task, weights, residual, single, law_fn,
                    obs, rew, term, trunc)  # fmt: skip


@njit(cache=True, nogil=True, error_model="numpy")
def step_arms_serial(
    WS, X, n, seeds, act, reset, do_step, ref, dtab, dflags, sens, xflags, h, n_sub, n_ctrl,
    limits, task, weights, residual, single, law_fn, obs, rew, term, trunc,
):  # fmt: skip
    """:func:`step_arms` in the calling thread: for one block a parallel region only adds
    the wake-up of the worker threads."""
    for b in range((n + BLOCK - 1) // BLOCK):
        _step_block(b, WS, X, n, seeds, act, reset, do_step, ref, dtab, dflags, sens, xflags,
                    h, n_sub, n_ctrl, limits, task, weights, residual, single, law_fn,
                    obs, rew, term, trunc)  # fmt: skip
