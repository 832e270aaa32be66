"""Super-twisting (second-order) sliding mode control: a continuous torque.

Levant, "Sliding order and sliding accuracy in sliding mode control", Int. J. Control 58(6)
(1993); gains as in Levant, "Robust exact differentiation via sliding mode technique",
Automatica 34(3) (1998) (``k1 = 1.5 sqrt(L)``, ``k2 = 1.1 L``); linear term as in Moreno &
Osorio, "A Lyapunov approach to second-order sliding mode controllers and observers",
IEEE CDC (2008).  With ``e = q_ref - q``, ``s = edot + lambda e``::

    tau = Mhat(q) (qdd_ref + lambda edot) + Chat(q, qd) qd + Ghat(q)
          + K_s s + k1 |s|^(1/2) sign(s) + v,        vdot = k2 sign(s)

The discontinuity is only in ``vdot``: the torque is continuous, and ``s`` and ``sdot``
both go to zero (second-order sliding).  ``v`` converges to minus the lumped disturbance,
so the law reports ``-v`` as its estimate (N m).  Gains in torque units
(:func:`armlab.control.tuning_rule.super_twisting_gains`): ``L = 40`` N m/s, ``J`` the
effective joint inertia, ``k1 = 1.5 sqrt(L J)``, ``k2 = 1.1 L``; ``K_s = K/phi`` (rule).
"""

from __future__ import annotations

from armlab.control import tuning_rule as R
from armlab.control.base import Controller, register
from armlab.control.functions import sig, sign
from armlab.control.params import param, state
from armlab.control.smc import max_inverse_inertia


@register
class SuperTwisting(Controller):
    """Super-twisting SMC with a linear term (module docstring)."""

    name = "super_twisting"
    lam = param(R.LAMBDA, unit="1/s", per_joint=True, low=0.0, low_open=True,
                tune=(0.5, 50.0), scale="log", doc="surface slope")  # fmt: skip
    K_s = param(R.K_S, unit="N m s/rad", per_joint=True, low=0.0, tune=(0.0, 1e3),
                doc="linear gain on s; 0 gives Levant's pure algorithm")  # fmt: skip
    k1 = param(R.ST_K1, unit="N m (rad/s)^-1/2", per_joint=True, low=0.0, tune=(0.1, 100.0),
               scale="log", doc="gain of |s|^(1/2) sign(s); default 1.5 sqrt(L J)")  # fmt: skip
    k2 = param(R.ST_K2, unit="N m/s", per_joint=True, low=0.0, tune=(1.0, 1e3),
               scale="log", doc="gain of the integral of sign(s); default 1.1 L")  # fmt: skip
    v = state(per_joint=True, unit="N m", doc="integral term k2 int sign(s)")

    def law(c):
        """``tau = tau_nom + K_s s + k1 sig(s)^(1/2) + v``, ``vdot = k2 sign(s)``."""
        for j in c.joints:
            ed = c.qd_ref[j] - c.qd[j]
            s = ed + c.p.lam[j] * (c.q_ref[j] - c.q[j])
            a = c.qdd_ref[j] + c.p.lam[j] * ed
        n = c.nominal.torque(a)
        for j in c.joints:
            v = c.x.v[j]
            w = c.p.K_s[j] * s[j] + c.p.k1[j] * sig(s[j], 0.5) + v
            c.x.v[j] += c.dt * c.p.k2[j] * sign(s[j])
            c.tau[j] = n[j] + w
            c.tau_sw[j] = w
            c.s[j] = s[j]
            c.d_est[j] = -v

    def loop_rate(self) -> float | None:
        """``lambda_max(Mhat^-1 K_s)`` (the linear part; the rest is O(sqrt|s|))."""
        return max_inverse_inertia(self.nominal, self.K_s) if max(self.K_s) > 0 else None
