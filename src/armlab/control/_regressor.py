"""Scalar helpers for laws (numba): the 2x5 regressor and solves with the nominal inertia.

:func:`regressor` is :meth:`armlab.model.TwoLinkArm.regressor` written out for one arm
(thesis sec. 5.3, eqs. 5.1, 5.5)::

    Y(q, qd, v, a) phi = M(q) a + C(q, qd) v + G(q),   phi = (a1, a2, a3, p4, p5)

    Y = [[a1, a1 + a2, (2 a1 + a2) c2 - s2 (qd2 v1 + (qd1 + qd2) v2), g c1, g c12],
         [0,  a1 + a2, c2 a1 + s2 qd1 v1,                               0,    g c12]]

(here ``a1``, ``a2`` are the entries of the acceleration ``a``).  Friction is not part of
it.  ``tests/control/test_regressor.py`` checks it against the NumPy version.
"""

from __future__ import annotations

import math

import numpy as np

from armlab.control._nominal import nominal_mass
from armlab.numerics import inline_jit
from armlab.numerics.fastmath import fmax

N_PHI = 5


@inline_jit
def regressor(c1, s2, c2, c12, qd1, qd2, v1, v2, a1, a2, g):
    """The 10 entries of ``Y`` row by row: ``y11 .. y15, y21 .. y25``."""
    y13 = (2.0 * a1 + a2) * c2 - s2 * (qd2 * v1 + (qd1 + qd2) * v2)
    y23 = c2 * a1 + s2 * qd1 * v1
    gc12 = g * c12
    return a1, a1 + a2, y13, g * c1, gc12, 0.0, a1 + a2, y23, 0.0, gc12


@inline_jit
def sliding_regressor(P, i, q1, q2, qd1, qd2, c1, s2, c2, c12, r1, r2, rd1, rd2, rdd1, rdd2):
    """``s = edot + lambda e`` and ``Y(q, qd, qd_r, qdd_r)`` of the reference velocity
    ``qd_r = qd_ref + lambda e`` (Slotine & Li 1987), for laws whose ``P`` holds lambda in
    rows 9, 10 and g in row 18.  Returns ``(s1, s2, y11 .. y15, y21 .. y25)``."""
    lam1 = P[9, i]
    lam2 = P[10, i]
    e1 = r1 - q1
    e2 = r2 - q2
    ed1 = rd1 - qd1
    ed2 = rd2 - qd2
    y11, y12, y13, y14, y15, y21, y22, y23, y24, y25 = regressor(
        c1, s2, c2, c12, qd1, qd2, rd1 + lam1 * e1, rd2 + lam2 * e2,
        rdd1 + lam1 * ed1, rdd2 + lam2 * ed2, P[18, i],
    )  # fmt: skip
    return ed1 + lam1 * e1, ed2 + lam2 * e2, y11, y12, y13, y14, y15, y21, y22, y23, y24, y25


@inline_jit
def solve_mass(P, i, c2, b1, b2):
    """``Mhat(q)^-1 b`` with the nominal inertia in rows 0-2 of ``P`` (explicit 2x2 inverse)."""
    m11, m12, m22 = nominal_mass(P, i, c2)
    inv = 1.0 / (m11 * m22 - m12 * m12)
    return (m22 * b1 - m12 * b2) * inv, (m11 * b2 - m12 * b1) * inv


@inline_jit
def sig(x, p):
    """``|x|^p sign(x)`` (the odd power of terminal and super-twisting sliding modes)."""
    return math.copysign(math.pow(abs(x), p), x)


@inline_jit
def sig_lin(x, p, delta):
    """``sig(x)^p`` for ``|x| >= delta``, the chord ``x delta^(p-1)`` inside (continuous).

    For ``p < 1`` this caps the slope at ``delta^(p-1)`` (the slope of ``sig`` is infinite
    at 0, which makes a sampled loop chatter).
    """
    return x * math.pow(fmax(abs(x), delta), p - 1.0)


def regressor_numpy(q, qd, v, a, g: float = 9.8) -> np.ndarray:
    """:func:`regressor` on one point, as a (2, 5) array (for tests and helpers)."""
    c1, s2, c2 = math.cos(q[0]), math.sin(q[1]), math.cos(q[1])
    c12 = math.cos(q[0] + q[1])
    y = regressor(c1, s2, c2, c12, qd[0], qd[1], v[0], v[1], a[0], a[1], g)
    return np.asarray(y, dtype=float).reshape(2, N_PHI)
