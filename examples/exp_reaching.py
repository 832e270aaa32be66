"""Sliding mode control with an exponential reaching law.

Fallaha, Saad, Kanaan & Al-Haddad, "Sliding-mode robot control with exponential
reaching law", IEEE Trans. Industrial Electronics 58(2), 2011; the reaching law
``sdot = -k s - eta sat(s / phi)`` is Gao & Hung (1993)'s exponential law with a
boundary layer.  With ``s = edot + lambda e`` and ``e = q_ref - q``, asking for that
``sdot`` gives the acceleration ``qdd_ref + lambda edot + k s + eta sat(s / phi)``,
which the controller's model of the arm turns into a torque.
"""

from armlab.control import Controller, param, register
from armlab.control.functions import sat


@register
class ExponentialReaching(Controller):
    """SMC whose reaching phase is exponential (Fallaha et al. 2011)."""

    name = "exp_reaching"
    lam = param(4.0, unit="1/s", per_joint=True, low=0.0, low_open=True,
                tune=(0.5, 50.0), scale="log", doc="slope of the surface s")
    k = param(5.0, unit="1/s", per_joint=True, low=0.0, tune=(0.0, 100.0),
              doc="exponential reaching rate")
    eta = param((100.0, 250.0), unit="rad/s^2", per_joint=True, low=0.0, low_open=True,
                tune=(1.0, 1000.0), scale="log",
                doc="constant reaching rate (above |Mhat^-1 d| for sliding)")
    phi = param(0.1, unit="rad/s", per_joint=True, low=0.0, low_open=True,
                tune=(0.005, 1.0), scale="log", doc="boundary-layer width")

    def law(c):
        for j in c.joints:
            e = c.q_ref[j] - c.q[j]
            ed = c.qd_ref[j] - c.qd[j]
            s = ed + c.p.lam[j] * e
            a_eq = c.qdd_ref[j] + c.p.lam[j] * ed   # keeps s constant
            a = a_eq + c.p.k[j] * s + c.p.eta[j] * sat(s / c.p.phi[j])
        tau = c.nominal.torque(a)        # Mhat a + Chat qd + Ghat + Fhat
        tau_eq = c.nominal.torque(a_eq)
        for j in c.joints:
            c.tau[j] = tau[j]
            c.tau_sw[j] = tau[j] - tau_eq[j]
            c.s[j] = s[j]

    def boundary(self):
        return self.phi
