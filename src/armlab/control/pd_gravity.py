"""PD control with gravity compensation.

Takegaki & Arimoto, "A new feedback method for dynamic control of manipulators",
J. Dyn. Sys. Meas. Control 103 (1981)::

    tau = Kp e + Kd edot + Ghat(q)

Globally asymptotically stable for set-points with an exact gravity model; it tracks
moving references only approximately.  Defaults give about 10 rad/s on joint 1 of the
thesis arm: Kp = (200, 60) N m/rad, Kd = (40, 12) N m s/rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from armlab.control._nominal import nominal_gravity
from armlab.control.base import Controller, pair, register
from armlab.control.smc import max_inverse_inertia
from armlab.numerics import inline_jit


@inline_jit
def law(P, X, i, t, Tc, q1, q2, qd1, qd2, s1, c1, s2, c2, s12, c12,
        r1, r2, rd1, rd2, rdd1, rdd2):  # fmt: skip
    """PD + gravity law; ``P`` rows: nominal (0-8), Kp (9, 10), Kd (11, 12)."""
    g1, g2 = nominal_gravity(P, i, c1, c12)
    f1 = P[9, i] * (r1 - q1) + P[11, i] * (rd1 - qd1)
    f2 = P[10, i] * (r2 - q2) + P[12, i] * (rd2 - qd2)
    return g1 + f1, g2 + f2, f1, f2, math.nan, math.nan, math.nan, math.nan


@register
@dataclass(frozen=True, kw_only=True)
class PDGravity(Controller):
    """PD with gravity compensation.

    Parameters
    ----------
    Kp : (float, float)
        Proportional gain per joint (N m/rad).
    Kd : (float, float)
        Derivative gain per joint (N m s/rad).
    """

    name = "pd_gravity"
    law = law
    Kp: tuple[float, float] = (200.0, 60.0)
    Kd: tuple[float, float] = (40.0, 12.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "Kp", pair("Kp", self.Kp))
        object.__setattr__(self, "Kd", pair("Kd", self.Kd))

    def param_row(self) -> np.ndarray:
        return np.concatenate([self.nominal_row(), self.Kp, self.Kd])

    def loop_rate(self) -> float | None:
        """``lambda_max(Mhat^-1 Kd)``: the sampled velocity loop's rate (1/s)."""
        return max_inverse_inertia(self.nominal, self.Kd)
