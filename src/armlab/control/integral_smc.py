"""Integral sliding mode control: no reaching phase, robust from t = 0.

Utkin & Shi, "Integral sliding mode in systems operating under uncertainty conditions",
Proc. 35th IEEE CDC (1996); Cao & Xu, "Nonlinear integral-type sliding surface for both
matched and unmatched uncertain systems", IEEE TAC 49(8) (2004).  With ``e = q_ref - q`` and
``s = edot + lambda e``, the nominal control ``tau_0`` gives ``Mhat sdot = -K_s s``; the
integral sliding variable removes exactly that nominal motion::

    tau_0 = Mhat(q) (qdd_ref + lambda edot) + Chat(q, qd) qd + Ghat(q) + K_s s
    sigma = s - s(0) + z,     zdot = Mhat(q)^-1 K_s s,    z(0) = 0
    tau   = tau_0 + K sat(sigma / phi)

so ``sigma(0) = 0`` whatever the initial error, and ``sigma`` stays in the layer from the
start (``|sigma| <~ phi |d| / K``): the disturbance is rejected from t = 0 while ``s`` decays
along the nominal dynamics.  The law returns ``sigma`` as its sliding variable.
Defaults: the tuning rule (``lambda``, ``K``, ``phi`` of thesis table 6.2, ``K_s = K/phi``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from armlab.control import tuning_rule as R
from armlab.control._nominal import nominal_torque
from armlab.control._regressor import solve_mass
from armlab.control.base import Controller, pair, register
from armlab.control.smc import max_inverse_inertia
from armlab.numerics import inline_jit
from armlab.numerics.fastmath import clip


@inline_jit
def law(P, X, i, t, Tc, q1, q2, qd1, qd2, s1, c1, s2, c2, s12, c12,
        r1, r2, rd1, rd2, rdd1, rdd2):  # fmt: skip
    """ISM; ``P``: nominal (0-8), lambda (9, 10), K_s (11, 12), K (13, 14), phi (15, 16).
    ``X``: s(0) (0, 1), z (2, 3)."""
    ed1 = rd1 - qd1
    ed2 = rd2 - qd2
    sv1 = ed1 + P[9, i] * (r1 - q1)
    sv2 = ed2 + P[10, i] * (r2 - q2)
    n1, n2 = nominal_torque(P, i, c1, s2, c2, c12, qd1, qd2, qd1, qd2,
                            rdd1 + P[9, i] * ed1, rdd2 + P[10, i] * ed2)  # fmt: skip
    f1 = P[11, i] * sv1
    f2 = P[12, i] * sv2
    sg1 = sv1 - X[0, i] + X[2, i]
    sg2 = sv2 - X[1, i] + X[3, i]
    w1 = P[13, i] * clip(sg1 / P[15, i], -1.0, 1.0)
    w2 = P[14, i] * clip(sg2 / P[16, i], -1.0, 1.0)
    z1, z2 = solve_mass(P, i, c2, f1, f2)
    X[2, i] += Tc * z1
    X[3, i] += Tc * z2
    return n1 + f1 + w1, n2 + f2 + w2, f1 + w1, f2 + w2, sg1, sg2, math.nan, math.nan


@register
@dataclass(frozen=True, kw_only=True)
class IntegralSMC(Controller):
    """Integral sliding mode control (module docstring).

    Parameters
    ----------
    lam : (float, float)
        Surface slope lambda (1/s); default (4, 4).
    K_s : (float, float)
        Nominal stiffness on s (N m s/rad); default ``K / phi = (240, 190)``.
    K : (float, float)
        Switching gain (N m); default (24, 19).
    phi : (float, float)
        Boundary-layer width of ``sigma`` (rad/s); default (0.1, 0.1).
    """

    name = "integral_smc"
    law = law
    state_names = ("s0_1", "s0_2", "z1", "z2")
    lam: tuple[float, float] = R.LAMBDA
    K_s: tuple[float, float] = R.K_S
    K: tuple[float, float] = R.K_SWITCH
    phi: tuple[float, float] = R.PHI

    def __post_init__(self) -> None:
        for f in ("lam", "K_s", "K", "phi"):
            object.__setattr__(self, f, pair(f, getattr(self, f)))

    def param_row(self) -> np.ndarray:
        return np.concatenate([self.nominal_row(), self.lam, self.K_s, self.K, self.phi])

    def initial_state(self, q0, qd0, ref0) -> np.ndarray:
        """``s(0)`` from the measurement at t = 0, and ``z = 0``."""
        s0 = np.asarray(ref0[2:4]) - qd0 + np.asarray(self.lam) * (np.asarray(ref0[0:2]) - q0)
        return np.concatenate([s0, np.zeros(2)])

    def boundary(self) -> np.ndarray:
        return np.asarray(self.phi)

    def loop_rate(self) -> float | None:
        """``lambda_max(Mhat^-1 (K_s + K/phi))``: stiffness of the nominal plus layer terms."""
        return max_inverse_inertia(
            self.nominal, np.asarray(self.K_s) + np.asarray(self.K) / np.asarray(self.phi)
        )
