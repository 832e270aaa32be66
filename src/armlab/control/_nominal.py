"""Nominal-model terms computed inside controller laws (numba).

A controller's own model of the arm occupies rows 0-8 of its parameter matrix ``P``, in
:data:`armlab.model.dynamics.PLANT_FIELDS` order (``a1 a2 a3 g1 g2 b1 b2 fc1 fc2``).
"""

from __future__ import annotations

from armlab.model.dynamics import sgn
from armlab.numerics import inline_jit

N_NOMINAL = 9


@inline_jit
def nominal_torque(P, i, c1, s2, c2, c12, qd1, qd2, v1, v2, a1, a2):
    """``Mhat(q) a + Chat(q, qd) v + Ghat(q) + Fhat(qd)`` (N m), thesis eq. 4.37 / 5.1."""
    A1 = P[0, i]
    A2 = P[1, i]
    A3 = P[2, i]
    m12 = A2 + A3 * c2
    m11 = A1 + m12 + A3 * c2
    hh = A3 * s2
    gg2 = P[4, i] * c12
    t1 = m11 * a1 + m12 * a2 - hh * (qd2 * v1 + (qd1 + qd2) * v2) + P[3, i] * c1 + gg2
    t2 = m12 * a1 + A2 * a2 + hh * qd1 * v1 + gg2
    t1 += P[5, i] * qd1 + P[7, i] * sgn(qd1)
    t2 += P[6, i] * qd2 + P[8, i] * sgn(qd2)
    return t1, t2


@inline_jit
def nominal_gravity(P, i, c1, c12):
    """``Ghat(q)`` (N m)."""
    gg2 = P[4, i] * c12
    return P[3, i] * c1 + gg2, gg2


@inline_jit
def nominal_mass(P, i, c2):
    """Entries ``(M11, M12, M22)`` of ``Mhat(q)`` (kg m^2)."""
    m12 = P[1, i] + P[2, i] * c2
    return P[0, i] + m12 + P[2, i] * c2, m12, P[1, i]
