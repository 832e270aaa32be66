"""Sliding mode control with perturbation estimation (SMCPE).

Elmali & Olgac, "Sliding mode control with perturbation estimation (SMCPE): a new
approach", Int. J. Control 56(4) (1992), eqs. 10-14; the sliding perturbation observer
(Moura & Olgac, "Robust Lyapunov control with perturbation estimation", IEE Proc. Control
Theory Appl. 145(3), 1998) refines the same estimate.  The lumped perturbation
``psi = d + (Mhat - M) qdd + (Nhat - N)`` (N m, everything the nominal model misses) is
estimated from the previous sample, with a backward difference of the measured rate::

    qdd[k-1] ~ (qd[k] - qd[k-1]) / T
    psi_raw[k] = Mhat(q[k]) qdd[k-1] + Chat(q[k], qd[k]) qd[k] + Ghat(q[k]) - tau[k-1]
    psi_hat[k] = psi_hat[k-1] + T / (T_f + T) (psi_raw[k] - psi_hat[k-1])   (T_f = 0: raw)
    tau[k] = Mhat (qdd_ref + lambda edot) + Chat qd + Ghat + K sat(s / phi) - psi_hat[k]

(``e = q_ref - q``, ``s = edot + lambda e``; ``tau[k-1]`` is the controller's own last
command, so set no tighter ``torque_limit`` than the torques it asks for.)  The switching
term only has to cover the estimation error.  The law reports ``psi_hat`` as its estimate.
Defaults: the tuning rule (thesis ``lambda``, ``K``, ``phi``) and ``T_f = 0`` (raw, as in
the paper).
"""

from __future__ import annotations

import numpy as np

from armlab.control import tuning_rule as R
from armlab.control.base import Controller, register
from armlab.control.functions import sat
from armlab.control.params import param, state
from armlab.control.smc import max_inverse_inertia


@register
class SMCPerturbationEstimation(Controller):
    """SMC with perturbation estimation (module docstring)."""

    name = "smc_pe"
    lam = param(R.LAMBDA, unit="1/s", per_joint=True, low=0.0, low_open=True,
                tune=(0.5, 50.0), scale="log", doc="surface slope")  # fmt: skip
    K = param(R.K_SWITCH, unit="N m", per_joint=True, low=0.0, low_open=True,
              tune=(0.1, 200.0), scale="log", doc="switching gain")  # fmt: skip
    phi = param(R.PHI, unit="rad/s", per_joint=True, low=0.0, low_open=True,
                tune=(0.005, 2.0), scale="log", doc="boundary-layer width")  # fmt: skip
    T_f = param(0.0, unit="s", low=0.0, tune=(0.0, 0.1),
                doc="time constant of a first-order filter on the estimate (0: raw)")  # fmt: skip
    qd_prev = state(per_joint=True, unit="rad/s", doc="rate at the previous sample")
    psi = state(per_joint=True, unit="N m", doc="estimate of the perturbation")
    primed = state(doc="1 once a previous sample exists")

    def law(c):
        """``psi[k] = Mhat qdd[k-1] + Chat qd + Ghat - tau_applied[k-1]`` (filtered),
        ``tau = tau_nom + K sat(s / phi) - psi``.

        The estimate uses the torque the actuator applied (after the torque limit).
        """
        for j in c.joints:
            ed = c.qd_ref[j] - c.qd[j]
            s = ed + c.p.lam[j] * (c.q_ref[j] - c.q[j])
            a = c.qdd_ref[j] + c.p.lam[j] * ed
            acc = (c.qd[j] - c.x.qd_prev[j]) / c.dt
        n = c.nominal.torque(a)
        h = c.nominal.torque(acc)
        primed = c.x.primed
        alpha = c.dt / (c.p.T_f + c.dt)
        for j in c.joints:
            psi = c.x.psi[j] + alpha * (primed * (h[j] - c.tau_applied[j]) - c.x.psi[j])
            w = c.p.K[j] * sat(s[j] / c.p.phi[j]) - psi
            c.tau[j] = n[j] + w
            c.tau_sw[j] = w
            c.s[j] = s[j]
            c.d_est[j] = psi
        for j in c.joints:
            c.x.qd_prev[j] = c.qd[j]
            c.x.psi[j] = psi[j]
        c.x.primed = 1.0

    def initial_state(self, q0, qd0, ref0) -> np.ndarray:
        """Last rate = ``qd0``, estimate 0, not primed (no past sample)."""
        return self.state_vector(qd_prev=qd0)

    def boundary(self) -> np.ndarray:
        return np.asarray(self.phi)

    def loop_rate(self) -> float | None:
        """``lambda_max(Mhat^-1 K / phi)`` as for the thesis SMC."""
        return max_inverse_inertia(self.nominal, np.asarray(self.K) / np.asarray(self.phi))
