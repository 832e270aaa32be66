"""Computed torque with a nonlinear disturbance observer (NDOB).

Chen, Ballance, Gawthrop & O'Reilly, "A nonlinear disturbance observer for robotic
manipulators", IEEE Trans. Ind. Electron. 47(4) (2000), eqs. 7-13, with their choice
``p(qd) = c qd``, ``L(q) = dp/dqd Mhat^-1 = c Mhat(q)^-1``::

    d_hat = z + c qd
    zdot  = L(q) (Chat(q, qd) qd + Ghat(q) + Fhat(qd) - tau - d_hat),     z(0) = -c qd(0)

so that (exact model) ``d_hat_dot = c Mhat^-1 (d - d_hat)``: no acceleration is measured.
The observer feeds the computed-torque law (``e = q_ref - q``, ``s = edot + lambda e``)::

    tau = Mhat(q) (qdd_ref + lambda edot) + Chat qd + Ghat + Fhat + K_s s - d_hat

The law reports ``d_hat`` (N m).  The observer's slowest rate is ``c / lambda_max(Mhat)``;
the default ``c = omega_e max_q lambda_max(Mhat) = 255`` N m s/rad makes it
``omega_e = 100`` rad/s (tuning rule), with ``lambda`` and ``K_s`` of the rule.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from armlab.control import tuning_rule as R
from armlab.control._nominal import nominal_torque
from armlab.control._regressor import solve_mass
from armlab.control.base import Controller, pair, register, scalar
from armlab.control.smc import max_inverse_inertia
from armlab.numerics import inline_jit


@inline_jit
def law(P, X, i, t, Tc, q1, q2, qd1, qd2, s1, c1, s2, c2, s12, c12,
        r1, r2, rd1, rd2, rdd1, rdd2):  # fmt: skip
    """NDOB + CT; ``P``: nominal (0-8), lambda (9, 10), K_s (11, 12), c (13).
    ``X``: z (0, 1) in N m."""
    c = P[13, i]
    ed1 = rd1 - qd1
    ed2 = rd2 - qd2
    sv1 = ed1 + P[9, i] * (r1 - q1)
    sv2 = ed2 + P[10, i] * (r2 - q2)
    n1, n2 = nominal_torque(P, i, c1, s2, c2, c12, qd1, qd2, qd1, qd2,
                            rdd1 + P[9, i] * ed1, rdd2 + P[10, i] * ed2)  # fmt: skip
    h1, h2 = nominal_torque(P, i, c1, s2, c2, c12, qd1, qd2, qd1, qd2, 0.0, 0.0)
    d1 = X[0, i] + c * qd1
    d2 = X[1, i] + c * qd2
    w1 = P[11, i] * sv1 - d1
    w2 = P[12, i] * sv2 - d2
    t1 = n1 + w1
    t2 = n2 + w2
    z1, z2 = solve_mass(P, i, c2, h1 - t1 - d1, h2 - t2 - d2)
    X[0, i] += Tc * c * z1
    X[1, i] += Tc * c * z2
    return t1, t2, w1, w2, sv1, sv2, d1, d2


@register
@dataclass(frozen=True, kw_only=True)
class NDOBComputedTorque(Controller):
    """Computed torque with Chen's nonlinear disturbance observer (module docstring).

    Parameters
    ----------
    lam : (float, float)
        Slope of ``s`` (1/s); default (4, 4).
    K_s : (float, float)
        Stiffness on ``s`` (N m s/rad); default (240, 190).
    c : float
        Observer gain (N m s/rad; ``L = c Mhat^-1`` in 1/s), > 0; default 255.
    """

    name = "ndob_ct"
    law = law
    state_names = ("z1", "z2")
    lam: tuple[float, float] = R.LAMBDA
    K_s: tuple[float, float] = R.K_S
    c: float = R.NDOB_C

    def __post_init__(self) -> None:
        object.__setattr__(self, "lam", pair("lam", self.lam))
        object.__setattr__(self, "K_s", pair("K_s", self.K_s))
        object.__setattr__(self, "c", scalar("c", self.c, unit="1/s"))

    def param_row(self) -> np.ndarray:
        return np.concatenate([self.nominal_row(), self.lam, self.K_s, [self.c]])

    def initial_state(self, q0, qd0, ref0) -> np.ndarray:
        """``z(0) = -c qd(0)``: the estimate starts at 0."""
        return -self.c * np.array([qd0[0], qd0[1]], dtype=float)

    def loop_rate(self) -> float | None:
        """``max over q of lambda_max(Mhat^-1 max(K_s, c))`` (1/s): observer or feedback."""
        g = np.maximum(np.asarray(self.K_s), self.c)
        return max_inverse_inertia(self.nominal, g)
