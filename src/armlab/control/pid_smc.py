"""Sliding mode control on a PID sliding surface.

Eker, "Sliding mode control with PID sliding surface and experimental application to an
electromechanical plant", ISA Transactions 45(1) (2006), eqs. 5-9, with the thesis's
nominal computed-torque part (docs/model.md section 2)::

    s   = edot + 2 lambda e + lambda^2 int_0^t e          (e = q_ref - q)
    tau = Mhat(q) (qdd_ref + 2 lambda edot + lambda^2 e) + Chat(q, qd) qd + Ghat(q)
          + K sat(s / phi)

On ``s = const`` the error obeys ``edd + 2 lambda edot + lambda^2 e = 0`` (double pole at
``-lambda``), so a constant disturbance, which the boundary layer turns into a constant
offset of ``s``, leaves **no steady-state error** (the linear surface keeps
``e = phi d / (K lambda)``).  Defaults: the tuning rule (thesis ``lambda``, ``K``, ``phi``).
"""

from __future__ import annotations

import numpy as np

from armlab.control import tuning_rule as R
from armlab.control.base import Controller, register
from armlab.control.functions import sat
from armlab.control.params import param, state
from armlab.control.smc import max_inverse_inertia


@register
class PIDSlidingMode(Controller):
    """SMC with the PID sliding surface (module docstring)."""

    name = "pid_smc"
    lam = param(R.LAMBDA, unit="1/s", per_joint=True, low=0.0, low_open=True,
                tune=(0.5, 50.0), scale="log", doc="double pole of the surface")  # fmt: skip
    K = param(R.K_SWITCH, unit="N m", per_joint=True, low=0.0, low_open=True,
              tune=(1.0, 200.0), scale="log", doc="switching gain")  # fmt: skip
    phi = param(R.PHI, unit="rad/s", per_joint=True, low=0.0, low_open=True,
                tune=(0.005, 2.0), scale="log", doc="boundary-layer width")  # fmt: skip
    int_e = state(per_joint=True, unit="rad s", doc="integral of the error")

    def law(c):
        """``s = edot + 2 lambda e + lambda^2 int e``, ``tau = tau_nom + K sat(s / phi)``."""
        for j in c.joints:
            lam = c.p.lam[j]
            e = c.q_ref[j] - c.q[j]
            ed = c.qd_ref[j] - c.qd[j]
            s = ed + 2.0 * lam * e + lam * lam * c.x.int_e[j]
            a = c.qdd_ref[j] + 2.0 * lam * ed + lam * lam * e
        n = c.nominal.torque(a)
        for j in c.joints:
            w = c.p.K[j] * sat(s[j] / c.p.phi[j])
            c.x.int_e[j] += c.dt * e[j]
            c.tau[j] = n[j] + w
            c.tau_sw[j] = w
            c.s[j] = s[j]

    def boundary(self) -> np.ndarray:
        return np.asarray(self.phi)

    def loop_rate(self) -> float | None:
        """``lambda_max(Mhat^-1 K / phi)`` as for the thesis SMC."""
        return max_inverse_inertia(self.nominal, np.asarray(self.K) / np.asarray(self.phi))
