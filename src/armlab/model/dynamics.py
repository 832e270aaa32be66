"""Scalar two-link dynamics for the compiled loop (numba).

The plant of one arm is the row of 9 lumped numbers ``PLANT_FIELDS`` (see
``docs/architecture.md`` and :meth:`armlab.model.TwoLinkArm.lumped`):

    M11 = a1 + a2 + 2 a3 cos q2,  M12 = a2 + a3 cos q2,  M22 = a2,   h = a3 sin q2
    C qd = [-h qd2 (2 qd1 + qd2),  h qd1^2]
    G    = [g1 cos q1 + g2 cos(q1 + q2),  g2 cos(q1 + q2)]     (g1 = g p4, g2 = g p5)
    F    = b qd + fc sign(qd)

which is thesis eq. 3.20 with the corrections of docs/model.md errata 1 and 9, generalised to links
with centre-of-mass offsets, inertias and a tip payload.
"""

from __future__ import annotations

import numpy as np

from armlab.model.arm import lumped_parameters
from armlab.numerics import inline_jit
from armlab.numerics.fastmath import exp_neg, tanh

PLANT_FIELDS = ("a1", "a2", "a3", "g1", "g2", "b1", "b2", "fc1", "fc2")


def plant_row(arm) -> np.ndarray:
    """Return the 9 lumped plant numbers of ``arm`` in ``PLANT_FIELDS`` order."""
    return plant_rows([arm])[:, 0]


_ARM_FIELDS = ("m1", "m2", "l1", "l2", "lc1", "lc2", "I1", "I2", "payload", "g",
               "b1", "b2", "fc1", "fc2")  # fmt: skip


def plant_rows(arms) -> np.ndarray:
    """The plant rows of many arms at once: shape (9, len(arms)), ``PLANT_FIELDS`` order."""
    f = np.array([[getattr(a, name) for name in _ARM_FIELDS] for a in arms], dtype=np.float64).T
    m1, m2, l1, l2, lc1, lc2, I1, I2, mp, g, b1, b2, fc1, fc2 = f
    a1, a2, a3, p4, p5 = lumped_parameters(m1, m2, l1, l2, lc1, lc2, I1, I2, mp)
    return np.stack([a1, a2, a3, g * p4, g * p5, b1, b2, fc1, fc2])


@inline_jit
def sgn(x: float) -> float:
    """Sign of ``x`` as a float (0 at 0), branch-free."""
    return (1.0 if x > 0.0 else 0.0) - (1.0 if x < 0.0 else 0.0)


@inline_jit
def accel_rigid(
    a1, a2, a3, g1, g2, c1, s2, c2, c12, qd1, qd2, u1, u2
) -> tuple[float, float]:  # fmt: skip
    """Joint accelerations (rad/s^2) under the generalised torque ``u`` (N m), no friction.

    Solves ``M qdd = u - C qd - G`` with the explicit inverse of the 2x2 mass matrix,
    whose determinant is ``a1 a2 - (a3 cos q2)^2`` (the terms in ``a2^2`` and ``a2 a3 c2``
    of ``M11 M22 - M12^2`` cancel; computing them would only add rounding).
    """
    ac2 = a3 * c2
    m12 = a2 + ac2
    m11 = a1 + m12 + ac2
    h = a3 * s2
    gg2 = g2 * c12
    r1 = u1 + h * qd2 * (qd1 + qd1 + qd2) - g1 * c1 - gg2
    r2 = u2 - h * qd1 * qd1 - gg2
    inv_det = 1.0 / (a1 * a2 - ac2 * ac2)
    return (a2 * r1 - m12 * r2) * inv_det, (m11 * r2 - m12 * r1) * inv_det


@inline_jit
def accel(
    a1, a2, a3, g1, g2, b1, b2, fc1, fc2, c1, s2, c2, c12, qd1, qd2, u1, u2
) -> tuple[float, float]:  # fmt: skip
    """Joint accelerations (rad/s^2) of the arm under the generalised torque ``u`` (N m).

    ``u = tau + d``; friction ``b qd + fc sign(qd)`` is subtracted here, the Coriolis and
    gravity terms in :func:`accel_rigid`.
    """
    return accel_rigid(a1, a2, a3, g1, g2, c1, s2, c2, c12, qd1, qd2,
                       u1 - b1 * qd1 - fc1 * sgn(qd1), u2 - b2 * qd2 - fc2 * sgn(qd2))  # fmt: skip


@inline_jit
def accel_frictionless(
    a1, a2, a3, g1, g2, b1, b2, fc1, fc2, c1, s2, c2, c12, qd1, qd2, u1, u2
) -> tuple[float, float]:  # fmt: skip
    """:func:`accel` of an arm with ``b = fc = 0`` (the same signature; those are unused).

    Gives the same numbers as :func:`accel` with zero friction (``u - 0 qd`` is ``u``), in
    fewer operations: the loop uses it for blocks of arms without friction.
    """
    return accel_rigid(a1, a2, a3, g1, g2, c1, s2, c2, c12, qd1, qd2, u1, u2)


