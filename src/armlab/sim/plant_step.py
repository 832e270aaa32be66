"""The plant's RK4 step of a whole block, compiled once for every law (numba).

Two functions advance the arms of a block workspace ``W`` (:mod:`armlab.sim.workspace`)
by one RK4 step, each called once per step and block:

* :func:`rk4_block_ext`: the arm with its actuators, Stribeck friction, regularised sign
  and rotor inertia (:func:`armlab.sim.rk4.rk4_step_ext`), for the loop's extended
  variant (:mod:`armlab.sim.loop`, ``UNMODELLED``) and the environments; a block none of
  whose arms has Stribeck friction or a regularised sign takes it without those terms
  (:func:`armlab.model.dynamics.accel_ext_coulomb`, the same numbers);
* :func:`rk4_block`: the plain arm under the torque held in ``_TAU1``, ``_TAU2``
  (:func:`armlab.sim.rk4.rk4_step`), for the plain loop, for the extended variant's
  blocks whose arms have none of those plant parts (a sensor or a delay only) and for the
  environments' kernel (:mod:`armlab.gym.kernel`).

Being functions of their own (not inlined into each law's loop) they are compiled once
per machine, whatever the law, and their arm loops vectorise on their own: their only
array is ``W``, whose row stride they check to be the constant ``_RS``, so that LLVM knows
the distance between rows and needs no alias checks.  Every arm runs in the fast mode
(rotations of the sines and cosines), then the arms it was not valid for again in the
exact mode from the rows saved before the step.
"""

from __future__ import annotations

import math

from numba import njit

from armlab.model.dynamics import accel_ext, accel_ext_coulomb
from armlab.model.unmodelled import U_C0, U_DYN, U_FS, U_IEPS, U_IVS, U_JR, U_RATE
from armlab.numerics import inline_jit
from armlab.numerics.fastmath import sincos
from armlab.sim.rk4 import (
    _turn_fast,
    ramp,
    rk4_step_exact,
    rk4_step_ext,
    rk4_step_ext_exact,
    rk4_step_fast,
    rk4_step_fast_rigid,
)
from armlab.sim.workspace import (
    _BIG,
    _BK,
    _C1,
    _C2,
    _DA1,
    _DA2,
    _DH1,
    _DH2,
    _DN1,
    _DN2,
    _PL,
    _Q1,
    _RS,
    _S1,
    _S2,
    _TAU1,
    _TAU2,
    _UD,
    _UP,
    _UR,
    _URB,
    _W1,
    _W2,
    _ZA,
    _ZBK,
    BLOCK,
)  # fmt: skip


@inline_jit
def _rk4_step_ext_fast(pl, fr, x, z, ca, cb, u, d, h):
    """:func:`armlab.sim.rk4.rk4_step_ext` in fast mode (inlined, where it vectorises)."""
    return rk4_step_ext(_turn_fast, accel_ext, pl, fr, x, z, ca, cb, u, d, h)


