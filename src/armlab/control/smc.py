"""Sliding mode control with a nominal computed-torque part (the thesis controller).

Thesis ch. 4 (eqs. 4.25-4.40, sign convention of docs/model.md section 2 / errata 3-5)::

    e = q_ref - q,   s = edot + lambda e
    tau = Mhat(q) (qdd_ref + lambda edot) + Chat(q, qd) qd + Ghat(q) + K switch(s / phi)

with ``switch`` = ``sign`` (ideal SMC), ``sat`` (boundary layer of width ``phi``) or
``tanh``.  Defaults are table 6.2 of the thesis (K = 24, 19; lambda = 4; phi = 0.1).
"""

from __future__ import annotations

import math

import numpy as np

from armlab.control.base import Controller, register
from armlab.control.functions import sat, sign
from armlab.control.params import param

SWITCHES = ("sign", "sat", "tanh")


def max_inverse_inertia(arm, gains=(1.0, 1.0)) -> float:
    """``max over q2 of the spectral radius of Mhat(q)^-1 diag(gains)`` (1/(kg m^2)).

    M depends only on q2, so a grid over one turn suffices.
    """
    q2 = np.linspace(-np.pi, np.pi, 721)
    q = np.stack([np.zeros_like(q2), q2], axis=-1)
    minv = np.linalg.inv(arm.mass_matrix(q)) * np.asarray(gains)[None, None, :]
    return float(np.abs(np.linalg.eigvals(minv)).max())


@register
class SlidingModeController(Controller):
    """The thesis SMC (thesis ch. 4, eqs. 4.25-4.40; docs/model.md)."""

    name = "smc"
    K = param((24.0, 19.0), unit="N m", per_joint=True, low=0.0, low_open=True,
              tune=(1.0, 200.0), scale="log",
              doc="switching gain; table 6.2: (24, 19), slow tests (17, 15)")  # fmt: skip
    lam = param(4.0, unit="1/s", per_joint=True, low=0.0, low_open=True, tune=(0.5, 50.0),
                scale="log", doc="sliding-surface slope lambda")  # fmt: skip
    phi = param(0.1, unit="rad/s", per_joint=True, low=0.0, low_open=True,
                tune=(0.005, 2.0), scale="log",
                doc="boundary-layer width (sat and tanh)")  # fmt: skip
    switch = param("sat", choices=SWITCHES, static=True,
                   doc="switching function: sign (ideal SMC), sat (boundary layer), tanh")

    def law(c):
        """``tau = Mhat (qdd_ref + lambda edot) + Chat qd + Ghat + K switch(s / phi)``."""
        for j in c.joints:
            e = c.q_ref[j] - c.q[j]
            ed = c.qd_ref[j] - c.qd[j]
            a = c.qdd_ref[j] + c.p.lam[j] * ed
            s = ed + c.p.lam[j] * e
        tau_n = c.nominal.torque(a)
        for j in c.joints:
            x = s[j] / c.p.phi[j]
            if c.p.switch == "sign":
                w = c.p.K[j] * sign(x)
            elif c.p.switch == "sat":
                w = c.p.K[j] * sat(x)
            else:
                w = c.p.K[j] * math.tanh(x)
            c.tau[j] = tau_n[j] + w
            c.tau_sw[j] = w
            c.s[j] = s[j]

    def boundary(self) -> np.ndarray:
        """Boundary-layer width per joint (rad/s); with ``sign`` the metric still uses it."""
        return np.asarray(self.phi)

    def loop_rate(self) -> float | None:
        """``lambda_max(Mhat^-1 K / phi)``: the switching term's linear gain inside the layer."""
        if self.switch == "sign":
            return None
        return max_inverse_inertia(self.nominal, np.asarray(self.K) / np.asarray(self.phi))
