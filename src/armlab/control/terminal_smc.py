"""Nonsingular terminal sliding mode control: finite-time convergence on the surface.

Feng, Yu & Man, "Non-singular terminal sliding mode control of rigid manipulators",
Automatica 38(12) (2002), eqs. 6, 9-10 (their ``e = q - q_d``; here ``e = q_ref - q``,
which only flips the sign of ``s``)::

    s   = e + sig(edot)^gamma / beta,        sig(x)^g = |x|^g sign(x),  gamma = p/q in (1, 2)
    tau = Mhat(q) (qdd_ref + (beta / gamma) sig(edot)^(2 - gamma)) + Chat(q, qd) qd + Ghat(q)
          + K sat(s / phi)

``p``, ``q`` odd.  No negative power of ``edot`` appears (nonsingular, unlike the terminal
surface ``edot + beta e^(q/p)``).  On ``s = 0``, ``edot = -sig(beta e)^(1/gamma)``: ``e``
reaches 0 in the finite time ``|e0|^(1 - 1/gamma) / ((1 - 1/gamma) beta^(1/gamma))``,
where the linear surface only decays as ``exp(-lambda t)``.  The power ``2 - gamma < 1``
has an infinite slope at ``edot = 0``, which makes a sampled loop chatter; below
``|edot| = delta`` it is replaced by its chord (``sig_lin``).  ``s`` is in rad, so the
boundary layer ``phi`` (rad) is the thesis's 0.1 rad/s divided by lambda.
Defaults (tuning rule): ``gamma = 5/3``, ``beta = lambda^gamma = 10.08`` (the surface's rate
equals lambda at ``|e| = 1`` rad and is faster below), ``K`` of thesis table 6.2,
``phi = 0.1 / 4 = 0.025`` rad.
"""

from __future__ import annotations

import numpy as np

from armlab.control import tuning_rule as R
from armlab.control.base import Controller, register
from armlab.control.functions import sat, sig, sig_lin
from armlab.control.params import param
from armlab.control.smc import max_inverse_inertia
from armlab.errors import ParameterError


@register
class TerminalSMC(Controller):
    """Nonsingular terminal SMC (module docstring)."""

    name = "terminal_smc"
    beta = param((R.LAMBDA[0] ** (5 / 3), R.LAMBDA[1] ** (5 / 3)), unit="(rad/s)^gamma / rad",
                 per_joint=True, low=0.0, low_open=True, tune=(0.5, 200.0), scale="log",
                 doc="surface gain; default 4^(5/3) = 10.08")  # fmt: skip
    p = param(5, integer=True, low=1, doc="odd integer, 1 < p/q < 2")
    q = param(3, integer=True, low=1, doc="odd integer, 1 < p/q < 2")
    K = param(R.K_SWITCH, unit="N m", per_joint=True, low=0.0, low_open=True,
              tune=(1.0, 200.0), scale="log", doc="switching gain")  # fmt: skip
    phi = param((R.PHI[0] / R.LAMBDA[0], R.PHI[1] / R.LAMBDA[1]), unit="rad", per_joint=True,
                low=0.0, low_open=True, tune=(1e-3, 0.5), scale="log",
                doc="boundary-layer width of s")  # fmt: skip
    delta = param(1e-3, unit="rad/s", low=0.0, low_open=True, tune=(1e-5, 0.1), scale="log",
                  doc="rate band inside which sig(edot)^(2-gamma) is its chord")

    def validate(self) -> None:
        for f in ("p", "q"):
            if getattr(self, f) % 2 == 0:
                raise ParameterError(f"`{f}` must be an odd positive integer, got "
                                     f"{getattr(self, f)!r}")  # fmt: skip
        if not 1 < self.p / self.q < 2:
            raise ParameterError(f"`p/q` must lie in (1, 2), got {self.p}/{self.q}")

    def law(c):
        """``s = e + sig(edot)^gamma / beta``,
        ``tau = Mhat (qdd_ref + (beta/gamma) sig(edot)^(2-gamma)) + Chat qd + Ghat + K sat``."""
        g = c.p.p / c.p.q
        for j in c.joints:
            ed = c.qd_ref[j] - c.qd[j]
            s = (c.q_ref[j] - c.q[j]) + sig(ed, g) / c.p.beta[j]
            a = c.qdd_ref[j] + c.p.beta[j] / g * sig_lin(ed, 2.0 - g, c.p.delta)
        n = c.nominal.torque(a)
        for j in c.joints:
            w = c.p.K[j] * sat(s[j] / c.p.phi[j])
            c.tau[j] = n[j] + w
            c.tau_sw[j] = w
            c.s[j] = s[j]

    @property
    def gamma(self) -> float:
        """``p / q``."""
        return self.p / self.q

    def boundary(self) -> np.ndarray:
        return np.asarray(self.phi)

    def finite_time(self, e0: float, joint: int = 0) -> float:
        """Time (s) to reach ``e = 0`` from ``e0`` (rad) on ``s = 0``."""
        k = 1.0 - 1.0 / self.gamma
        return abs(e0) ** k / (k * self.beta[joint] ** (1.0 / self.gamma))

    def loop_rate(self) -> float | None:
        """Rate of the velocity loop inside the layer for ``|edot| <= 1`` rad/s:
        ``lambda_max(Mhat^-1 K gamma / (phi beta))``."""
        gain = np.asarray(self.K) * self.gamma / (np.asarray(self.phi) * np.asarray(self.beta))
        return max_inverse_inertia(self.nominal, gain)
