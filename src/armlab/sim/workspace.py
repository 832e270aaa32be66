"""The block workspace: the row map of the array in which the compiled loop runs a block.

The loop (:mod:`armlab.sim.loop`) copies the columns of a block of at most :data:`BLOCK`
arms into one array ``W`` of shape ``(rows, _RS)`` and runs the block's whole time loop
there; the laws (:mod:`armlab.sim.lawgen`), the extended plant step
(:mod:`armlab.sim.plant_step`) and the environments' kernel (:mod:`armlab.gym.kernel`) read
and write the same rows.  This module only names them.
"""

from __future__ import annotations

from armlab.model.unmodelled import N_UF

#: Most arms of a block.
BLOCK = 64

# ---- the block workspace -------------------------------------------------------------
# All per-arm floats of a block, the controller's parameters and state included, live in
# one array ``W`` of constant shape (N_ROWS_ALL, _RS): row ``r`` of arm ``j``
# (``0 <= j < nb <= BLOCK``) is ``W[r, j]``.  The row distances are then compile-time
# constants, so LLVM proves that an arm loop's loads and stores never overlap and
# vectorises it without runtime alias checks (with one array per row, or with ``P`` in an
# array of its own, it needed too many checks and gave up).  The law indexes ``P[row, i]``
# and ``X[row, i]``; they are row slices of ``W``, which is why their row counts are
# bounded (CP_MAX, CS_MAX).  The row stride ``_RS`` is ``BLOCK`` plus one cache line, not a
# multiple of 4 KiB: rows 4 KiB apart make every load that follows a store to another row
# wait for it (4K aliasing), which cost up to a third of the loop's time.  ``nb`` is
# clamped to ``BLOCK`` so that LLVM knows ``j + row offset`` cannot wrap, which removes
# numba's negative-index handling from every access.  Row map:
#
#   rows     name       content
#   0-8      _PL        plant, PLANT_FIELDS order (a1 a2 a3 g1 g2 b1 b2 fc1 fc2)
#   9-10     _TMAX      torque limit of joint 1, 2
#   11-12    _PHI       boundary-layer width of joint 1, 2 (metric last_outside)
#   13-18    _REF       reference at the sample: r1 r2 rd1 rd2 rdd1 rdd2
#   19-22    _Q1.._W2   state q1 q2 qd1 qd2
#   23-26    _S1.._C2   sin q1, cos q1, sin q2, cos q2 of the state (updated with it)
#   27-28    _TAU1,2    torque, held over the control period
#   29-34    _OUT       law outputs tau_sw1 tau_sw2 s1 s2 est1 est2
#   35-40    _DA1..     disturbance at t (_DA1, _DA2), t + h/2 (_DH*), t + h (_DN*)
#   41-44    _RND       held random value of kind (0 uniform, 1 normal), joint jt: row 2 kind + jt
#   45-52    _ZHP       high-pass filter delays of joint jt, delay d: row 4 jt + d
#   53-74    _AC        metric accumulators of joint jt, ACC_FIELDS row a: row 11 jt + a
#   75-100   _DPAR      disturbance parameters, DIST_FIELDS row r of joint jt: row 2 r + jt
#   101-104  _BK        state before the RK4 step (for the arms redone in exact mode)
#   105      _BIG       1.0 where the fast RK4 mode was not valid this step
#   106-121  _CS        controller state ``X`` (CS_MAX rows)
#   122-153  _CP        controller parameters ``P`` (CP_MAX rows)
#   154-155  _UC        torque commanded by the law (before the actuator limit)
_RS = BLOCK + 8  # row stride (float64 elements)
_PL = 0
_TMAX = 9
_PHI = 11
_REF = 13
_Q1, _Q2, _W1, _W2 = 19, 20, 21, 22
_S1, _C1, _S2, _C2 = 23, 24, 25, 26
_TAU1, _TAU2 = 27, 28
_OUT = 29
_DA1, _DA2, _DH1, _DH2, _DN1, _DN2 = range(35, 41)
_RND = 41
_ZHP = 45
_AC = 53
_DPAR = 75
_BK = 101
_BIG = 105
CS_MAX = 16  # most controller-state rows a law may use
CP_MAX = 32  # most controller-parameter rows
_CS = 106
_CP = _CS + CS_MAX
_UC = _CP + CP_MAX
N_ROWS_ALL = _UC + 2

# ---- the extended rows (the loop's UNMODELLED variant) ---------------------------------
# Used by the loop's extended variant (batches with an actuator, delay, sensor or Stribeck
# friction, :mod:`armlab.model.unmodelled`); they follow the plain rows:
#
#   _UP    parameters, ``U_FIELDS`` row r of joint jt: row 2 r + jt
#   _ZA    actuator state za1 zb1 za2 zb2;  _ZBK: the same before the RK4 step
#   _UR    rate-limited command (actuator input) of joint 1, 2;  _URB: before the step
#   _UD    command entering the actuator (after the command delay), held over the period
#   _TA    torque applied to the joint at the sample (recorded)
#   _QM    what the law got: q1 q2 qd1 qd2 (recorded)
#   _VF    velocity filter output;  _QP: the previous measured angle
#   _TS    the true state's sin q1, cos q1, sin q2, cos q2 while the law sees the measured
#          ones (the true state itself waits in _BK, free between RK4 steps)
#   _TC    the commanded torque while _TAU holds the delayed one for the plain RK4 step
#          (blocks without actuator, Stribeck, regularised sign or rotor inertia)
_UP = N_ROWS_ALL
_ZA = _UP + 2 * N_UF
_ZBK = _ZA + 4
_UR = _ZBK + 4
_URB = _UR + 2
_UD = _URB + 2
_TA = _UD + 2
_QM = _TA + 2
_VF = _QM + 4
_QP = _VF + 2
_TS = _QP + 2
_TC = _TS + 4
N_ROWS_EXT = _TC + 2
