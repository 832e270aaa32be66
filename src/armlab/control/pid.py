"""PID control with anti-windup and optional gravity compensation.

Astrom & Hagglund, *Advanced PID Control* (ISA, 2006), sec. 3.5 (integrator windup)::

    u   = Kp e + Kd edot + I + g_c Ghat(q),      tau = sat(u, tau_max)
    dI  = Ki e                                   (anti_windup = "none")
    dI  = Ki e + (tau - u) / T_t                 ("back_calculation", eq. 3.21)
    dI  = Ki e   unless tau != u and e u > 0     ("conditional" integration)

``e = q_ref - q``; the integral term ``I`` (N m) is the controller state, advanced once per
control period.  ``tau_max`` is the controller's own knowledge of the actuator limit: set it
to the run's ``torque_limit`` for anti-windup to act.

Defaults (tuning rule, :mod:`armlab.control.tuning_rule`): the PID surface
``s = edot + 2 lambda e + lambda^2 int e`` with stiffness ``K_s``, i.e. ``Kd = K_s``,
``Kp = 2 lambda K_s``, ``Ki = lambda^2 K_s``; tracking time ``T_t = sqrt(Td Ti) = 1/lambda``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from armlab.control import tuning_rule as R
from armlab.control._nominal import nominal_gravity
from armlab.control.base import Controller, pair, register
from armlab.control.smc import max_inverse_inertia
from armlab.errors import ParameterError
from armlab.numerics import inline_jit
from armlab.numerics.fastmath import clip

ANTI_WINDUP = ("none", "back_calculation", "conditional")


@inline_jit
def law(P, X, i, t, Tc, q1, q2, qd1, qd2, s1, c1, s2, c2, s12, c12,
        r1, r2, rd1, rd2, rdd1, rdd2):  # fmt: skip
    """PID; ``P``: nominal (0-8), Kp (9, 10), Ki (11, 12), Kd (13, 14), tau_max (15, 16),
    T_t (17, 18), anti-windup mode (19), gravity flag (20).  ``X``: I1, I2 (N m)."""
    e1 = r1 - q1
    e2 = r2 - q2
    g1, g2 = nominal_gravity(P, i, c1, c12)
    u1 = P[9, i] * e1 + P[13, i] * (rd1 - qd1) + X[0, i] + P[20, i] * g1
    u2 = P[10, i] * e2 + P[14, i] * (rd2 - qd2) + X[1, i] + P[20, i] * g2
    t1 = clip(u1, -P[15, i], P[15, i])
    t2 = clip(u2, -P[16, i], P[16, i])
    mode = P[19, i]
    bc = 1.0 if mode == 1.0 else 0.0
    cond = 1.0 if mode == 2.0 else 0.0
    # conditional integration: freeze while saturated and integrating further into it
    f1 = 1.0 - cond * (1.0 if (t1 != u1 and e1 * u1 > 0.0) else 0.0)
    f2 = 1.0 - cond * (1.0 if (t2 != u2 and e2 * u2 > 0.0) else 0.0)
    X[0, i] += Tc * (f1 * P[11, i] * e1 + bc * (t1 - u1) / P[17, i])
    X[1, i] += Tc * (f2 * P[12, i] * e2 + bc * (t2 - u2) / P[18, i])
    nan = math.nan
    return t1, t2, t1 - P[20, i] * g1, t2 - P[20, i] * g2, nan, nan, nan, nan


_KS = np.asarray(R.K_S)
_LAM = np.asarray(R.LAMBDA)


@register
@dataclass(frozen=True, kw_only=True)
class PID(Controller):
    """PID with anti-windup against ``tau_max`` and optional gravity compensation.

    Parameters
    ----------
    Kp : (float, float)
        Proportional gain (N m/rad); default ``2 lambda K_s = (1920, 1520)``.
    Ki : (float, float)
        Integral gain (N m/(rad s)); default ``lambda^2 K_s = (3840, 3040)``.
    Kd : (float, float)
        Derivative gain (N m s/rad); default ``K_s = (240, 190)``.
    tau_max : (float, float)
        Torque limit the controller saturates to (N m); default ``inf`` (none).
    T_t : (float, float)
        Back-calculation tracking time (s); default ``1 / lambda = 0.25``.
    anti_windup : {"back_calculation", "conditional", "none"}
        Anti-windup scheme (module docstring).
    gravity : bool
        Add the nominal gravity torque ``Ghat(q)`` (PID + gravity compensation).
    """

    name = "pid"
    law = law
    state_names = ("I1", "I2")
    Kp: tuple[float, float] = tuple(map(float, 2 * _LAM * _KS))
    Ki: tuple[float, float] = tuple(map(float, _LAM**2 * _KS))
    Kd: tuple[float, float] = R.K_S
    tau_max: tuple[float, float] = (math.inf, math.inf)
    T_t: tuple[float, float] = tuple(map(float, 1.0 / _LAM))
    anti_windup: str = "back_calculation"
    gravity: bool = True

    def __post_init__(self) -> None:
        for f in ("Kp", "Ki", "Kd"):
            object.__setattr__(self, f, pair(f, getattr(self, f), allow_zero=True))
        object.__setattr__(self, "T_t", pair("T_t", self.T_t))
        tm = self.tau_max
        tm = (tm, tm) if isinstance(tm, int | float) and not isinstance(tm, bool) else tm
        try:
            tm = tuple(float(x) for x in tm)
        except (TypeError, ValueError):
            raise ParameterError(f"`tau_max` must be a pair of numbers, got {tm!r}") from None
        if len(tm) != 2 or not all(x > 0 for x in tm):
            raise ParameterError(f"`tau_max` entries must be > 0 (N m), got {self.tau_max!r}")
        object.__setattr__(self, "tau_max", tm)
        if self.anti_windup not in ANTI_WINDUP:
            raise ParameterError(
                f"`anti_windup` must be one of {', '.join(ANTI_WINDUP)}, got {self.anti_windup!r}"
            )
        if not isinstance(self.gravity, bool):
            raise ParameterError(f"`gravity` must be true or false, got {self.gravity!r}")

    def param_row(self) -> np.ndarray:
        return np.concatenate([
            self.nominal_row(), self.Kp, self.Ki, self.Kd, self.tau_max, self.T_t,
            [ANTI_WINDUP.index(self.anti_windup), float(self.gravity)],
        ])  # fmt: skip

    def loop_rate(self) -> float | None:
        """``lambda_max(Mhat^-1 Kd)``: the sampled velocity loop's rate (1/s)."""
        return max_inverse_inertia(self.nominal, self.Kd)
