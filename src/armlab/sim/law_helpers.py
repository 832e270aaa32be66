"""The nominal-model helpers that a law calls as ``c.nominal.<name>(...)`` (numba).

:mod:`armlab.sim.lawgen` turns ``tau = c.nominal.torque(a)`` into a call of
:func:`nominal_torque` with one argument per joint.  The controller's own model of the arm
is in the first rows of its parameter column (:data:`armlab.control.params.N_NOMINAL_ROWS`):
the 9 lumped numbers ``a1 a2 a3 g1 g2 b1 b2 fc1 fc2`` (:data:`armlab.model.dynamics.
PLANT_FIELDS`), ``g`` and the 5 base parameters ``theta`` of the regressor.  The measured
angles' sines and cosines and the measured rates are read from the workspace rows.

These are the two-link arm's formulas (thesis eqs. 3.20, 4.37, 5.1; ``docs/model.md``); an
arm with more joints brings its own helpers, and the laws that call them stay the same.
"""

from __future__ import annotations

from armlab.control._regressor import regressor
from armlab.model.dynamics import sgn
from armlab.numerics import inline_jit
from armlab.sim.loop import _C1, _C2, _CP, _S1, _S2, _W1, _W2


@inline_jit
def _trig(W, i):
    """``cos q1, sin q2, cos q2, cos(q1 + q2)`` of the measured angles."""
    c1 = W[_C1, i]
    s2 = W[_S2, i]
    c2 = W[_C2, i]
    return c1, s2, c2, c1 * c2 - W[_S1, i] * s2


@inline_jit
def nominal_torque(W, i, v1, v2, a1, a2):
    """``Mhat(q) a + Chat(q, qd) v + Ghat(q) + Fhat(qd)`` (N m), thesis eq. 4.37 / 5.1."""
    c1, s2, c2, c12 = _trig(W, i)
    qd1 = W[_W1, i]
    qd2 = W[_W2, i]
    A1 = W[_CP, i]
    A2 = W[_CP + 1, i]
    A3 = W[_CP + 2, i]
    m12 = A2 + A3 * c2
    m11 = A1 + m12 + A3 * c2
    hh = A3 * s2
    gg2 = W[_CP + 4, i] * c12
    t1 = m11 * a1 + m12 * a2 - hh * (qd2 * v1 + (qd1 + qd2) * v2) + W[_CP + 3, i] * c1 + gg2
    t2 = m12 * a1 + A2 * a2 + hh * qd1 * v1 + gg2
    t1 += W[_CP + 5, i] * qd1 + W[_CP + 7, i] * sgn(qd1)
    t2 += W[_CP + 6, i] * qd2 + W[_CP + 8, i] * sgn(qd2)
    return t1, t2


@inline_jit
def nominal_gravity(W, i):
    """``Ghat(q)`` (N m)."""
    c1, _, _, c12 = _trig(W, i)
    gg2 = W[_CP + 4, i] * c12
    return W[_CP + 3, i] * c1 + gg2, gg2


@inline_jit
def nominal_friction(W, i):
    """``Fhat(qd) = b qd + fc sign(qd)`` (N m)."""
    qd1 = W[_W1, i]
    qd2 = W[_W2, i]
    return (W[_CP + 5, i] * qd1 + W[_CP + 7, i] * sgn(qd1),
            W[_CP + 6, i] * qd2 + W[_CP + 8, i] * sgn(qd2))  # fmt: skip


@inline_jit
def nominal_solve(W, i, b1, b2):
    """``Mhat(q)^-1 b`` (explicit 2x2 inverse)."""
    c2 = W[_C2, i]
    m12 = W[_CP + 1, i] + W[_CP + 2, i] * c2
    m11 = W[_CP, i] + m12 + W[_CP + 2, i] * c2
    m22 = W[_CP + 1, i]
    inv = 1.0 / (m11 * m22 - m12 * m12)
    return (m22 * b1 - m12 * b2) * inv, (m11 * b2 - m12 * b1) * inv


@inline_jit
def nominal_mass_times(W, i, v1, v2):
    """``Mhat(q) v``."""
    c2 = W[_C2, i]
    m12 = W[_CP + 1, i] + W[_CP + 2, i] * c2
    m11 = W[_CP, i] + m12 + W[_CP + 2, i] * c2
    m22 = W[_CP + 1, i]
    return m11 * v1 + m12 * v2, m12 * v1 + m22 * v2


@inline_jit
def nominal_regressor(W, i, v1, v2, a1, a2):
    """``Y(q, qd, v, a)`` (2 x 5, row by row), thesis eq. 5.1, with the nominal ``g``."""
    c1, s2, c2, c12 = _trig(W, i)
    return regressor(c1, s2, c2, c12, W[_W1, i], W[_W2, i], v1, v2, a1, a2, W[_CP + 9, i])
