"""How a law is written: one function of the context ``c``, with everything by name.

A controller's law is a plain Python function of one argument (written down once, used
everywhere, as python-control's ``(t, x, u, params)``)::

    def law(c):
        for j in c.joints:
            e = c.q_ref[j] - c.q[j]
            c.s[j] = c.qd_ref[j] - c.qd[j] + c.p.lam[j] * e
            c.tau[j] = ...

It runs once per control period ``c.dt`` and sees only what a real controller has: the
measurements at its sample instants, the reference, its own parameters and state, and the
torque its actuator applied.  It never sees the plant's parameters, its true acceleration
or the true disturbance.  armlab rewrites it into the compiled loop
(:mod:`armlab.sim.lawgen`); the names below are all the context has.

Read-only, per joint ``j`` (``for j in c.joints``; ``c.n_joints`` joints):

==================  =====  ==========================================================
``c.q[j]``          rad    measured joint angle
``c.qd[j]``         rad/s  measured joint rate
``c.sin_q[j]``      -      ``sin(q[j])`` (``c.cos_q[j]``: its cosine)
``c.q_ref[j]``      rad    reference angle (``c.qd_ref[j]`` rad/s, ``c.qdd_ref[j]`` rad/s^2)
``c.tau_applied[j]`` N m   torque the actuator applied over the last period (after the
                           torque limit; 0 at t = 0)
``c.p.NAME[j]``     -      a declared per-joint parameter (``c.p.NAME`` for a scalar;
                           ``c.p.NAME == "sat"`` compares a choice by name)
``c.nominal.g``     m/s^2  gravity of the controller's own model of the arm
==================  =====  ==========================================================

Scalars: ``c.t`` (s, the sample time), ``c.dt`` (s, the control period).

Read and write: ``c.x.NAME[j]`` (or ``c.x.NAME``), a declared state, kept between samples.

Write (outputs, per joint): ``c.tau[j]`` (N m, the commanded torque, required),
``c.tau_sw[j]`` (N m, the part of it the law calls switching / robust; 0 if not written),
``c.s[j]`` (the sliding variable; NaN if not written), ``c.d_est[j]`` (N m, an estimate of
the lumped disturbance; NaN if not written).

The controller's model of the arm (its ``nominal`` arm), vectors in and out:

=================================  =========================================================
``c.nominal.torque(a)``            ``Mhat(q) a + Chat(q, qd) qd + Ghat(q) + Fhat(qd)`` (N m)
``c.nominal.torque(a, v)``         the same with ``Chat(q, qd) v``
``c.nominal.gravity()``            ``Ghat(q)`` (N m)
``c.nominal.friction()``           ``Fhat(qd)`` (N m)
``c.nominal.solve(b)``             ``Mhat(q)^-1 b``
``c.nominal.regressor(v, a)``      ``Y(q, qd, v, a)``, joints x ``c.thetas`` (thesis eq. 5.1)
``c.nominal.theta[k]``             the model's base parameters (``for k in c.thetas``)
=================================  =========================================================

Inside a loop over ``c.joints`` (or ``c.thetas``), a local variable that is first assigned
there is one value per joint: read it as ``e[j]`` or ``e[0]`` elsewhere.  A variable first
assigned outside the loop is one number (a sum over joints, say).  Nothing in a law names
a joint by number, so a law runs unchanged on an arm with more joints.
"""

from __future__ import annotations
