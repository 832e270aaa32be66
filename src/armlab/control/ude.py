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

import numpy as np

from armlab.control import tuning_rule as R
from armlab.control.base import Controller, register
from armlab.control.params import param, state
from armlab.control.smc import max_inverse_inertia


@register
class UDE(Controller):
    """Inverse dynamics with an uncertainty and disturbance estimator (module docstring)."""

    name = "ude"
    lam = param(R.LAMBDA, unit="1/s", per_joint=True, low=0.0, low_open=True,
                tune=(0.5, 50.0), scale="log", doc="slope of s")  # fmt: skip
    K_s = param(R.K_S, unit="N m s/rad", per_joint=True, low=0.0, low_open=True,
                tune=(1.0, 1e4), scale="log", doc="stiffness on s")  # fmt: skip
    T = param(1.0 / R.OMEGA_E, unit="s", low=0.0, low_open=True, tune=(1e-4, 0.5), scale="log",
              doc="time constant of the estimator's filter 1 / (1 + T p)")  # fmt: skip
    w = state(per_joint=True, unit="rad/s", doc="qd(0) + integral of the model acceleration")

    def law(c):
        """``tau = tau_nom + K_s s - d_hat``, ``d_hat = Mhat (qd - w) / T`` (module docstring)."""
        for j in c.joints:
            ed = c.qd_ref[j] - c.qd[j]
            s = ed + c.p.lam[j] * (c.q_ref[j] - c.q[j])
            b = c.qdd_ref[j] + c.p.lam[j] * ed
            f = c.p.K_s[j] * s
            dl = (c.qd[j] - c.x.w[j]) / c.p.T
        n = c.nominal.torque(b)
        d = c.nominal.mass_times(dl)
        k = c.nominal.solve(f)
        for j in c.joints:
            c.x.w[j] += c.dt * (b[j] + k[j])
            c.tau[j] = n[j] + f[j] - d[j]
            c.tau_sw[j] = f[j] - d[j]
            c.s[j] = s[j]
            c.d_est[j] = d[j]

    def initial_state(self, q0, qd0, ref0) -> np.ndarray:
        """``w(0) = qd(0)``: the estimate starts at 0."""
        return self.state_vector(w=qd0)

    def loop_rate(self) -> float | None:
        """``max(lambda_max(Mhat^-1 K_s), 1/T)`` (1/s)."""
        return max(max_inverse_inertia(self.nominal, self.K_s), 1.0 / self.T)
