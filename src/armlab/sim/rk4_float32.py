"""The plain arm's RK4 step of a block in single precision (float32), for the environments.

The environments' ``precision="float32"`` (:mod:`armlab.gym`, ``docs/gym.md``) steps the
plant with this module instead of :func:`armlab.sim.plant_step.rk4_block`: the same
method (classical RK4, Butcher, *Numerical Methods for ODEs*, 2016, eq. 235a), the same
plant (:mod:`armlab.model.dynamics`, thesis eq. 3.20 with the corrections of
``docs/model.md``), the same fast and exact modes of the stages' sines and cosines
(:mod:`armlab.sim.rk4`) and the same order of operations, every one of them in float32.
An AVX-512 vector then holds 16 arms instead of 8, and a division or a sine costs less:
the step of a block runs about 2.2x faster (``benchmarks/gym.py`` prints both).

The price is float32 rounding, ``2**-24`` (6e-8) relative per operation: the state is
rounded to float32 at every step, so a trajectory drifts from the float64 one by about
``1e-7`` rad per step where the loop does not damp it (``docs/gym.md`` gives the measured
gap on the thesis case; a test bounds it).  It is an environment's choice, for learning;
:func:`armlab.sim.simulate` and every result of armlab stay in float64.

Layout: a block's arms in a float32 array ``F`` of shape ``(F_ROWS, F_RS)``, arm ``j`` in
column ``j``, rows ``F_*`` below (their distances compile-time constants, as in
:mod:`armlab.sim.workspace`, so that the arm loops vectorise without alias checks; the
row stride is ``BLOCK`` plus one cache line, not a multiple of 4 KiB).
:func:`load_block` fills it from a float64 block workspace, :func:`store_block` writes
the new state back.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from armlab.numerics import inline_jit
from armlab.sim.workspace import _DA1, _PL, _Q1, _TAU1, BLOCK

F_RS = BLOCK + 16  # row stride (float32 elements)
F_PL = 0  # 9 rows: a1 a2 a3 g1 g2 b1 b2 fc1 fc2 (PLANT_FIELDS)
F_X = 9  # 8 rows: q1 q2 (rad), qd1 qd2 (rad/s), sin q1, cos q1, sin q2, cos q2
F_TAU = 17  # 2 rows: torque held over the step (N m)
F_D = 19  # 6 rows: disturbance (N m) at t (joint 1, 2), t + h/2, t + h
F_BK = 25  # 4 rows: the state before the step (for the arms redone in the exact mode)
F_BIG = 29  # 1.0 where the fast mode was not valid this step
F_ROWS = 30

_f = np.float32
_0, _1, _2, _HALF, _SIX = _f(0.0), _f(1.0), _f(2.0), _f(0.5), _f(6.0)
_FOUR, _QUARTER, _THREE = _f(4.0), _f(0.25), _f(3.0)
#: Largest stage increment (rad) of the fast mode's rotation, as :mod:`armlab.sim.rk4`.
ROT_MAX = _f(0.125)
# sin d, cos d for |d| <= ROT_MAX: Taylor series to d^5 and d^6 (the first omitted terms,
# d^7 / 7! and d^8 / 8!, are 9e-11 and 1.5e-12, far below float32's 6e-8 relative)
_T3, _T5, _T4, _T6 = _f(-1.0 / 6.0), _f(1.0 / 120.0), _f(1.0 / 24.0), _f(-1.0 / 720.0)
# sincos: reduction by pi/2 in three parts (the first exact in 8 bits, so n * _P1 is
# exact for |n| < 2**16), then Cephes' sinf / cosf minimax polynomials on [-pi/4, pi/4]
# (S. L. Moshier, Cephes Math Library, sinf.c; about 1 ulp)
_TWO_OVER_PI = _f(2.0 / math.pi)
_P1, _P2, _P3 = _f(1.5703125), _f(4.837512969970703125e-4), _f(7.54978995489188216e-8)
_S1, _S2, _S3 = _f(-1.6666654611e-1), _f(8.3321608736e-3), _f(-1.9515295891e-4)
_C1c, _C2c, _C3c = _f(4.166664568298827e-2), _f(-1.388731625493765e-3), _f(2.443315711809948e-5)


@inline_jit
def sincos32(x):
    """``(sin x, cos x)`` of a float32 ``x`` (rad), in float32, branch-free (the quadrant
    as a float, so that no 64-bit integer halves the vector width)."""
    n = np.floor(x * _TWO_OVER_PI + _HALF)
    z = ((x - n * _P1) - n * _P2) - n * _P3
    zz = z * z
    sp = z + z * zz * (_S1 + zz * (_S2 + zz * _S3))
    cp = _1 - _HALF * zz + zz * zz * (_C1c + zz * (_C2c + zz * _C3c))
    k = n - _FOUR * np.floor(n * _QUARTER)  # n mod 4: 0, 1, 2 or 3
    odd = (k == _1) | (k == _THREE)
    s = cp if odd else sp
    c = -sp if odd else cp
    neg = k >= _2
    return (-s if neg else s), (-c if neg else c)


@inline_jit
def rotate32(s, c, d):
    """``(sin(x + d), cos(x + d))`` from ``s = sin x``, ``c = cos x`` for ``|d| <= ROT_MAX``."""
    dd = d * d
    sd = d + d * dd * (_T3 + dd * _T5)
    cd = _1 - _HALF * dd + dd * dd * (_T4 + dd * _T6)
    return s * cd + c * sd, c * cd - s * sd


@inline_jit
def _turn_fast(s, c, x, d):
    return rotate32(s, c, d)


@inline_jit
def _turn_exact(s, c, x, d):
    if abs(d) > ROT_MAX:
        return sincos32(x + d)
    return rotate32(s, c, d)


@inline_jit
def _sgn(x):
    return (_1 if x > _0 else _0) - (_1 if x < _0 else _0)


@inline_jit
def accel_rigid32(a1, a2, a3, g1, g2, c1, s2, c2, c12, qd1, qd2, u1, u2):
    """:func:`armlab.model.dynamics.accel_rigid` in float32 (rad/s^2; ``u`` in N m)."""
    ac2 = a3 * c2
    m12 = a2 + ac2
    m11 = a1 + m12 + ac2
    h = a3 * s2
    gg2 = g2 * c12
    r1 = u1 + h * qd2 * (qd1 + qd1 + qd2) - g1 * c1 - gg2
    r2 = u2 - h * qd1 * qd1 - gg2
    inv_det = _1 / (a1 * a2 - ac2 * ac2)
    return (a2 * r1 - m12 * r2) * inv_det, (m11 * r2 - m12 * r1) * inv_det


@inline_jit
def accel32(a1, a2, a3, g1, g2, b1, b2, fc1, fc2, c1, s2, c2, c12, qd1, qd2, u1, u2):
    """:func:`armlab.model.dynamics.accel` in float32: friction ``b qd + fc sign(qd)``."""
    r1 = u1 - b1 * qd1 - fc1 * _sgn(qd1)
    r2 = u2 - b2 * qd2 - fc2 * _sgn(qd2)
    return accel_rigid32(a1, a2, a3, g1, g2, c1, s2, c2, c12, qd1, qd2, r1, r2)


@inline_jit
def accel_frictionless32(a1, a2, a3, g1, g2, b1, b2, fc1, fc2, c1, s2, c2, c12, qd1, qd2, u1, u2):
    """:func:`accel32` of an arm without friction (fewer operations)."""
    return accel_rigid32(a1, a2, a3, g1, g2, c1, s2, c2, c12, qd1, qd2, u1, u2)


@inline_jit
def rk4_step32(turn, acc, a1, a2, a3, g1, g2, b1, b2, fc1, fc2, x1, x2, v1, v2, s1, c1, s2, c2,
               u1, u2, da1, da2, dh1, dh2, dn1, dn2, h):  # fmt: skip
    """:func:`armlab.sim.rk4.rk4_step` in float32: one RK4 step of ``h`` s of one arm;
    returns the new state and ``big`` (1 where a stage increment exceeded ``ROT_MAX``)."""
    hh = _HALF * h
    h6 = h / _SIX
    k1a, k1b = acc(a1, a2, a3, g1, g2, b1, b2, fc1, fc2, c1, s2, c2, c1 * c2 - s1 * s2,
                   v1, v2, u1 + da1, u2 + da2)  # fmt: skip
    d1 = hh * v1
    d2 = hh * v2
    m1 = abs(d1)
    m2 = abs(d2)
    p1 = v1 + hh * k1a
    p2 = v2 + hh * k1b
    S1, C1 = turn(s1, c1, x1, d1)
    S2, C2 = turn(s2, c2, x2, d2)
    k2a, k2b = acc(a1, a2, a3, g1, g2, b1, b2, fc1, fc2, C1, S2, C2, C1 * C2 - S1 * S2,
                   p1, p2, u1 + dh1, u2 + dh2)  # fmt: skip
    d1 = hh * p1
    d2 = hh * p2
    m1 = abs(d1) if abs(d1) > m1 else m1
    m2 = abs(d2) if abs(d2) > m2 else m2
    z1 = v1 + hh * k2a
    z2 = v2 + hh * k2b
    S1, C1 = turn(s1, c1, x1, d1)
    S2, C2 = turn(s2, c2, x2, d2)
    k3a, k3b = acc(a1, a2, a3, g1, g2, b1, b2, fc1, fc2, C1, S2, C2, C1 * C2 - S1 * S2,
                   z1, z2, u1 + dh1, u2 + dh2)  # fmt: skip
    d1 = h * z1
    d2 = h * z2
    m1 = abs(d1) if abs(d1) > m1 else m1
    m2 = abs(d2) if abs(d2) > m2 else m2
    w1 = v1 + h * k3a
    w2 = v2 + h * k3b
    S1, C1 = turn(s1, c1, x1, d1)
    S2, C2 = turn(s2, c2, x2, d2)
    k4a, k4b = acc(a1, a2, a3, g1, g2, b1, b2, fc1, fc2, C1, S2, C2, C1 * C2 - S1 * S2,
                   w1, w2, u1 + dn1, u2 + dn2)  # fmt: skip
    big = _1 if (m1 > ROT_MAX or m2 > ROT_MAX) else _0
    return (
        x1 + h6 * (v1 + _2 * (p1 + z1) + w1),
        x2 + h6 * (v2 + _2 * (p2 + z2) + w2),
        v1 + h6 * (k1a + _2 * (k2a + k3a) + k4a),
        v2 + h6 * (k1b + _2 * (k2b + k3b) + k4b),
        big,
    )


@inline_jit
def _fast(a1, a2, a3, g1, g2, b1, b2, fc1, fc2, x1, x2, v1, v2, s1, c1, s2, c2,
          u1, u2, da1, da2, dh1, dh2, dn1, dn2, h):  # fmt: skip
    return rk4_step32(_turn_fast, accel32, a1, a2, a3, g1, g2, b1, b2, fc1, fc2, x1, x2,
                      v1, v2, s1, c1, s2, c2, u1, u2, da1, da2, dh1, dh2, dn1, dn2, h)  # fmt: skip


@inline_jit
def _fast_rigid(a1, a2, a3, g1, g2, b1, b2, fc1, fc2, x1, x2, v1, v2, s1, c1, s2, c2,
                u1, u2, da1, da2, dh1, dh2, dn1, dn2, h):  # fmt: skip
    return rk4_step32(_turn_fast, accel_frictionless32, a1, a2, a3, g1, g2, b1, b2, fc1, fc2,
                      x1, x2, v1, v2, s1, c1, s2, c2, u1, u2, da1, da2, dh1, dh2, dn1, dn2,
                      h)  # fmt: skip


@inline_jit
def _exact(a1, a2, a3, g1, g2, b1, b2, fc1, fc2, x1, x2, v1, v2, s1, c1, s2, c2,
           u1, u2, da1, da2, dh1, dh2, dn1, dn2, h):  # fmt: skip
    return rk4_step32(_turn_exact, accel32, a1, a2, a3, g1, g2, b1, b2, fc1, fc2, x1, x2,
                      v1, v2, s1, c1, s2, c2, u1, u2, da1, da2, dh1, dh2, dn1, dn2, h)  # fmt: skip


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def rk4_block32(F, nb, h, friction):
    """One RK4 step of ``h`` s (float32) of the first ``nb`` arms of ``F`` under the torque
    (N m) of its rows ``F_TAU``; ``friction``: whether any of them has viscous or Coulomb
    friction (else the step leaves those terms out).  Every arm in the fast mode, then the
    arms it was not valid for again in the exact mode, as
    :func:`armlab.sim.plant_step.rk4_block`.

    Parameters
    ----------
    F : (F_ROWS, F_RS) float32
        The block (module docstring); state and trig rows advanced in place.
    nb : int
        Arms of the block (at most ``BLOCK``).
    h : float32
        Step (s).
    friction : bool
        Any arm with friction.
    """
    if F.shape[1] != F_RS:
        raise ValueError("the float32 block must have F_RS columns")
    nb = min(max(nb, 0), BLOCK)

    def step(j, exact, kernel):
        src = F_BK if exact else F_X
        x1 = F[src, j]
        x2 = F[src + 1, j]
        v1 = F[src + 2, j]
        v2 = F[src + 3, j]
        if exact:
            s1, c1 = sincos32(x1)
            s2, c2 = sincos32(x2)
        else:
            s1 = F[F_X + 4, j]
            c1 = F[F_X + 5, j]
            s2 = F[F_X + 6, j]
            c2 = F[F_X + 7, j]
            F[F_BK, j] = x1
            F[F_BK + 1, j] = x2
            F[F_BK + 2, j] = v1
            F[F_BK + 3, j] = v2
        y1, y2, w1, w2, big = kernel(
            F[F_PL, j], F[F_PL + 1, j], F[F_PL + 2, j], F[F_PL + 3, j], F[F_PL + 4, j],
            F[F_PL + 5, j], F[F_PL + 6, j], F[F_PL + 7, j], F[F_PL + 8, j],
            x1, x2, v1, v2, s1, c1, s2, c2, F[F_TAU, j], F[F_TAU + 1, j],
            F[F_D, j], F[F_D + 1, j], F[F_D + 2, j], F[F_D + 3, j], F[F_D + 4, j],
            F[F_D + 5, j], h,
        )  # fmt: skip
        F[F_X, j] = y1
        F[F_X + 1, j] = y2
        F[F_X + 2, j] = w1
        F[F_X + 3, j] = w2
        s1, c1 = sincos32(y1)
        s2, c2 = sincos32(y2)
        F[F_X + 4, j] = s1
        F[F_X + 5, j] = c1
        F[F_X + 6, j] = s2
        F[F_X + 7, j] = c2
        F[F_BIG, j] = big  # (counted in a loop of its own: a 64-bit count in this loop
        # would make LLVM vectorise it 8 arms wide instead of 16)

    if friction:
        for j in range(nb):
            step(j, False, _fast)
    else:
        for j in range(nb):
            step(j, False, _fast_rigid)
    n_big = 0
    for j in range(nb):
        n_big += 0 if F[F_BIG, j] == _0 else 1
    if n_big > 0:
        for j in range(nb):
            if F[F_BIG, j] != _0:
                step(j, True, _exact)


@njit(cache=True, error_model="numpy")
def load_block(F, W, nb, disturbance_only):
    """Round the rows of the first ``nb`` arms of a float64 block workspace ``W``
    (:mod:`armlab.sim.workspace`) into ``F``: plant, state and its trig values, torque and
    disturbance, or (``disturbance_only``) the disturbance rows alone.  Every arm has the
    plant of column 0 (an environment's arms share one scenario): read once, not per arm."""
    nb = min(max(nb, 0), BLOCK)
    for j in range(nb):
        for r in range(6):
            F[F_D + r, j] = W[_DA1 + r, j]
    if disturbance_only:
        return
    for r in range(9):
        p0 = W[_PL + r, 0]
        for j in range(nb):
            F[F_PL + r, j] = p0
    for j in range(nb):
        for r in range(8):
            F[F_X + r, j] = W[_Q1 + r, j]
        for r in range(2):
            F[F_TAU + r, j] = W[_TAU1 + r, j]


@njit(cache=True, error_model="numpy")
def store_block(W, F, nb):
    """The state and its trig values of the first ``nb`` arms of ``F`` back into ``W``
    (exactly: float32 to float64 loses nothing; both layouts order them q1 q2 qd1 qd2
    sin q1 cos q1 sin q2 cos q2)."""
    nb = min(max(nb, 0), BLOCK)
    for j in range(nb):
        for r in range(8):
            W[_Q1 + r, j] = F[F_X + r, j]
