"""Robust control with parametric bound estimation through the regressor (thesis ch. 5).

Thesis eqs. 5.4-5.6 (SPEC section 4), after Spong, "On the robust control of robot
manipulators", IEEE TAC 37(11) (1992), with the bound ``rho`` estimated as in Koo & Kim,
"Robust control of robot manipulators with parametric uncertainty", IEEE TAC 39(6) (1994).
The thesis writes ``qtilde = q - q_d``, ``s_th = qtilde_dot + Lambda qtilde = -s`` and
``tau = Y (phi0 + p) - K s_th``; in armlab's convention (``e = q_ref - q``,
``s = edot + lambda e``)::

    v = qd_ref + lambda e,   a = qdd_ref + lambda edot                 (thesis: v, a = vdot)
    tau = Y(q, qd, v, a) (phi0 + p) + Fhat(qd) + K s                   (eq. 5.5)
    p   = rho_hat w / max(|w|, eps),     w = Y^T s                     (Spong's p, boundary eps)
    rho_hat_dot = gamma (|w| - sigma rho_hat),   rho_hat(0) = rho0

With ``phi_tilde = phi0 - phi`` and ``|phi_tilde| <= rho`` the closed loop is
``M sdot + C s + K s = Y (phi - phi0 - p) - d`` (eq. 5.6 with armlab's signs), and
``V = s^T M s / 2 + (rho - rho_hat)^2 / (2 gamma)`` decreases outside the layer; ``sigma``
(leakage) keeps ``rho_hat`` bounded inside it.  ``phi0`` is the nominal arm's
:meth:`~armlab.model.TwoLinkArm.parameters`.  Defaults: ``lambda``, ``K = K_s`` of the tuning
rule; ``gamma = 0.5``, ``sigma = 0.05`` 1/s, ``eps = 0.5`` (units of ``|Y^T s|``), ``rho0 = 0``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from armlab.control import tuning_rule as R
from armlab.control._regressor import sliding_regressor
from armlab.control.base import Controller, pair, register
from armlab.control.smc import max_inverse_inertia
from armlab.errors import ParameterError
from armlab.model.dynamics import sgn
from armlab.numerics import inline_jit
from armlab.numerics.fastmath import fmax


@inline_jit
def law(P, X, i, t, Tc, q1, q2, qd1, qd2, s1, c1, s2, c2, s12, c12,
        r1, r2, rd1, rd2, rdd1, rdd2):  # fmt: skip
    """Robust bound; ``P``: nominal (0-8), lambda (9, 10), K (11, 12), phi0 (13-17), g (18),
    gamma (19), sigma (20), eps (21).  ``X``: rho_hat (0)."""
    sv1, sv2, y11, y12, y13, y14, y15, y21, y22, y23, y24, y25 = sliding_regressor(
        P, i, q1, q2, qd1, qd2, c1, s2, c2, c12, r1, r2, rd1, rd2, rdd1, rdd2
    )
    w1 = y11 * sv1 + y21 * sv2
    w2 = y12 * sv1 + y22 * sv2
    w3 = y13 * sv1 + y23 * sv2
    w4 = y14 * sv1 + y24 * sv2
    w5 = y15 * sv1 + y25 * sv2
    nw = math.sqrt(w1 * w1 + w2 * w2 + w3 * w3 + w4 * w4 + w5 * w5)
    rho = X[0, i]
    k = rho / fmax(nw, P[21, i])
    p1, p2, p3, p4, p5 = k * w1, k * w2, k * w3, k * w4, k * w5
    b1, b2, b3, b4, b5 = P[13, i], P[14, i], P[15, i], P[16, i], P[17, i]
    n1 = y11 * b1 + y12 * b2 + y13 * b3 + y14 * b4 + y15 * b5
    n2 = y21 * b1 + y22 * b2 + y23 * b3 + y24 * b4 + y25 * b5
    n1 += P[5, i] * qd1 + P[7, i] * sgn(qd1)
    n2 += P[6, i] * qd2 + P[8, i] * sgn(qd2)
    u1 = y11 * p1 + y12 * p2 + y13 * p3 + y14 * p4 + y15 * p5 + P[11, i] * sv1
    u2 = y21 * p1 + y22 * p2 + y23 * p3 + y24 * p4 + y25 * p5 + P[12, i] * sv2
    X[0, i] += Tc * P[19, i] * (nw - P[20, i] * rho)
    return n1 + u1, n2 + u2, u1, u2, sv1, sv2, math.nan, math.nan


@register
@dataclass(frozen=True, kw_only=True)
class RobustBound(Controller):
    """Robust control with an adaptive parametric bound (module docstring).

    Parameters
    ----------
    lam : (float, float)
        Surface slope Lambda (1/s); default (4, 4).
    K : (float, float)
        Gain on s (N m s/rad); default ``K_s = (240, 190)``.
    gamma : float
        Adaptation gain of ``rho_hat`` (units of ``phi`` per unit of ``|Y^T s|`` s), >= 0
        (0: fixed bound ``rho0``).
    sigma : float
        Leakage (1/s), >= 0.
    eps : float
        Boundary layer of ``p`` (units of ``|Y^T s|``), > 0.
    rho0 : float
        Initial bound ``rho_hat(0)`` (units of ``phi``), >= 0.
    """

    name = "robust_bound"
    law = law
    state_names = ("rho_hat",)
    lam: tuple[float, float] = R.LAMBDA
    K: tuple[float, float] = R.K_S
    gamma: float = 0.5
    sigma: float = 0.05
    eps: float = 0.5
    rho0: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "lam", pair("lam", self.lam))
        object.__setattr__(self, "K", pair("K", self.K))
        for f, zero_ok in (("gamma", True), ("sigma", True), ("eps", False), ("rho0", True)):
            v = getattr(self, f)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise ParameterError(f"`{f}` must be a finite number, got {v!r}")
            if v < 0 or (v == 0 and not zero_ok):
                raise ParameterError(f"`{f}` must be {'>=' if zero_ok else '>'} 0, got {v!r}")
            object.__setattr__(self, f, float(v))

    def param_row(self) -> np.ndarray:
        return np.concatenate([
            self.nominal_row(), self.lam, self.K, self.nominal.parameters(),
            [self.nominal.g, self.gamma, self.sigma, self.eps],
        ])  # fmt: skip

    def initial_state(self, q0, qd0, ref0) -> np.ndarray:
        return np.array([self.rho0])

    def loop_rate(self) -> float | None:
        """``lambda_max(Mhat^-1 K)`` (1/s), the linear part."""
        return max_inverse_inertia(self.nominal, self.K)