@inline_jit
def _rk4_step_ext_fast_coulomb(pl, fr, x, z, ca, cb, u, d, h):
    """:func:`_rk4_step_ext_fast` of arms without Stribeck friction and regularised sign
    (the same numbers for them, without ``exp`` and ``tanh``)."""
    return rk4_step_ext(_turn_fast, accel_ext_coulomb, pl, fr, x, z, ca, cb, u, d, h)


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def rk4_block_ext(W, nb, h):
    """One RK4 step of ``h`` s of the first ``nb`` arms of the block workspace ``W``.

    Parameters
    ----------
    W : (rows, _RS) float64
        The block workspace with the extended rows (:data:`armlab.sim.workspace.N_ROWS_EXT`
        rows at least); the state, actuator and command rows are advanced in place, their
        values before the step left in ``_BK``, ``_ZBK``, ``_URB``.
    nb : int
        Arms of the block (at most :data:`armlab.sim.workspace.BLOCK`).
    h : float
        Step (s).
    """
    if W.shape[1] != _RS:
        raise ValueError("the block workspace must have _RS columns")
    nb = min(max(nb, 0), BLOCK)

    # any arm with Stribeck friction or a regularised sign (else the fast pass goes
    # without their exp and tanh, most of the step's cost, with the same numbers)
    stribeck = False
    for j in range(nb):
        for jt in range(2):
            stribeck = stribeck or (W[_UP + 2 * U_FS + jt, j] != W[_PL + 7 + jt, j]
                                    or W[_UP + 2 * U_IEPS + jt, j] != 0.0)  # fmt: skip

    def step(j, exact, kernel):
        """Arm ``j`` with ``kernel`` (a fast step, or the exact one) from its state rows
        (fast mode, saving them) or from the saved rows (``exact``); stores the new state;
        returns 1.0 if the fast mode was not valid."""
        src = _BK if exact else _Q1
        zs = _ZBK if exact else _ZA
        us = _URB if exact else _UR
        x1 = W[src, j]
        x2 = W[src + 1, j]
        v1 = W[src + 2, j]
        v2 = W[src + 3, j]
        za1 = W[zs, j]
        zb1 = W[zs + 1, j]
        za2 = W[zs + 2, j]
        zb2 = W[zs + 3, j]
        ur1 = W[us, j]
        ur2 = W[us + 1, j]
        if exact:
            s1, c1 = sincos(x1)
            s2, c2 = sincos(x2)
        else:
            s1 = W[_S1, j]
            c1 = W[_C1, j]
            s2 = W[_S2, j]
            c2 = W[_C2, j]
            W[_BK, j] = x1
            W[_BK + 1, j] = x2
            W[_BK + 2, j] = v1
            W[_BK + 3, j] = v2
            W[_ZBK, j] = za1
            W[_ZBK + 1, j] = zb1
            W[_ZBK + 2, j] = za2
            W[_ZBK + 3, j] = zb2
            W[_URB, j] = ur1
            W[_URB + 1, j] = ur2
        ud1 = W[_UD, j]
        ud2 = W[_UD + 1, j]
        rt1 = W[_UP + 2 * U_RATE, j]
        rt2 = W[_UP + 2 * U_RATE + 1, j]
        ua1 = ud1 if rt1 == math.inf else ur1
        ua2 = ud2 if rt2 == math.inf else ur2
        uh1 = ramp(ur1, ud1, rt1 * (0.5 * h))
        uh2 = ramp(ur2, ud2, rt2 * (0.5 * h))
        un1 = ramp(ur1, ud1, rt1 * h)
        un2 = ramp(ur2, ud2, rt2 * h)
        P = _UP
        # fmt: off
        pl = (W[_PL, j], W[_PL + 1, j], W[_PL + 2, j], W[_PL + 3, j], W[_PL + 4, j],
             W[_PL + 5, j], W[_PL + 6, j], W[_PL + 7, j], W[_PL + 8, j])
        fr = (W[P + 2 * U_FS, j], W[P + 2 * U_FS + 1, j], W[P + 2 * U_IVS, j],
             W[P + 2 * U_IVS + 1, j], W[P + 2 * U_IEPS, j], W[P + 2 * U_IEPS + 1, j],
             W[P + 2 * U_JR, j], W[P + 2 * U_JR + 1, j])
        x = (x1, x2, v1, v2, s1, c1, s2, c2)
        z = (za1, zb1, za2, zb2)
        ca = (W[P + 2 * U_DYN, j], W[P + 2 * U_C0, j], W[P + 2 * U_C0 + 2, j],
             W[P + 2 * U_C0 + 4, j], W[P + 2 * U_C0 + 6, j], W[P + 2 * U_C0 + 8, j],
             W[P + 2 * U_C0 + 10, j], W[P + 2 * U_C0 + 12, j], W[P + 2 * U_C0 + 14, j])
        cb = (W[P + 2 * U_DYN + 1, j], W[P + 2 * U_C0 + 1, j], W[P + 2 * U_C0 + 3, j],
             W[P + 2 * U_C0 + 5, j], W[P + 2 * U_C0 + 7, j], W[P + 2 * U_C0 + 9, j],
             W[P + 2 * U_C0 + 11, j], W[P + 2 * U_C0 + 13, j], W[P + 2 * U_C0 + 15, j])
        u = (ua1, uh1, un1, ua2, uh2, un2)
        d = (W[_DA1, j], W[_DA2, j], W[_DH1, j], W[_DH2, j], W[_DN1, j], W[_DN2, j])
        # fmt: on
        y1, y2, w1, w2, na1, nb1, na2, nb2, big = kernel(pl, fr, x, z, ca, cb, u, d, h)
        W[_Q1, j] = y1
        W[_Q1 + 1, j] = y2
        W[_W1, j] = w1
        W[_W2, j] = w2
        W[_ZA, j] = na1
        W[_ZA + 1, j] = nb1
        W[_ZA + 2, j] = na2
        W[_ZA + 3, j] = nb2
        W[_UR, j] = un1
        W[_UR + 1, j] = un2
        s1, c1 = sincos(y1)
        s2, c2 = sincos(y2)
        W[_S1, j] = s1
        W[_C1, j] = c1
        W[_S2, j] = s2
        W[_C2, j] = c2
        return big

    def fast_pass(kernel):
        """Every arm in the fast mode; how many it was not valid for (an integer count: a
        float sum would need reassociation to vectorise)."""
        n_big = 0
        for j in range(nb):
            big = step(j, False, kernel)
            W[_BIG, j] = big
            n_big += 1 if big != 0.0 else 0
        return n_big

    n_big = fast_pass(_rk4_step_ext_fast) if stribeck else fast_pass(_rk4_step_ext_fast_coulomb)
    if n_big > 0:
        for j in range(nb):
            if W[_BIG, j] != 0.0:
                step(j, True, rk4_step_ext_exact)


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def rk4_block(W, nb, h, friction):
    """One RK4 step of ``h`` s of the first ``nb`` arms of ``W`` under the torque (N m) of
    the rows ``_TAU1``, ``_TAU2``; ``friction``: whether any of them has viscous or
    Coulomb friction (else the step leaves those terms out, with the same numbers).  The
    state before the step is left in ``_BK``."""
    if W.shape[1] != _RS:
        raise ValueError("the block workspace must have _RS columns")
    nb = min(max(nb, 0), BLOCK)

    def step(j, exact, kernel):
        """Arm ``j`` with ``kernel`` (a step of :mod:`armlab.sim.rk4`) from its state rows
        (fast modes, saving them to ``_BK``) or from ``_BK`` (``exact``); stores the new
        state and its sines and cosines; returns 1.0 if the fast mode was not valid."""
        src = _BK if exact else _Q1
        x1 = W[src, j]
        x2 = W[src + 1, j]
        v1 = W[src + 2, j]
        v2 = W[src + 3, j]
        if exact:
            s1, c1 = sincos(x1)
            s2, c2 = sincos(x2)
        else:
            s1 = W[_S1, j]
            c1 = W[_C1, j]
            s2 = W[_S2, j]
            c2 = W[_C2, j]
            W[_BK, j] = x1
            W[_BK + 1, j] = x2
            W[_BK + 2, j] = v1
            W[_BK + 3, j] = v2
        y1, y2, w1, w2, big = kernel(
            W[_PL, j], W[_PL + 1, j], W[_PL + 2, j], W[_PL + 3, j], W[_PL + 4, j],
            W[_PL + 5, j], W[_PL + 6, j], W[_PL + 7, j], W[_PL + 8, j],
            x1, x2, v1, v2, s1, c1, s2, c2, W[_TAU1, j], W[_TAU2, j],
            W[_DA1, j], W[_DA2, j], W[_DH1, j], W[_DH2, j], W[_DN1, j], W[_DN2, j], h,
        )  # fmt: skip
        W[_Q1, j] = y1
        W[_Q1 + 1, j] = y2
        W[_W1, j] = w1
        W[_W2, j] = w2
        s1, c1 = sincos(y1)
        s2, c2 = sincos(y2)
        W[_S1, j] = s1
        W[_C1, j] = c1
        W[_S2, j] = s2
        W[_C2, j] = c2
        return big

    def fast_pass(kernel):
        """Every arm in a fast mode; how many it was not valid for (an integer count: a
        float sum would need reassociation to vectorise)."""
        n_big = 0
        for j in range(nb):
            big = step(j, False, kernel)
            W[_BIG, j] = big
            n_big += 1 if big != 0.0 else 0
        return n_big

    n_big = fast_pass(rk4_step_fast) if friction else fast_pass(rk4_step_fast_rigid)
    if n_big > 0:
        for j in range(nb):
            if W[_BIG, j] != 0.0:
                step(j, True, rk4_step_exact)