# ---- the extended plant of the loop's UNMODELLED variant ---------------------------------
@inline_jit
def stribeck_sign(qd: float, inv_eps: float) -> float:
    """``tanh(qd / eps)`` for ``inv_eps = 1 / eps > 0`` (s/rad), else (``inv_eps = 0``)
    :func:`sgn` (the regularised Coulomb term of Olsson et al., European J. Control 4(3),
    1998, section 3); the vectorisable :func:`armlab.numerics.fastmath.tanh`, within
    3e-16 of libm's."""
    return tanh(qd * inv_eps) if inv_eps > 0.0 else sgn(qd)


@inline_jit
def stribeck_level(fc: float, fs: float, inv_vs: float, qd: float) -> float:
    """Friction level ``fc + (fs - fc) exp(-(qd / vs)^2)`` (N m) of the Stribeck curve
    (Armstrong-Helouvry, Dupont and Canudas de Wit, Automatica 30(7), 1994, eq. 2.4).

    The Stribeck velocity enters as ``inv_vs = 1 / vs`` (s/rad).  With ``fs = fc`` it is
    ``fc`` exactly (``0 * exp(..)`` is 0).  ``exp`` is the vectorisable
    :func:`armlab.numerics.fastmath.exp_neg` (below 4e-16 relative)."""
    x = qd * inv_vs
    return fc + (fs - fc) * exp_neg(-(x * x))


@inline_jit
def _accel_inertia(
    a1, a2, a3, g1, g2, jr1, jr2, c1, s2, c2, c12, qd1, qd2, r1u, r2u
) -> tuple[float, float]:  # fmt: skip
    """:func:`accel_rigid` with the actuators' rotor inertia ``jr`` (kg m^2, at the joint)
    on the diagonal of the mass matrix, under the torque ``r`` (N m) left after friction.

    The determinant ``(a1 a2 - (a3 c2)^2) + (jr2 M11 + jr1 (a2 + jr2))`` (that of
    ``M + diag(jr1, jr2)``) adds an exact zero for ``jr = 0``.
    """
    ac2 = a3 * c2
    m12 = a2 + ac2
    m11 = a1 + m12 + ac2
    h = a3 * s2
    gg2 = g2 * c12
    r1 = r1u + h * qd2 * (qd1 + qd1 + qd2) - g1 * c1 - gg2
    r2 = r2u - h * qd1 * qd1 - gg2
    n11 = m11 + jr1
    n22 = a2 + jr2
    det0 = a1 * a2 - ac2 * ac2
    inv_det = 1.0 / (det0 + (jr2 * m11 + jr1 * n22))
    return (n22 * r1 - m12 * r2) * inv_det, (n11 * r2 - m12 * r1) * inv_det


@inline_jit
def accel_ext(
    a1, a2, a3, g1, g2, b1, b2, fc1, fc2, fs1, fs2, iv1, iv2, ie1, ie2, jr1, jr2,
    c1, s2, c2, c12, qd1, qd2, u1, u2,
) -> tuple[float, float]:  # fmt: skip
    """:func:`accel` with Stribeck friction, a regularised sign and the actuators' rotor
    inertia ``jr`` (kg m^2, at the joint) on the diagonal of the mass matrix.  ``iv`` is
    the reciprocal Stribeck velocity and ``ie`` the reciprocal regularisation width (s/rad;
    ``ie = 0``: the sign itself).

    With ``fs = fc``, ``ie = 0`` and ``jr = 0`` it gives :func:`accel`'s numbers bit for
    bit: the friction is ``u - b qd - fc sgn(qd)`` in the same order, and the determinant
    (:func:`_accel_inertia`) adds an exact zero.
    """
    f1 = stribeck_level(fc1, fs1, iv1, qd1)
    f2 = stribeck_level(fc2, fs2, iv2, qd2)
    w1 = stribeck_sign(qd1, ie1)
    w2 = stribeck_sign(qd2, ie2)
    return _accel_inertia(a1, a2, a3, g1, g2, jr1, jr2, c1, s2, c2, c12, qd1, qd2,
                          u1 - b1 * qd1 - f1 * w1, u2 - b2 * qd2 - f2 * w2)  # fmt: skip


@inline_jit
def accel_ext_coulomb(
    a1, a2, a3, g1, g2, b1, b2, fc1, fc2, fs1, fs2, iv1, iv2, ie1, ie2, jr1, jr2,
    c1, s2, c2, c12, qd1, qd2, u1, u2,
) -> tuple[float, float]:  # fmt: skip
    """:func:`accel_ext` of arms whose friction is :func:`accel`'s, ``b qd + fc sgn(qd)``
    (``fs = fc``, ``ie = 0``; ``fs``, ``iv``, ``ie`` are unused): the same numbers bit for
    bit, without the Stribeck ``exp`` and the ``tanh``, which are most of the extended
    step's cost.  The plant step uses it for blocks of arms without those terms.
    """
    return _accel_inertia(a1, a2, a3, g1, g2, jr1, jr2, c1, s2, c2, c12, qd1, qd2,
                          u1 - b1 * qd1 - fc1 * sgn(qd1),
                          u2 - b2 * qd2 - fc2 * sgn(qd2))  # fmt: skip
