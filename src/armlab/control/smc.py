"""Sliding mode control with a nominal computed-torque part (the thesis controller).

Thesis ch. 4 (eqs. 4.25-4.40, sign convention of SPEC section 2 / errata 3-5)::

    e = q_ref - q,   s = edot + lambda e
    tau = Mhat(q) (qdd_ref + lambda edot) + Chat(q, qd) qd + Ghat(q) + K switch(s / phi)

with ``switch`` = ``sign`` (ideal SMC), ``sat`` (boundary layer of width ``phi``) or
``tanh``.  Defaults are table 6.2 of the thesis (K = 24, 19; lambda = 4; phi = 0.1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from armlab.control._nominal import nominal_torque
from armlab.control.base import Controller, pair, register
from armlab.errors import ParameterError
from armlab.model.dynamics import sgn
from armlab.numerics import inline_jit
from armlab.numerics.fastmath import clip

SWITCHES = ("sign", "sat", "tanh")


@inline_jit
def switch(x: float, mode: float) -> float:
    """``sign(x)`` (mode 0) or ``sat(x)`` (mode 1), branch-free."""
    return sgn(x) if mode == 0.0 else clip(x, -1.0, 1.0)


@inline_jit
def _surface_and_nominal(P, i, q1, q2, qd1, qd2, c1, s2, c2, c12, r1, r2, rd1, rd2, rdd1, rdd2):
    """``s = edot + lambda e`` and ``Mhat (qdd_ref + lambda edot) + Chat qd + Ghat``."""
    lam1 = P[9, i]
    lam2 = P[10, i]
    e1 = r1 - q1
    e2 = r2 - q2
    ed1 = rd1 - qd1
    ed2 = rd2 - qd2
    n1, n2 = nominal_torque(P, i, c1, s2, c2, c12, qd1, qd2, qd1, qd2,
                            rdd1 + lam1 * ed1, rdd2 + lam2 * ed2)  # fmt: skip
    return ed1 + lam1 * e1, ed2 + lam2 * e2, n1, n2


@inline_jit
def law(P, X, i, t, Tc, q1, q2, qd1, qd2, s1, c1, s2, c2, s12, c12,
        r1, r2, rd1, rd2, rdd1, rdd2):  # fmt: skip
    """SMC law (sign or sat); ``P`` rows: nominal (0-8), lambda (9, 10), K (11, 12),
    phi (13, 14), mode (15: 0 sign, 1 sat)."""
    sv1, sv2, n1, n2 = _surface_and_nominal(P, i, q1, q2, qd1, qd2, c1, s2, c2, c12,
                                            r1, r2, rd1, rd2, rdd1, rdd2)  # fmt: skip
    mode = P[15, i]
    w1 = P[11, i] * switch(sv1 / P[13, i], mode)
    w2 = P[12, i] * switch(sv2 / P[14, i], mode)
    return n1 + w1, n2 + w2, w1, w2, sv1, sv2, math.nan, math.nan


@inline_jit
def law_tanh(P, X, i, t, Tc, q1, q2, qd1, qd2, s1, c1, s2, c2, s12, c12,
             r1, r2, rd1, rd2, rdd1, rdd2):  # fmt: skip
    """SMC law with ``tanh(s / phi)``: its own compiled loop, so that the sign/sat loop
    never evaluates the scalar libm ``tanh`` (a vectorised loop computes both branches)."""
    sv1, sv2, n1, n2 = _surface_and_nominal(P, i, q1, q2, qd1, qd2, c1, s2, c2, c12,
                                            r1, r2, rd1, rd2, rdd1, rdd2)  # fmt: skip
    w1 = P[11, i] * math.tanh(sv1 / P[13, i])
    w2 = P[12, i] * math.tanh(sv2 / P[14, i])
    return n1 + w1, n2 + w2, w1, w2, sv1, sv2, math.nan, math.nan


def max_inverse_inertia(arm, gains=(1.0, 1.0)) -> float:
    """``max over q2 of the spectral radius of Mhat(q)^-1 diag(gains)`` (1/(kg m^2)).

    M depends only on q2, so a grid over one turn suffices.
    """
    q2 = np.linspace(-np.pi, np.pi, 721)
    q = np.stack([np.zeros_like(q2), q2], axis=-1)
    minv = np.linalg.inv(arm.mass_matrix(q)) * np.asarray(gains)[None, None, :]
    return float(np.abs(np.linalg.eigvals(minv)).max())


@register
@dataclass(frozen=True, kw_only=True)
class SlidingModeController(Controller):
    """The thesis SMC (SPEC section 2).

    Parameters
    ----------
    K : (float, float)
        Switching gain per joint (N m); table 6.2: (24, 19); slow tests (17, 15).
    lam : (float, float)
        Sliding-surface slope lambda per joint (1/s).
    phi : (float, float)
        Boundary-layer width per joint (rad/s), used by ``sat`` and ``tanh``.
    switch : {"sign", "sat", "tanh"}
        Switching function.
    nominal : TwoLinkArm
        The controller's model (the thesis keeps m1 = 0.7 kg when the plant changes).
    """

    name = "smc"
    law = law
    K: tuple[float, float] = (24.0, 19.0)
    lam: tuple[float, float] = (4.0, 4.0)
    phi: tuple[float, float] = (0.1, 0.1)
    switch: str = "sat"

    def __post_init__(self) -> None:
        object.__setattr__(self, "K", pair("K", self.K))
        object.__setattr__(self, "lam", pair("lam", self.lam))
        object.__setattr__(self, "phi", pair("phi", self.phi))
        if self.switch not in SWITCHES:
            raise ParameterError(
                f"`switch` must be one of {', '.join(SWITCHES)}, got {self.switch!r}"
            )

    def param_row(self) -> np.ndarray:
        return np.concatenate(
            [self.nominal_row(), self.lam, self.K, self.phi, [SWITCHES.index(self.switch)]]
        )

    def compiled_law(self):
        """``law_tanh`` for ``switch = "tanh"``, else ``law``."""
        return law_tanh if self.switch == "tanh" else law

    def boundary(self) -> np.ndarray:
        """Boundary-layer width per joint (rad/s); with ``sign`` the metric still uses it."""
        return np.asarray(self.phi)

    def loop_rate(self) -> float | None:
        """``lambda_max(Mhat^-1 K / phi)``: the switching term's linear gain inside the layer."""
        if self.switch == "sign":
            return None
        return max_inverse_inertia(self.nominal, np.asarray(self.K) / np.asarray(self.phi))
