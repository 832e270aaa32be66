"""Slotine-Li adaptive control: parameter estimates through the regressor.

Slotine & Li, "On the adaptive control of robot manipulators", Int. J. Robotics Research
6(3) (1987), eqs. 11-13 (also *Applied Nonlinear Control*, 1991, sec. 9.2).  Their
``s = qd - qd_r`` is minus armlab's ``s``; with ``e = q_ref - q``::

    qd_r = qd_ref + lambda e,   qdd_r = qdd_ref + lambda edot,   s = qd_r - qd = edot + lambda e
    tau  = Y(q, qd, qd_r, qdd_r) phi_hat + Fhat(qd) + K_D s
    phi_hat_dot = Gamma Y^T s                     (their  -Gamma Y^T s_SL)

``Y`` is the 2x5 regressor (:mod:`armlab.control._regressor`, thesis eq. 5.1) and
``phi = (a1, a2, a3, p4, p5)`` (:meth:`armlab.model.TwoLinkArm.parameters`).  With
``V = s^T M s / 2 + phi_tilde^T Gamma^-1 phi_tilde / 2``, ``Vdot = -s^T K_D s``; with a
persistently exciting reference the estimates converge to the plant's parameters.  The
estimates are the controller state (start: the nominal arm's parameters); read them from
a batch with :meth:`SlotineLi.estimates` on ``BatchResult.final_controller_state``.
Defaults: ``lambda``, ``K_D = K_s`` of the tuning rule; ``Gamma`` below gives parameter
time constants of a few seconds on a sum-of-sines reference of ~1 rad/s^2 (tests).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from armlab.control import tuning_rule as R
from armlab.control._regressor import N_PHI, sliding_regressor
from armlab.control.base import Controller, pair, register
from armlab.control.smc import max_inverse_inertia
from armlab.errors import ParameterError
from armlab.model.dynamics import sgn
from armlab.numerics import inline_jit


@inline_jit
def law(P, X, i, t, Tc, q1, q2, qd1, qd2, s1, c1, s2, c2, s12, c12,
        r1, r2, rd1, rd2, rdd1, rdd2):  # fmt: skip
    """Slotine-Li; ``P``: nominal (0-8), lambda (9, 10), K_D (11, 12), Gamma (13-17),
    g (18).  ``X``: phi_hat (0-4)."""
    sv1, sv2, y11, y12, y13, y14, y15, y21, y22, y23, y24, y25 = sliding_regressor(
        P, i, q1, q2, qd1, qd2, c1, s2, c2, c12, r1, r2, rd1, rd2, rdd1, rdd2
    )
    p1, p2, p3, p4, p5 = X[0, i], X[1, i], X[2, i], X[3, i], X[4, i]
    f1 = P[5, i] * qd1 + P[7, i] * sgn(qd1)
    f2 = P[6, i] * qd2 + P[8, i] * sgn(qd2)
    k1 = P[11, i] * sv1
    k2 = P[12, i] * sv2
    t1 = y11 * p1 + y12 * p2 + y13 * p3 + y14 * p4 + y15 * p5 + f1 + k1
    t2 = y21 * p1 + y22 * p2 + y23 * p3 + y24 * p4 + y25 * p5 + f2 + k2
    X[0, i] += Tc * P[13, i] * (y11 * sv1 + y21 * sv2)
    X[1, i] += Tc * P[14, i] * (y12 * sv1 + y22 * sv2)
    X[2, i] += Tc * P[15, i] * (y13 * sv1 + y23 * sv2)
    X[3, i] += Tc * P[16, i] * (y14 * sv1 + y24 * sv2)
    X[4, i] += Tc * P[17, i] * (y15 * sv1 + y25 * sv2)
    return t1, t2, k1, k2, sv1, sv2, math.nan, math.nan


@register
@dataclass(frozen=True, kw_only=True)
class SlotineLi(Controller):
    """Slotine-Li adaptive controller (module docstring).

    Parameters
    ----------
    lam : (float, float)
        Surface slope (1/s); default (4, 4).
    K_D : (float, float)
        Gain on s (N m s/rad); default ``K_s = (240, 190)``.
    Gamma : 5 floats
        Diagonal adaptation gains for ``(a1, a2, a3, p4, p5)`` (unit: parameter unit^2 /
        (N m rad s^-1 s)); default ``(40, 40, 40, 4, 4)`` (the gravity columns of ``Y``
        are ~10x larger, so their gains are 10x smaller).
    """

    name = "slotine_li"
    law = law
    state_names = ("a1_hat", "a2_hat", "a3_hat", "p4_hat", "p5_hat")
    lam: tuple[float, float] = R.LAMBDA
    K_D: tuple[float, float] = R.K_S
    Gamma: tuple[float, ...] = (40.0, 40.0, 40.0, 4.0, 4.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "lam", pair("lam", self.lam))
        object.__setattr__(self, "K_D", pair("K_D", self.K_D))
        try:
            g = tuple(float(x) for x in self.Gamma)
        except (TypeError, ValueError):
            raise ParameterError(f"`Gamma` must be 5 numbers, got {self.Gamma!r}") from None
        if len(g) != N_PHI or not all(math.isfinite(x) and x >= 0 for x in g):
            raise ParameterError(f"`Gamma` must be 5 finite numbers >= 0, got {self.Gamma!r}")
        object.__setattr__(self, "Gamma", g)

    def param_row(self) -> np.ndarray:
        return np.concatenate(
            [self.nominal_row(), self.lam, self.K_D, self.Gamma, [self.nominal.g]]
        )

    def initial_state(self, q0, qd0, ref0) -> np.ndarray:
        """The nominal arm's parameters ``phi_hat(0) = nominal.parameters()``."""
        return np.asarray(self.nominal.parameters(), dtype=float).copy()

    @staticmethod
    def estimates(state: np.ndarray) -> np.ndarray:
        """``phi_hat`` from a controller state of shape (5,) or (5, N) -> (5,) / (N, 5)."""
        s = np.asarray(state, dtype=float)
        return s.copy() if s.ndim == 1 else s.T.copy()

    def loop_rate(self) -> float | None:
        """``lambda_max(Mhat^-1 K_D)`` (1/s)."""
        return max_inverse_inertia(self.nominal, self.K_D)
