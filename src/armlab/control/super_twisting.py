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

from dataclasses import dataclass

import numpy as np

from armlab.control import tuning_rule as R
from armlab.control._nominal import nominal_torque
from armlab.control._regressor import sig
from armlab.control.base import Controller, pair, register
from armlab.control.smc import max_inverse_inertia
from armlab.model.dynamics import sgn
from armlab.numerics import inline_jit


@inline_jit
def law(P, X, i, t, Tc, q1, q2, qd1, qd2, s1, c1, s2, c2, s12, c12,
        r1, r2, rd1, rd2, rdd1, rdd2):  # fmt: skip
    """STA; ``P``: nominal (0-8), lambda (9, 10), K_s (11, 12), k1 (13, 14), k2 (15, 16).
    ``X``: v (0, 1) in N m."""
    ed1 = rd1 - qd1
    ed2 = rd2 - qd2
    sv1 = ed1 + P[9, i] * (r1 - q1)
    sv2 = ed2 + P[10, i] * (r2 - q2)
    n1, n2 = nominal_torque(P, i, c1, s2, c2, c12, qd1, qd2, qd1, qd2,
                            rdd1 + P[9, i] * ed1, rdd2 + P[10, i] * ed2)  # fmt: skip
    w1 = P[11, i] * sv1 + P[13, i] * sig(sv1, 0.5) + X[0, i]
    w2 = P[12, i] * sv2 + P[14, i] * sig(sv2, 0.5) + X[1, i]
    v1 = X[0, i]
    v2 = X[1, i]
    X[0, i] += Tc * P[15, i] * sgn(sv1)
    X[1, i] += Tc * P[16, i] * sgn(sv2)
    return n1 + w1, n2 + w2, w1, w2, sv1, sv2, -v1, -v2


@register
@dataclass(frozen=True, kw_only=True)
class SuperTwisting(Controller):
    """Super-twisting SMC with a linear term (module docstring).

    Parameters
    ----------
    lam : (float, float)
        Surface slope (1/s); default (4, 4).
    K_s : (float, float)
        Linear gain on s (N m s/rad); default ``K/phi = (240, 190)``; 0 gives Levant's
        pure algorithm.
    k1 : (float, float)
        Gain of ``|s|^(1/2) sign(s)`` (N m (rad/s)^-1/2); default ``1.5 sqrt(L J)``
        ``= (7.9, 2.9)``.
    k2 : (float, float)
        Gain of the integral of ``sign(s)`` (N m/s); default ``1.1 L = (44, 44)``.
    """

    name = "super_twisting"
    law = law
    state_names = ("v1", "v2")
    lam: tuple[float, float] = R.LAMBDA
    K_s: tuple[float, float] = R.K_S
    k1: tuple[float, float] = R.ST_K1
    k2: tuple[float, float] = R.ST_K2

    def __post_init__(self) -> None:
        object.__setattr__(self, "lam", pair("lam", self.lam))
        for f in ("K_s", "k1", "k2"):
            object.__setattr__(self, f, pair(f, getattr(self, f), allow_zero=True))

    def param_row(self) -> np.ndarray:
        return np.concatenate([self.nominal_row(), self.lam, self.K_s, self.k1, self.k2])

    def loop_rate(self) -> float | None:
        """``lambda_max(Mhat^-1 K_s)`` (the linear part; the rest is O(sqrt|s|))."""
        return max_inverse_inertia(self.nominal, self.K_s) if max(self.K_s) > 0 else None
