"""Integral sliding mode control: no reaching phase, robust from t = 0.

Utkin & Shi, "Integral sliding mode in systems operating under uncertainty conditions",
Proc. 35th IEEE CDC (1996); Cao & Xu, "Nonlinear integral-type sliding surface for both
matched and unmatched uncertain systems", IEEE TAC 49(8) (2004).  With ``e = q_ref - q`` and
``s = edot + lambda e``, the nominal control ``tau_0`` gives ``Mhat sdot = -K_s s``; the
integral sliding variable removes exactly that nominal motion::

    tau_0 = Mhat(q) (qdd_ref + lambda edot) + Chat(q, qd) qd + Ghat(q) + K_s s
    sigma = s - s(0) + z,     zdot = Mhat(q)^-1 K_s s,    z(0) = 0
    tau   = tau_0 + K sat(sigma / phi)

so ``sigma(0) = 0`` whatever the initial error, and ``sigma`` stays in the layer from the
start (``|sigma| <~ phi |d| / K``): the disturbance is rejected from t = 0 while ``s`` decays
along the nominal dynamics.  The law returns ``sigma`` as its sliding variable.
Defaults: the tuning rule (``lambda``, ``K``, ``phi`` of thesis table 6.2, ``K_s = K/phi``).
"""

from __future__ import annotations

import numpy as np

from armlab.control import tuning_rule as R
from armlab.control.base import Controller, register
from armlab.control.functions import sat
from armlab.control.params import param, state
from armlab.control.smc import max_inverse_inertia


@register
class IntegralSMC(Controller):
    """Integral sliding mode control (module docstring)."""

    name = "integral_smc"
    lam = param(R.LAMBDA, unit="1/s", per_joint=True, low=0.0, low_open=True,
                tune=(0.5, 50.0), scale="log", doc="surface slope lambda")  # fmt: skip
    K_s = param(R.K_S, unit="N m s/rad", per_joint=True, low=0.0, low_open=True,
                tune=(1.0, 1e4), scale="log", doc="nominal stiffness on s")  # fmt: skip
    K = param(R.K_SWITCH, unit="N m", per_joint=True, low=0.0, low_open=True,
              tune=(0.1, 200.0), scale="log", doc="switching gain")  # fmt: skip
    phi = param(R.PHI, unit="rad/s", per_joint=True, low=0.0, low_open=True,
                tune=(0.005, 2.0), scale="log", doc="boundary-layer width of sigma")  # fmt: skip
    s0 = state(per_joint=True, unit="rad/s", doc="s at t = 0")
    z = state(per_joint=True, unit="rad/s", doc="integral of the nominal closed loop")

    def law(c):
        """``tau = tau_nom + K_s s + K sat(sigma / phi)``, ``sigma = s - s(0) + z``."""
        for j in c.joints:
            ed = c.qd_ref[j] - c.qd[j]
            s = ed + c.p.lam[j] * (c.q_ref[j] - c.q[j])
            a = c.qdd_ref[j] + c.p.lam[j] * ed
        n = c.nominal.torque(a)
        for j in c.joints:
            f = c.p.K_s[j] * s[j]
            sg = s[j] - c.x.s0[j] + c.x.z[j]
            w = c.p.K[j] * sat(sg / c.p.phi[j])
        zd = c.nominal.solve(f)
        for j in c.joints:
            c.x.z[j] += c.dt * zd[j]
            c.tau[j] = n[j] + f[j] + w[j]
            c.tau_sw[j] = f[j] + w[j]
            c.s[j] = sg[j]

    def initial_state(self, q0, qd0, ref0) -> np.ndarray:
        """``s(0)`` from the measurement at t = 0, and ``z = 0``."""
        s0 = np.asarray(ref0[2:4]) - qd0 + np.asarray(self.lam) * (np.asarray(ref0[0:2]) - q0)
        return self.state_vector(s0=s0)

    def boundary(self) -> np.ndarray:
        return np.asarray(self.phi)

    def loop_rate(self) -> float | None:
        """``lambda_max(Mhat^-1 (K_s + K/phi))``: stiffness of the nominal plus layer terms."""
        return max_inverse_inertia(
            self.nominal, np.asarray(self.K_s) + np.asarray(self.K) / np.asarray(self.phi)
        )
