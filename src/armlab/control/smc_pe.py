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

from dataclasses import dataclass

import numpy as np

from armlab.control import tuning_rule as R
from armlab.control._nominal import nominal_torque
from armlab.control.base import Controller, pair, register, scalar
from armlab.control.smc import max_inverse_inertia
from armlab.numerics import inline_jit
from armlab.numerics.fastmath import clip


@inline_jit
def law(P, X, i, t, Tc, q1, q2, qd1, qd2, s1, c1, s2, c2, s12, c12,
        r1, r2, rd1, rd2, rdd1, rdd2):  # fmt: skip
    """SMCPE; ``P``: nominal (0-8), lambda (9, 10), K (11, 12), phi (13, 14), T_f (15).
    ``X``: qd[k-1] (0, 1), tau[k-1] (2, 3), psi_hat (4, 5), primed (6)."""
    ed1 = rd1 - qd1
    ed2 = rd2 - qd2
    sv1 = ed1 + P[9, i] * (r1 - q1)
    sv2 = ed2 + P[10, i] * (r2 - q2)
    n1, n2 = nominal_torque(P, i, c1, s2, c2, c12, qd1, qd2, qd1, qd2,
                            rdd1 + P[9, i] * ed1, rdd2 + P[10, i] * ed2)  # fmt: skip
    h1, h2 = nominal_torque(P, i, c1, s2, c2, c12, qd1, qd2, qd1, qd2,
                            (qd1 - X[0, i]) / Tc, (qd2 - X[1, i]) / Tc)  # fmt: skip
    primed = X[6, i]
    alpha = Tc / (P[15, i] + Tc)
    p1 = X[4, i] + alpha * (primed * (h1 - X[2, i]) - X[4, i])
    p2 = X[5, i] + alpha * (primed * (h2 - X[3, i]) - X[5, i])
    w1 = P[11, i] * clip(sv1 / P[13, i], -1.0, 1.0) - p1
    w2 = P[12, i] * clip(sv2 / P[14, i], -1.0, 1.0) - p2
    t1 = n1 + w1
    t2 = n2 + w2
    X[0, i] = qd1
    X[1, i] = qd2
    X[2, i] = t1
    X[3, i] = t2
    X[4, i] = p1
    X[5, i] = p2
    X[6, i] = 1.0
    return t1, t2, w1, w2, sv1, sv2, p1, p2


@register
@dataclass(frozen=True, kw_only=True)
class SMCPerturbationEstimation(Controller):
    """SMC with perturbation estimation (module docstring).

    Parameters
    ----------
    lam : (float, float)
        Surface slope (1/s); default (4, 4).
    K : (float, float)
        Switching gain (N m); default (24, 19).
    phi : (float, float)
        Boundary-layer width (rad/s); default (0.1, 0.1).
    T_f : float
        Time constant (s) of a first-order filter on the estimate, >= 0; default 0 (raw).
    """

    name = "smc_pe"
    law = law
    state_names = ("qd_prev1", "qd_prev2", "tau_prev1", "tau_prev2", "psi1", "psi2", "primed")
    lam: tuple[float, float] = R.LAMBDA
    K: tuple[float, float] = R.K_SWITCH
    phi: tuple[float, float] = R.PHI
    T_f: float = 0.0

    def __post_init__(self) -> None:
        for f in ("lam", "K", "phi"):
            object.__setattr__(self, f, pair(f, getattr(self, f)))
        object.__setattr__(self, "T_f", scalar("T_f", self.T_f, unit="s", allow_zero=True))

    def param_row(self) -> np.ndarray:
        return np.concatenate([self.nominal_row(), self.lam, self.K, self.phi, [self.T_f]])

    def initial_state(self, q0, qd0, ref0) -> np.ndarray:
        """Last rate = ``qd0``, no torque yet, estimate 0, not primed (no past sample)."""
        return np.array([qd0[0], qd0[1], 0.0, 0.0, 0.0, 0.0, 0.0])

    def boundary(self) -> np.ndarray:
        return np.asarray(self.phi)

    def loop_rate(self) -> float | None:
        """``lambda_max(Mhat^-1 K / phi)`` as for the thesis SMC."""
        return max_inverse_inertia(self.nominal, np.asarray(self.K) / np.asarray(self.phi))
