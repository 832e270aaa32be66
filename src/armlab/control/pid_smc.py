"""Sliding mode control on a PID sliding surface.

Eker, "Sliding mode control with PID sliding surface and experimental application to an
electromechanical plant", ISA Transactions 45(1) (2006), eqs. 5-9, with the thesis's
nominal computed-torque part (SPEC section 2)::

    s   = edot + 2 lambda e + lambda^2 int_0^t e          (e = q_ref - q)
    tau = Mhat(q) (qdd_ref + 2 lambda edot + lambda^2 e) + Chat(q, qd) qd + Ghat(q)
          + K sat(s / phi)

On ``s = const`` the error obeys ``edd + 2 lambda edot + lambda^2 e = 0`` (double pole at
``-lambda``), so a constant disturbance, which the boundary layer turns into a constant
offset of ``s``, leaves **no steady-state error** (the linear surface keeps
``e = phi d / (K lambda)``).  Defaults: the tuning rule (thesis ``lambda``, ``K``, ``phi``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from armlab.control import tuning_rule as R
from armlab.control._nominal import nominal_torque
from armlab.control.base import Controller, pair, register
from armlab.control.smc import max_inverse_inertia
from armlab.numerics import inline_jit
from armlab.numerics.fastmath import clip


@inline_jit
def law(P, X, i, t, Tc, q1, q2, qd1, qd2, s1, c1, s2, c2, s12, c12,
        r1, r2, rd1, rd2, rdd1, rdd2):  # fmt: skip
    """PID-surface SMC; ``P``: nominal (0-8), lambda (9, 10), K (11, 12), phi (13, 14).
    ``X``: int e (0, 1) in rad s."""
    l1 = P[9, i]
    l2 = P[10, i]
    e1 = r1 - q1
    e2 = r2 - q2
    ed1 = rd1 - qd1
    ed2 = rd2 - qd2
    sv1 = ed1 + 2.0 * l1 * e1 + l1 * l1 * X[0, i]
    sv2 = ed2 + 2.0 * l2 * e2 + l2 * l2 * X[1, i]
    n1, n2 = nominal_torque(P, i, c1, s2, c2, c12, qd1, qd2, qd1, qd2,
                            rdd1 + 2.0 * l1 * ed1 + l1 * l1 * e1,
                            rdd2 + 2.0 * l2 * ed2 + l2 * l2 * e2)  # fmt: skip
    w1 = P[11, i] * clip(sv1 / P[13, i], -1.0, 1.0)
    w2 = P[12, i] * clip(sv2 / P[14, i], -1.0, 1.0)
    X[0, i] += Tc * e1
    X[1, i] += Tc * e2
    return n1 + w1, n2 + w2, w1, w2, sv1, sv2, math.nan, math.nan


@register
@dataclass(frozen=True, kw_only=True)
class PIDSlidingMode(Controller):
    """SMC with the PID sliding surface (module docstring).

    Parameters
    ----------
    lam : (float, float)
        Double pole of the surface (1/s); default (4, 4).
    K : (float, float)
        Switching gain (N m); default (24, 19).
    phi : (float, float)
        Boundary-layer width (rad/s); default (0.1, 0.1).
    """

    name = "pid_smc"
    law = law
    state_names = ("int_e1", "int_e2")
    lam: tuple[float, float] = R.LAMBDA
    K: tuple[float, float] = R.K_SWITCH
    phi: tuple[float, float] = R.PHI

    def __post_init__(self) -> None:
        for f in ("lam", "K", "phi"):
            object.__setattr__(self, f, pair(f, getattr(self, f)))

    def param_row(self) -> np.ndarray:
        return np.concatenate([self.nominal_row(), self.lam, self.K, self.phi])

    def boundary(self) -> np.ndarray:
        return np.asarray(self.phi)

    def loop_rate(self) -> float | None:
        """``lambda_max(Mhat^-1 K / phi)`` as for the thesis SMC."""
        return max_inverse_inertia(self.nominal, np.asarray(self.K) / np.asarray(self.phi))
