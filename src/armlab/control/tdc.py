"""Time delay control: the unknown dynamics estimated from the previous sample.

Youcef-Toumi & Ito, "A time delay controller for systems with unknown dynamics", ASME J.
Dyn. Sys. Meas. Control 112(1) (1990), eqs. 5-12; Hsia & Gao, "Robot manipulator control
using decentralized linear time-invariant time-delayed joint controllers", IEEE ICRA (1990).
Write the arm as ``Mbar qdd + H = tau`` with a constant ``Mbar`` and
``H = (M - Mbar) qdd + C qd + G + F - d``; then, with ``e = q_ref - q``,
``s = edot + lambda e``::

    qdd[k-1] ~ (qd[k] - qd[k-1]) / T                     (backward difference)
    H_hat[k] = tau[k-1] - Mbar qdd[k-1]
    tau[k]   = Mbar (qdd_ref + lambda edot + kappa s) + H_hat[k]

so ``edd + (lambda + kappa) edot + lambda kappa e ~ 0`` without a model of ``C``, ``G``,
``F``.  The estimate converges while the eigenvalues of ``I - M^-1 Mbar`` lie in the unit
disc; the default ``Mbar = m I`` with ``m = 1 / max_q lambda_max(Mhat^-1)`` keeps them in
[0, 1) for every ``q`` when ``Mhat = M``.  The nominal arm is used **only** to report the
lumped disturbance: ``est = Mhat qdd[k-1] + Chat qd + Ghat - tau[k-1]`` (N m).
Defaults (tuning rule): ``lambda = (4, 4)``, ``kappa = K_s / diag Mhat(0) = (103, 594)`` 1/s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from armlab.control import tuning_rule as R
from armlab.control._nominal import nominal_torque
from armlab.control.base import Controller, pair, register
from armlab.numerics import inline_jit


@inline_jit
def law(P, X, i, t, Tc, q1, q2, qd1, qd2, s1, c1, s2, c2, s12, c12,
        r1, r2, rd1, rd2, rdd1, rdd2):  # fmt: skip
    """TDC; ``P``: nominal (0-8, reporting only), lambda (9, 10), kappa (11, 12),
    Mbar (13, 14).  ``X``: qd[k-1] (0, 1), tau[k-1] (2, 3), primed (4)."""
    l1 = P[9, i]
    l2 = P[10, i]
    ed1 = rd1 - qd1
    ed2 = rd2 - qd2
    sv1 = ed1 + l1 * (r1 - q1)
    sv2 = ed2 + l2 * (r2 - q2)
    primed = X[4, i]
    a1 = primed * (qd1 - X[0, i]) / Tc
    a2 = primed * (qd2 - X[1, i]) / Tc
    H1 = X[2, i] - P[13, i] * a1
    H2 = X[3, i] - P[14, i] * a2
    f1 = P[13, i] * (l1 * ed1 + P[11, i] * sv1)
    f2 = P[14, i] * (l2 * ed2 + P[12, i] * sv2)
    t1 = P[13, i] * rdd1 + f1 + H1
    t2 = P[14, i] * rdd2 + f2 + H2
    m1, m2 = nominal_torque(P, i, c1, s2, c2, c12, qd1, qd2, qd1, qd2, a1, a2)
    est1 = primed * (m1 - X[2, i])
    est2 = primed * (m2 - X[3, i])
    X[0, i] = qd1
    X[1, i] = qd2
    X[2, i] = t1
    X[3, i] = t2
    X[4, i] = 1.0
    return t1, t2, f1, f2, sv1, sv2, est1, est2


@register
@dataclass(frozen=True, kw_only=True)
class TimeDelayControl(Controller):
    """Time delay control (module docstring).

    Parameters
    ----------
    lam : (float, float)
        Slope of ``s`` (1/s); default (4, 4).
    kappa : (float, float)
        Rate of ``s`` (1/s); default ``K_s / diag Mhat(0) = (103.4, 593.8)``.
    Mbar : (float, float)
        Diagonal of the constant inertia (kg m^2); default ``(0.0878, 0.0878)``.
    """

    name = "tdc"
    law = law
    state_names = ("qd_prev1", "qd_prev2", "tau_prev1", "tau_prev2", "primed")
    lam: tuple[float, float] = R.LAMBDA
    kappa: tuple[float, float] = R.KAPPA
    Mbar: tuple[float, float] = (R.TDC_MBAR, R.TDC_MBAR)

    def __post_init__(self) -> None:
        for f in ("lam", "kappa", "Mbar"):
            object.__setattr__(self, f, pair(f, getattr(self, f)))

    def param_row(self) -> np.ndarray:
        return np.concatenate([self.nominal_row(), self.lam, self.kappa, self.Mbar])

    def initial_state(self, q0, qd0, ref0) -> np.ndarray:
        """Last rate = ``qd0``, no torque yet, not primed."""
        return np.array([qd0[0], qd0[1], 0.0, 0.0, 0.0])

    def loop_rate(self) -> float | None:
        """``max(lambda + kappa)`` (1/s): the fastest pole of the target error dynamics."""
        return float(max(np.asarray(self.lam) + np.asarray(self.kappa)))
