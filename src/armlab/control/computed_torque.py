"""Computed torque (inverse dynamics) control with PD on the error.

Spong, Hutchinson & Vidyasagar, *Robot Modeling and Control* (2006), sec. 8.3::

    tau = Mhat(q) (qdd_ref + Kd edot + Kp e) + Chat(q, qd) qd + Ghat(q)

With an exact model the error obeys ``edd + Kd edot + Kp e = 0``.  Defaults: natural
frequency 10 rad/s, critically damped (Kp = 100 1/s^2, Kd = 20 1/s).
"""

from __future__ import annotations

from armlab.control.base import Controller, register
from armlab.control.params import param


@register
class ComputedTorque(Controller):
    """Computed torque with PD feedback on the error (Spong et al. 2006, sec. 8.3)."""

    name = "computed_torque"
    Kp = param(100.0, unit="1/s^2", per_joint=True, low=0.0, low_open=True,
               tune=(1.0, 1e4), scale="log", doc="proportional gain")  # fmt: skip
    Kd = param(20.0, unit="1/s", per_joint=True, low=0.0, low_open=True,
               tune=(0.5, 500.0), scale="log", doc="derivative gain")  # fmt: skip

    def law(c):
        """``tau = Mhat (qdd_ref + Kd edot + Kp e) + Chat qd + Ghat``."""
        for j in c.joints:
            a = c.qdd_ref[j] + c.p.Kd[j] * (c.qd_ref[j] - c.qd[j]) + c.p.Kp[j] * (
                c.q_ref[j] - c.q[j])
        tau_ff = c.nominal.torque(c.qdd_ref)
        tau = c.nominal.torque(a)
        for j in c.joints:
            c.tau[j] = tau[j]
            c.tau_sw[j] = tau[j] - tau_ff[j]

    def loop_rate(self) -> float | None:
        """The derivative gain: the sampled loop ``edot[k+1] ~ (1 - T Kd) edot[k]``."""
        return float(max(self.Kd))
