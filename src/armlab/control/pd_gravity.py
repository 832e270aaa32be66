"""PD control with gravity compensation.

Takegaki & Arimoto, "A new feedback method for dynamic control of manipulators",
J. Dyn. Sys. Meas. Control 103 (1981)::

    tau = Kp e + Kd edot + Ghat(q)

Globally asymptotically stable for set-points with an exact gravity model; it tracks
moving references only approximately.  Defaults give about 10 rad/s on joint 1 of the
thesis arm: Kp = (200, 60) N m/rad, Kd = (40, 12) N m s/rad.
"""

from __future__ import annotations

from armlab.control.base import Controller, register
from armlab.control.params import param
from armlab.control.smc import max_inverse_inertia


@register
class PDGravity(Controller):
    """PD with gravity compensation (Takegaki & Arimoto 1981)."""

    name = "pd_gravity"
    Kp = param((200.0, 60.0), unit="N m/rad", per_joint=True, low=0.0, low_open=True,
               tune=(1.0, 1e4), scale="log", doc="proportional gain")  # fmt: skip
    Kd = param((40.0, 12.0), unit="N m s/rad", per_joint=True, low=0.0, low_open=True,
               tune=(0.1, 1e3), scale="log", doc="derivative gain")  # fmt: skip

    def law(c):
        """``tau = Kp e + Kd edot + Ghat(q)``."""
        g = c.nominal.gravity()
        for j in c.joints:
            f = c.p.Kp[j] * (c.q_ref[j] - c.q[j]) + c.p.Kd[j] * (c.qd_ref[j] - c.qd[j])
            c.tau[j] = g[j] + f
            c.tau_sw[j] = f

    def loop_rate(self) -> float | None:
        """``lambda_max(Mhat^-1 Kd)``: the sampled velocity loop's rate (1/s)."""
        return max_inverse_inertia(self.nominal, self.Kd)
