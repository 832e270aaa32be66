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

import numpy as np

from armlab.control import tuning_rule as R
from armlab.control.base import Controller, register
from armlab.control.params import param, state
from armlab.control.smc import max_inverse_inertia


@register
class NDOBComputedTorque(Controller):
    """Computed torque with Chen's nonlinear disturbance observer (module docstring)."""

    name = "ndob_ct"
    lam = param(R.LAMBDA, unit="1/s", per_joint=True, low=0.0, low_open=True,
                tune=(0.5, 50.0), scale="log", doc="slope of s")  # fmt: skip
    K_s = param(R.K_S, unit="N m s/rad", per_joint=True, low=0.0, low_open=True,
                tune=(1.0, 1e4), scale="log", doc="stiffness on s")  # fmt: skip
    c = param(R.NDOB_C, unit="N m s/rad", low=0.0, low_open=True, tune=(1.0, 1e4), scale="log",
              doc="observer gain (L = c Mhat^-1 in 1/s)")  # fmt: skip
    z = state(per_joint=True, unit="N m", doc="observer state")

    def law(c):
        """``d_hat = z + c qd``, ``zdot = c Mhat^-1 (h - tau - d_hat)`` (module docstring)."""
        gain = c.p.c
        for j in c.joints:
            ed = c.qd_ref[j] - c.qd[j]
            s = ed + c.p.lam[j] * (c.q_ref[j] - c.q[j])
            a = c.qdd_ref[j] + c.p.lam[j] * ed
        n = c.nominal.torque(a)
        h = c.nominal.torque(0.0)
        for j in c.joints:
            d = c.x.z[j] + gain * c.qd[j]
            w = c.p.K_s[j] * s[j] - d
            tau = n[j] + w
            r = h[j] - tau - d
        zd = c.nominal.solve(r)
        for j in c.joints:
            c.x.z[j] += c.dt * gain * zd[j]
            c.tau[j] = tau[j]
            c.tau_sw[j] = w[j]
            c.s[j] = s[j]
            c.d_est[j] = d[j]

    def initial_state(self, q0, qd0, ref0) -> np.ndarray:
        """``z(0) = -c qd(0)``: the estimate starts at 0."""
        return self.state_vector(z=-self.c * np.asarray(qd0, dtype=float))

    def loop_rate(self) -> float | None:
        """``max over q of lambda_max(Mhat^-1 max(K_s, c))`` (1/s): observer or feedback."""
        g = np.maximum(np.asarray(self.K_s), self.c)
        return max_inverse_inertia(self.nominal, g)
