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

import numpy as np

from armlab.control import tuning_rule as R
from armlab.control.base import Controller, register
from armlab.control.params import param, state


@register
class TimeDelayControl(Controller):
    """Time delay control (module docstring)."""

    name = "tdc"
    lam = param(R.LAMBDA, unit="1/s", per_joint=True, low=0.0, low_open=True,
                tune=(0.5, 50.0), scale="log", doc="slope of s")  # fmt: skip
    kappa = param(R.KAPPA, unit="1/s", per_joint=True, low=0.0, low_open=True,
                  tune=(1.0, 2e3), scale="log", doc="rate of s")  # fmt: skip
    Mbar = param((R.TDC_MBAR, R.TDC_MBAR), unit="kg m^2", per_joint=True, low=0.0,
                 low_open=True, tune=(0.005, 1.0), scale="log",
                 doc="diagonal of the constant inertia")  # fmt: skip
    qd_prev = state(per_joint=True, unit="rad/s", doc="rate at the previous sample")
    primed = state(doc="1 once a previous sample exists")

    def law(c):
        """``tau[k] = Mbar (qdd_ref + lambda edot + kappa s) + tau_applied[k-1] - Mbar qdd[k-1]``.

        The estimate uses the torque the actuator applied (after the torque limit), not the
        one commanded, so that saturation is not taken for a disturbance.
        """
        primed = c.x.primed
        for j in c.joints:
            ed = c.qd_ref[j] - c.qd[j]
            s = ed + c.p.lam[j] * (c.q_ref[j] - c.q[j])
            a = primed * (c.qd[j] - c.x.qd_prev[j]) / c.dt
            h = c.tau_applied[j] - c.p.Mbar[j] * a
            f = c.p.Mbar[j] * (c.p.lam[j] * ed + c.p.kappa[j] * s)
            tau = c.p.Mbar[j] * c.qdd_ref[j] + f + h
        m = c.nominal.torque(a)
        for j in c.joints:
            c.d_est[j] = primed * (m[j] - c.tau_applied[j])
            c.x.qd_prev[j] = c.qd[j]
            c.tau[j] = tau[j]
            c.tau_sw[j] = f[j]
            c.s[j] = s[j]
        c.x.primed = 1.0

    def initial_state(self, q0, qd0, ref0) -> np.ndarray:
        """Last rate = ``qd0``, not primed."""
        return self.state_vector(qd_prev=qd0)

    def loop_rate(self) -> float | None:
        """``max(lambda + kappa)`` (1/s): the fastest pole of the target error dynamics."""
        return float(max(np.asarray(self.lam) + np.asarray(self.kappa)))
