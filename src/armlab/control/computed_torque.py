"""Computed torque (inverse dynamics) control with PD on the error.

Spong, Hutchinson & Vidyasagar, *Robot Modeling and Control* (2006), sec. 8.3::

    tau = Mhat(q) (qdd_ref + Kd edot + Kp e) + Chat(q, qd) qd + Ghat(q)

With an exact model the error obeys ``edd + Kd edot + Kp e = 0``.  Defaults: natural
frequency 10 rad/s, critically damped (Kp = 100 1/s^2, Kd = 20 1/s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from armlab.control._nominal import nominal_torque
from armlab.control.base import Controller, pair, register
from armlab.numerics import inline_jit


@inline_jit
def law(P, X, i, t, Tc, q1, q2, qd1, qd2, s1, c1, s2, c2, s12, c12,
        r1, r2, rd1, rd2, rdd1, rdd2):  # fmt: skip
    """Computed-torque law; ``P`` rows: nominal (0-8), Kp (9, 10), Kd (11, 12)."""
    e1 = r1 - q1
    e2 = r2 - q2
    ed1 = rd1 - qd1
    ed2 = rd2 - qd2
    a1 = rdd1 + P[11, i] * ed1 + P[9, i] * e1
    a2 = rdd2 + P[12, i] * ed2 + P[10, i] * e2
    n1, n2 = nominal_torque(P, i, c1, s2, c2, c12, qd1, qd2, qd1, qd2, rdd1, rdd2)
    t1, t2 = nominal_torque(P, i, c1, s2, c2, c12, qd1, qd2, qd1, qd2, a1, a2)
    return t1, t2, t1 - n1, t2 - n2, math.nan, math.nan, math.nan, math.nan


@register
@dataclass(frozen=True, kw_only=True)
class ComputedTorque(Controller):
    """Computed torque with PD feedback on the error.

    Parameters
    ----------
    Kp : (float, float)
        Proportional gain per joint (1/s^2).
    Kd : (float, float)
        Derivative gain per joint (1/s).
    """

    name = "computed_torque"
    law = law
    Kp: tuple[float, float] = (100.0, 100.0)
    Kd: tuple[float, float] = (20.0, 20.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "Kp", pair("Kp", self.Kp))
        object.__setattr__(self, "Kd", pair("Kd", self.Kd))

    def param_row(self) -> np.ndarray:
        return np.concatenate([self.nominal_row(), self.Kp, self.Kd])

    def loop_rate(self) -> float | None:
        """The derivative gain: the sampled loop ``edot[k+1] ~ (1 - T Kd) edot[k]``."""
        return float(max(self.Kd))
