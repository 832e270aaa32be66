"""Uncertainty and disturbance estimator (UDE) with a nominal inverse-dynamics law.

Zhong & Rees, "Control of uncertain LTI systems based on an uncertainty and disturbance
estimator", ASME J. Dyn. Sys. Meas. Control 126(4) (2004), eqs. 6-14, applied to the arm
as in Kolhe, Shaheed, Chandar & Talole, "Robust control of robot manipulators based on
uncertainty and disturbance estimation", Int. J. Robust Nonlinear Control 23(1) (2013).
Write ``qdd = Mhat^-1 (tau - Nhat) + delta`` (``Nhat = Chat qd + Ghat + Fhat``, ``delta``
the lumped uncertainty in rad/s^2) and ask for ``qdd = u_m``::

    u_m   = qdd_ref + lambda edot + Mhat^-1 K_s s            (e = q_ref - q, s = edot + lambda e)
    tau   = Mhat (u_m - delta_hat) + Nhat
    delta_hat = G_f * delta,   G_f = 1 / (1 + T p)

Because ``G_f / (1 - G_f) = 1 / (T p)``, the estimate needs neither ``qdd`` nor a filter:
``delta_hat = (qd - qd(0) - int_0^t u_m) / T`` (Zhong & Rees eq. 14).  The law reports the
disturbance torque ``d_hat = Mhat delta_hat`` (N m).  The sampled estimate obeys
``delta_hat[k+1] = delta_hat[k] + (T_c / T) (delta[k] - delta_hat[k])``: first order, rate
``1/T``.  Defaults (tuning rule): ``lambda``, ``K_s`` and ``T = 1 / omega_e = 0.01`` s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from armlab.control import tuning_rule as R
from armlab.control._nominal import nominal_mass, nominal_torque
from armlab.control._regressor import solve_mass
from armlab.control.base import Controller, pair, register, scalar
from armlab.control.smc import max_inverse_inertia
from armlab.numerics import inline_jit


@inline_jit
def law(P, X, i, t, Tc, q1, q2, qd1, qd2, s1, c1, s2, c2, s12, c12,
        r1, r2, rd1, rd2, rdd1, rdd2):  # fmt: skip
    """UDE; ``P``: nominal (0-8), lambda (9, 10), K_s (11, 12), T (13).
    ``X``: w = qd(0) + int u_m (0, 1) in rad/s."""
    ed1 = rd1 - qd1
    ed2 = rd2 - qd2
    sv1 = ed1 + P[9, i] * (r1 - q1)
    sv2 = ed2 + P[10, i] * (r2 - q2)
    b1 = rdd1 + P[9, i] * ed1
    b2 = rdd2 + P[10, i] * ed2
    f1 = P[11, i] * sv1
    f2 = P[12, i] * sv2
    n1, n2 = nominal_torque(P, i, c1, s2, c2, c12, qd1, qd2, qd1, qd2, b1, b2)
    dl1 = (qd1 - X[0, i]) / P[13, i]
    dl2 = (qd2 - X[1, i]) / P[13, i]
    m11, m12, m22 = nominal_mass(P, i, c2)
    d1 = m11 * dl1 + m12 * dl2
    d2 = m12 * dl1 + m22 * dl2
    k1, k2 = solve_mass(P, i, c2, f1, f2)
    X[0, i] += Tc * (b1 + k1)
    X[1, i] += Tc * (b2 + k2)
    return n1 + f1 - d1, n2 + f2 - d2, f1 - d1, f2 - d2, sv1, sv2, d1, d2


@register
@dataclass(frozen=True, kw_only=True)
class UDE(Controller):
    """Inverse dynamics with an uncertainty and disturbance estimator (module docstring).

    Parameters
    ----------
    lam : (float, float)
        Slope of ``s`` (1/s); default (4, 4).
    K_s : (float, float)
        Stiffness on ``s`` (N m s/rad); default (240, 190).
    T : float
        Time constant of the estimator's filter ``1 / (1 + T p)`` (s), > 0; default 0.01.
    """

    name = "ude"
    law = law
    state_names = ("w1", "w2")
    lam: tuple[float, float] = R.LAMBDA
    K_s: tuple[float, float] = R.K_S
    T: float = 1.0 / R.OMEGA_E

    def __post_init__(self) -> None:
        object.__setattr__(self, "lam", pair("lam", self.lam))
        object.__setattr__(self, "K_s", pair("K_s", self.K_s))
        object.__setattr__(self, "T", scalar("T", self.T, unit="s"))

    def param_row(self) -> np.ndarray:
        return np.concatenate([self.nominal_row(), self.lam, self.K_s, [self.T]])

    def initial_state(self, q0, qd0, ref0) -> np.ndarray:
        """``w(0) = qd(0)``: the estimate starts at 0."""
        return np.array([qd0[0], qd0[1]], dtype=float)

    def loop_rate(self) -> float | None:
        """``max(lambda_max(Mhat^-1 K_s), 1/T)`` (1/s)."""
        return max(max_inverse_inertia(self.nominal, self.K_s), 1.0 / self.T)
