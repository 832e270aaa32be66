"""How compiled disturbances are laid out for the loop (owned here, read by the loop).

:func:`armlab.disturbance.compile_disturbances` fills ``dpar[row, joint, arm]`` with the
parameters of every term kind, one row per field of :data:`DIST_FIELDS`, and ``dflags``
with which kinds a batch uses; :mod:`armlab.sim.loop` evaluates them at the RK4 stage
times.  Units: N m for values, s for times and holds, rad/s for ``sin_omega``, rad for
``sin_phase``.
"""

from __future__ import annotations

# Rows of the per-joint disturbance parameters, ``dpar[row, joint, arm]``.
DIST_FIELDS = (
    "table_scale", "const", "step_time", "step_value", "sin_amp", "sin_omega", "sin_phase",
    "uniform_low", "uniform_high", "uniform_hold", "normal_mean", "normal_std", "normal_hold",
)  # fmt: skip
(
    D_TAB, D_CONST, D_STEP_T, D_STEP_V, D_SIN_A, D_SIN_W, D_SIN_P,
    D_UNI_LO, D_UNI_HI, D_UNI_HOLD, D_GAU_MU, D_GAU_SD, D_GAU_HOLD,
) = range(13)  # fmt: skip
# Which kinds a batch uses, ``dflags[kind]``.
F_TAB, F_STEP, F_SIN, F_UNI, F_GAU = range(5)
