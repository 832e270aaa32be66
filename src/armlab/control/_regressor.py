"""The 2x5 regressor of the two-link arm, written out for numba.

:func:`regressor` is :meth:`armlab.model.TwoLinkArm.regressor` written out for one arm
(thesis sec. 5.3, eqs. 5.1, 5.5)::

    Y(q, qd, v, a) phi = M(q) a + C(q, qd) v + G(q),   phi = (a1, a2, a3, p4, p5)

    Y = [[a1, a1 + a2, (2 a1 + a2) c2 - s2 (qd2 v1 + (qd1 + qd2) v2), g c1, g c12],
         [0,  a1 + a2, c2 a1 + s2 qd1 v1,                               0,    g c12]]

(here ``a1``, ``a2`` are the entries of the acceleration ``a``).  Friction is not part of
it.  Laws reach it as ``c.nominal.regressor(v, a)`` (:mod:`armlab.sim.law_helpers`);
``tests/control/test_regressor.py`` checks it against the NumPy version.
"""

from __future__ import annotations

import math

import numpy as np

from armlab.numerics import inline_jit

N_PHI = 5


@inline_jit
def regressor(c1, s2, c2, c12, qd1, qd2, v1, v2, a1, a2, g):
    """The 10 entries of ``Y`` row by row: ``y11 .. y15, y21 .. y25``."""
    y13 = (2.0 * a1 + a2) * c2 - s2 * (qd2 * v1 + (qd1 + qd2) * v2)
    y23 = c2 * a1 + s2 * qd1 * v1
    gc12 = g * c12
    return a1, a1 + a2, y13, g * c1, gc12, 0.0, a1 + a2, y23, 0.0, gc12


def regressor_numpy(q, qd, v, a, g: float = 9.8) -> np.ndarray:
    """:func:`regressor` on one point, as a (2, 5) array (for tests and helpers)."""
    c1, s2, c2 = math.cos(q[0]), math.sin(q[1]), math.cos(q[1])
    c12 = math.cos(q[0] + q[1])
    y = regressor(c1, s2, c2, c12, qd[0], qd[1], v[0], v[1], a[0], a[1], g)
    return np.asarray(y, dtype=float).reshape(2, N_PHI)
