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
