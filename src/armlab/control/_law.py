"""The signature of a controller law in the compiled loop, and the open-loop law.

Every controller module defines a numba function ``law`` with this argument order
(written down once, used everywhere)::

    law(P, X, i, t, Tc, q1, q2, qd1, qd2, s1, c1, s2, c2, s12, c12,
        r1, r2, rd1, rd2, rdd1, rdd2)
        -> (tau1, tau2, tau_sw1, tau_sw2, sv1, sv2, est1, est2)

``P`` (n_params, N) holds the controller parameters of every arm of the batch in columns,
``X`` (n_state, N) its state (integrals, estimates, observer states, past samples), which
the law advances in place for column ``i`` once per control period ``Tc`` (s).  ``t`` is the
sample time (s), ``q``/``qd`` the measured joint angles (rad) and rates (rad/s) at that
instant, ``s*``/``c*`` their sines and cosines (``s12 = sin(q1 + q2)``), ``r``/``rd``/``rdd``
the reference angle, rate and acceleration.  The law returns the commanded torque (N m),
the part of it it calls switching / robust (N m), its sliding variable (rad/s, NaN if it
has none) and its estimate of the lumped disturbance (N m, NaN if it has none).
A law sees only what a real controller has: the measurements at its sample instants and
its own state.  It never sees the plant's parameters, its true acceleration or the true
disturbance.
"""

from __future__ import annotations

from armlab.numerics import inline_jit

NAN = float("nan")


@inline_jit
def zero_law(P, X, i, t, Tc, q1, q2, qd1, qd2, s1, c1, s2, c2, s12, c12,
             r1, r2, rd1, rd2, rdd1, rdd2):  # fmt: skip
    """Open loop: no torque."""
    return 0.0, 0.0, 0.0, 0.0, NAN, NAN, NAN, NAN
