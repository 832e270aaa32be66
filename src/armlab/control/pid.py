"""PID control with anti-windup and optional gravity compensation.

Astrom & Hagglund, *Advanced PID Control* (ISA, 2006), sec. 3.5 (integrator windup)::

    u   = Kp e + Kd edot + I + g_c Ghat(q),      tau = sat(u, tau_max)
    dI  = Ki e                                   (anti_windup = "none")
    dI  = Ki e + (tau - u) / T_t                 ("back_calculation", eq. 3.21)
    dI  = Ki e   unless tau != u and e u > 0     ("conditional" integration)

``e = q_ref - q``; the integral term ``I`` (N m) is the controller state, advanced once per
control period.  ``tau_max`` is the controller's own knowledge of the actuator limit: set it
to the run's ``torque_limit`` for anti-windup to act.

Defaults (tuning rule, :mod:`armlab.control.tuning_rule`): the PID surface
``s = edot + 2 lambda e + lambda^2 int e`` with stiffness ``K_s``, i.e. ``Kd = K_s``,
``Kp = 2 lambda K_s``, ``Ki = lambda^2 K_s``; tracking time ``T_t = sqrt(Td Ti) = 1/lambda``.
"""

from __future__ import annotations

import math

import numpy as np

from armlab.control import tuning_rule as R
from armlab.control.base import Controller, register
from armlab.control.functions import clip
from armlab.control.params import param, state
from armlab.control.smc import max_inverse_inertia

ANTI_WINDUP = ("none", "back_calculation", "conditional")

_KS = np.asarray(R.K_S)
_LAM = np.asarray(R.LAMBDA)


@register
class PID(Controller):
    """PID with anti-windup and optional gravity compensation (module docstring)."""

    name = "pid"
    Kp = param(tuple(map(float, 2 * _LAM * _KS)), unit="N m/rad", per_joint=True, low=0.0,
               tune=(1.0, 1e5), scale="log",
               doc="proportional gain; default 2 lambda K_s")  # fmt: skip
    Ki = param(tuple(map(float, _LAM**2 * _KS)), unit="N m/(rad s)", per_joint=True, low=0.0,
               tune=(1.0, 1e5), scale="log", doc="integral gain; default lambda^2 K_s")  # fmt: skip
    Kd = param(R.K_S, unit="N m s/rad", per_joint=True, low=0.0, tune=(0.1, 1e4), scale="log",
               doc="derivative gain; default K_s")  # fmt: skip
    tau_max = param(math.inf, unit="N m", per_joint=True, low=0.0, low_open=True,
                    allow_inf=True,
                    doc="the controller's own torque limit (inf: none); anti-windup also "
                        "sees the actuator's limit through the applied torque")
    T_t = param(tuple(map(float, 1.0 / _LAM)), unit="s", per_joint=True, low=0.0,
                low_open=True, tune=(1e-3, 10.0), scale="log",
                doc="back-calculation tracking time; default 1 / lambda")  # fmt: skip
    anti_windup = param("back_calculation", choices=ANTI_WINDUP,
                        doc="anti-windup scheme (module docstring)")
    gravity = param(True, doc="add the nominal gravity torque Ghat(q)")
    I = state(per_joint=True, unit="N m", doc="integral term")  # noqa: E741
    u_prev = state(per_joint=True, unit="N m", doc="unsaturated command of the last sample")

    def law(c):
        """``u = Kp e + Kd edot + I + g_c Ghat``, ``tau = sat(u, tau_max)``; the
        integrator is corrected by the saturation the actuator really applied."""
        g = c.nominal.gravity()
        bc = 1.0 if c.p.anti_windup == "back_calculation" else 0.0
        cond = 1.0 if c.p.anti_windup == "conditional" else 0.0
        for j in c.joints:
            e = c.q_ref[j] - c.q[j]
            u = (c.p.Kp[j] * e + c.p.Kd[j] * (c.qd_ref[j] - c.qd[j]) + c.x.I[j]
                 + c.p.gravity * g[j])  # fmt: skip
            tau = clip(u, -c.p.tau_max[j], c.p.tau_max[j])
            # the saturation of this command by the controller's own limit, and that of
            # the last command by the actuator (applied minus commanded; 0 without a limit)
            sat_now = tau - u
            sat_last = c.tau_applied[j] - clip(c.x.u_prev[j], -c.p.tau_max[j], c.p.tau_max[j])
            # conditional integration: freeze while saturated and integrating further into it
            saturated = tau != u or sat_last != 0.0
            f = 1.0 - cond * (1.0 if (saturated and e * u > 0.0) else 0.0)
            c.x.I[j] += c.dt * (f * c.p.Ki[j] * e + bc * (sat_now + sat_last) / c.p.T_t[j])
            c.x.u_prev[j] = u
            c.tau[j] = tau
            c.tau_sw[j] = tau - c.p.gravity * g[j]

    def loop_rate(self) -> float | None:
        """``lambda_max(Mhat^-1 Kd)``: the sampled velocity loop's rate (1/s)."""
        return max_inverse_inertia(self.nominal, self.Kd)
