"""The one tuning rule behind every controller's defaults (the fairness rule of comparisons).

Every controller is tuned so that, **with an exact nominal model, no disturbance and its
switching term inside its boundary layer**, its error dynamics are the thesis SMC's
(table 6.2: ``K = (24, 19)`` N m, ``lambda = 4`` 1/s, ``phi = 0.1`` rad/s):

1. **Surface.**  ``s = edot + lambda e`` with ``lambda = (4, 4)`` 1/s (``e = q_ref - q``);
   controllers with an integral surface use the double pole, ``s = edot + 2 lambda e +
   lambda^2 int e``.
2. **Stiffness on s.**  The feedback torque on ``s`` is ``K_s s`` with
   ``K_s = K / phi = (240, 190)`` N m s/rad: the linear gain of the thesis SMC's ``sat``
   inside its layer.  So ``Mhat(q) sdot = -K_s s`` in closed loop.  Controllers written in
   acceleration units (computed torque, TDC) use ``kappa_i = K_s,i / Mhat_ii(q = 0)``
   ``= (103.4, 593.8)`` 1/s, the same rate on the diagonal of the thesis arm at its
   initial pose.
3. **Robust terms.**  Switching gains and boundary layers are the thesis's
   (``K = (24, 19)`` N m, ``phi = 0.1`` rad/s): they are sized for the thesis disturbances
   (|d| <= 10 N m).  Super-twisting gains use the same bound on the disturbance rate,
   ``L = 40`` N m/s (twice the largest rate of disturbance set 2).
4. **Estimators and observers** (UDE, NDOB) converge at ``omega_e = 100`` rad/s (time
   constant 10 ms) in their slowest direction; the one-sample estimators (SMC-PE, TDC) are
   used raw, as in their papers.
5. **Adaptation** gains (Slotine-Li, robust bound) are not set by a pole; they are stated
   in each module with the convergence time they give on the thesis arm.

The existing ``computed_torque`` and ``pd_gravity`` keep their class defaults;
:func:`rule_params` returns the overrides that put them on this rule (used by
:mod:`armlab.compare`).  All numbers below are for the thesis arm (table 6.1).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from armlab.model import TwoLinkArm

#: Sliding-surface slope per joint (1/s), thesis table 6.2.
LAMBDA: tuple[float, float] = (4.0, 4.0)
#: Switching gain per joint (N m), thesis table 6.2.
K_SWITCH: tuple[float, float] = (24.0, 19.0)
#: Boundary-layer width per joint (rad/s), thesis table 6.2.
PHI: tuple[float, float] = (0.1, 0.1)
#: Stiffness on ``s`` (N m s/rad): ``K / phi``.
K_S: tuple[float, float] = (K_SWITCH[0] / PHI[0], K_SWITCH[1] / PHI[1])
#: Estimator / observer bandwidth (rad/s).
OMEGA_E: float = 100.0
#: Bound on the rate of the lumped disturbance (N m/s) used by super-twisting gains.
L_RATE: float = 40.0


def _mass0(arm: TwoLinkArm) -> np.ndarray:
    return arm.mass_matrix(np.zeros(2))


def kappa(arm: TwoLinkArm | None = None) -> tuple[float, float]:
    """Acceleration-unit rate ``K_s,i / Mhat_ii(q = 0)`` (1/s) of rule 2."""
    m = _mass0(arm or TwoLinkArm())
    return (K_S[0] / float(m[0, 0]), K_S[1] / float(m[1, 1]))


def effective_inertia(arm: TwoLinkArm | None = None) -> tuple[float, float]:
    """``1 / (Mhat^-1)_ii`` at ``q = 0`` (kg m^2): the inertia each joint feels alone."""
    minv = np.linalg.inv(_mass0(arm or TwoLinkArm()))
    return (1.0 / float(minv[0, 0]), 1.0 / float(minv[1, 1]))


def inertia_bounds(arm: TwoLinkArm | None = None) -> tuple[float, float]:
    """Smallest and largest eigenvalue of ``Mhat(q)`` over one turn of ``q2`` (kg m^2)."""
    arm = arm or TwoLinkArm()
    q2 = np.linspace(-np.pi, np.pi, 721)
    ev = np.linalg.eigvalsh(arm.mass_matrix(np.stack([np.zeros_like(q2), q2], axis=-1)))
    return float(ev.min()), float(ev.max())


def super_twisting_gains(arm: TwoLinkArm | None = None) -> tuple[tuple, tuple]:
    """Levant's gains in torque units: ``k1 = 1.5 sqrt(L J)``, ``k2 = 1.1 L`` (rule 3).

    ``J`` is :func:`effective_inertia`; returns ``(k1, k2)`` per joint in
    N m (rad/s)^-1/2 and N m/s.
    """
    j = effective_inertia(arm)
    k1 = tuple(1.5 * float(np.sqrt(L_RATE * x)) for x in j)
    return k1, (1.1 * L_RATE, 1.1 * L_RATE)


# Defaults for the thesis arm, written once here and used by the controller modules.
KAPPA: tuple[float, float] = kappa()
ST_K1, ST_K2 = super_twisting_gains()
#: Constant inertia of time delay control (kg m^2): ``1 / max_q lambda_max(Mhat^-1)``.
TDC_MBAR: float = inertia_bounds()[0]
#: Gain ``c`` of the NDOB (Chen et al. 2000, ``L = c Mhat^-1``): ``omega_e lambda_max(Mhat)``.
NDOB_C: float = OMEGA_E * inertia_bounds()[1]


def rule_params(name: str, nominal: TwoLinkArm | None = None) -> dict[str, Any]:
    """Parameters that put controller ``name`` on the rule, beyond its class defaults.

    Empty for every controller whose class defaults already follow the rule; for
    ``computed_torque`` ``Kp = lambda kappa``, ``Kd = lambda + kappa`` (so that
    ``qdd_ref + Kd edot + Kp e = qdd_ref + lambda edot + kappa s``) and for ``pd_gravity``
    ``Kp = lambda K_s``, ``Kd = K_s`` (so that ``Kp e + Kd edot = K_s s``).
    """
    lam = np.asarray(LAMBDA)
    if name == "computed_torque":
        kap = np.asarray(kappa(nominal))
        return {"Kp": tuple(map(float, lam * kap)), "Kd": tuple(map(float, lam + kap))}
    if name == "pd_gravity":
        ks = np.asarray(K_S)
        return {"Kp": tuple(map(float, lam * ks)), "Kd": tuple(map(float, ks))}
    return {}
