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

import math
from dataclasses import dataclass

import numpy as np

from armlab.control import tuning_rule as R
from armlab.control._nominal import nominal_torque
from armlab.control._regressor import sig, sig_lin
from armlab.control.base import Controller, pair, register
from armlab.control.smc import max_inverse_inertia
from armlab.errors import ParameterError
from armlab.numerics import inline_jit
from armlab.numerics.fastmath import clip


@inline_jit
def law(P, X, i, t, Tc, q1, q2, qd1, qd2, s1, c1, s2, c2, s12, c12,
        r1, r2, rd1, rd2, rdd1, rdd2):  # fmt: skip
    """NTSM; ``P``: nominal (0-8), beta (9, 10), K (11, 12), phi (13, 14), gamma (15),
    delta (16)."""
    g = P[15, i]
    ed1 = rd1 - qd1
    ed2 = rd2 - qd2
    sv1 = (r1 - q1) + sig(ed1, g) / P[9, i]
    sv2 = (r2 - q2) + sig(ed2, g) / P[10, i]
    a1 = rdd1 + P[9, i] / g * sig_lin(ed1, 2.0 - g, P[16, i])
    a2 = rdd2 + P[10, i] / g * sig_lin(ed2, 2.0 - g, P[16, i])
    n1, n2 = nominal_torque(P, i, c1, s2, c2, c12, qd1, qd2, qd1, qd2, a1, a2)
    w1 = P[11, i] * clip(sv1 / P[13, i], -1.0, 1.0)
    w2 = P[12, i] * clip(sv2 / P[14, i], -1.0, 1.0)
    return n1 + w1, n2 + w2, w1, w2, sv1, sv2, math.nan, math.nan


@register
@dataclass(frozen=True, kw_only=True)
class TerminalSMC(Controller):
    """Nonsingular terminal SMC (module docstring).

    Parameters
    ----------
    beta : (float, float)
        Surface gain (rad/s)^gamma / rad; default ``4^(5/3) = 10.08``.
    p, q : int
        Odd integers with ``1 < p/q < 2``; default 5, 3.
    K : (float, float)
        Switching gain (N m); default (24, 19).
    phi : (float, float)
        Boundary-layer width of ``s`` (rad); default (0.025, 0.025).
    delta : float
        Rate band (rad/s) inside which ``sig(edot)^(2-gamma)`` is replaced by its chord
        ``edot delta^(1-gamma)``, > 0; default 1e-3 (slope cap ``(beta/gamma)
        delta^(1-gamma) = 605`` 1/s, well inside a 10 kHz loop).
    """

    name = "terminal_smc"
    law = law
    beta: tuple[float, float] = (R.LAMBDA[0] ** (5 / 3), R.LAMBDA[1] ** (5 / 3))
    p: int = 5
    q: int = 3
    K: tuple[float, float] = R.K_SWITCH
    phi: tuple[float, float] = (R.PHI[0] / R.LAMBDA[0], R.PHI[1] / R.LAMBDA[1])
    delta: float = 1e-3

    def __post_init__(self) -> None:
        for f in ("beta", "K", "phi"):
            object.__setattr__(self, f, pair(f, getattr(self, f)))
        for f in ("p", "q"):
            v = getattr(self, f)
            if isinstance(v, bool) or not isinstance(v, int) or v <= 0 or v % 2 == 0:
                raise ParameterError(f"`{f}` must be an odd positive integer, got {v!r}")
        if not 1 < self.p / self.q < 2:
            raise ParameterError(f"`p/q` must lie in (1, 2), got {self.p}/{self.q}")
        d = self.delta
        if isinstance(d, bool) or not isinstance(d, int | float) or not 0 < d < math.inf:
            raise ParameterError(f"`delta` must be a finite number > 0 (rad/s), got {d!r}")
        object.__setattr__(self, "delta", float(d))

    @property
    def gamma(self) -> float:
        """``p / q``."""
        return self.p / self.q

    def param_row(self) -> np.ndarray:
        return np.concatenate(
            [self.nominal_row(), self.beta, self.K, self.phi, [self.gamma, self.delta]]
        )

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
