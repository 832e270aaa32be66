"""One classical RK4 step of one arm under a held torque, for the compiled loop (numba).

The plant is ``qdd = accel(q, qd, u)`` (:func:`armlab.model.dynamics.accel`), integrated as
the first-order system ``(q, qd)`` with the classical fourth-order Runge-Kutta method
(Butcher, *Numerical Methods for ODEs*, 2016, eq. 235a).  Each stage needs the sines and
cosines of its angles.  Stage 1 takes those of the state, which the loop keeps beside it.
Stages 2-4 are at ``q + d`` with a small ``d`` (``h/2 qd``, ``h/2 qd_2``, ``h qd_3``):
:func:`armlab.numerics.fastmath.rotate` turns the state's sine and cosine by ``d`` at a
third of the cost of a new :func:`~armlab.numerics.fastmath.sincos`.  That is valid for
``|d| <= ROT_MAX`` (0.125 rad: a joint rate up to 0.25 / h, 2500 rad/s at h = 1e-4 s).

:func:`rk4_step` has two modes.  The fast one (:func:`rk4_step_fast`) always rotates
(branch-free, vectorised) and reports whether some ``|d|`` exceeded the bound.  The exact
one (:func:`rk4_step_exact`) takes a full sincos for each stage whose ``|d|`` exceeds it.
The loop runs every arm in the fast mode and repeats only the reported arms in the exact
one, so an arm's result is that of the exact mode whichever arms share its block.
"""

from __future__ import annotations

from numba import njit

from armlab.model.dynamics import accel, accel_ext, accel_frictionless
from armlab.numerics import inline_jit
from armlab.numerics.fastmath import ROT_MAX, rotate, sincos


@inline_jit
def _turn_fast(s, c, x, d):
    """``(sin, cos)`` of ``x + d`` (rad) from ``s, c`` of ``x``, for ``|d| <= ROT_MAX``."""
    return rotate(s, c, d)


@inline_jit
def _turn_exact(s, c, x, d):
    """:func:`_turn_fast`, or a full sincos of ``x + d`` where ``|d| > ROT_MAX``."""
    if abs(d) > ROT_MAX:
        return sincos(x + d)
    return rotate(s, c, d)


@inline_jit
def rk4_step(turn, acc, a1, a2, a3, g1, g2, b1, b2, fc1, fc2, x1, x2, v1, v2, s1, c1, s2, c2,
             u1, u2, da1, da2, dh1, dh2, dn1, dn2, h):  # fmt: skip
    """Advance one arm by ``h`` s.

    ``turn`` is ``_turn_fast`` or ``_turn_exact`` and ``acc`` is ``accel`` or
    ``accel_frictionless``: compile-time choices, so that the fast loop's code holds no
    sincos for the stages and, for arms without friction, no friction terms.  The others
    are the plant row (``PLANT_FIELDS``), the state ``q`` (rad), ``qd`` (rad/s),
    ``sin``/``cos`` of ``q``, the held torque ``u`` (N m) and the disturbance (N m) at
    ``t``, ``t + h/2`` and ``t + h`` (``da``, ``dh``, ``dn``).

    Returns
    -------
    (q1, q2, qd1, qd2, big)
        The new state and ``big`` = 1.0 when some stage increment exceeded ``ROT_MAX``
        (0.0 otherwise).
    """
    hh = 0.5 * h
    h6 = h / 6.0
    # stage 1
    k1a, k1b = acc(a1, a2, a3, g1, g2, b1, b2, fc1, fc2, c1, s2, c2, c1 * c2 - s1 * s2,
                     v1, v2, u1 + da1, u2 + da2)  # fmt: skip
    # stage 2: q + h/2 qd
    d1 = hh * v1
    d2 = hh * v2
    m1 = abs(d1)  # largest |d| of each joint over the stages
    m2 = abs(d2)
    p1 = v1 + hh * k1a
    p2 = v2 + hh * k1b
    S1, C1 = turn(s1, c1, x1, d1)
    S2, C2 = turn(s2, c2, x2, d2)
    k2a, k2b = acc(a1, a2, a3, g1, g2, b1, b2, fc1, fc2, C1, S2, C2, C1 * C2 - S1 * S2,
                     p1, p2, u1 + dh1, u2 + dh2)  # fmt: skip
    # stage 3: q + h/2 qd_2
    d1 = hh * p1
    d2 = hh * p2
    m1 = abs(d1) if abs(d1) > m1 else m1
    m2 = abs(d2) if abs(d2) > m2 else m2
    z1 = v1 + hh * k2a
    z2 = v2 + hh * k2b
    S1, C1 = turn(s1, c1, x1, d1)
    S2, C2 = turn(s2, c2, x2, d2)
    k3a, k3b = acc(a1, a2, a3, g1, g2, b1, b2, fc1, fc2, C1, S2, C2, C1 * C2 - S1 * S2,
                     z1, z2, u1 + dh1, u2 + dh2)  # fmt: skip
    # stage 4: q + h qd_3
    d1 = h * z1
    d2 = h * z2
    m1 = abs(d1) if abs(d1) > m1 else m1
    m2 = abs(d2) if abs(d2) > m2 else m2
    w1 = v1 + h * k3a
    w2 = v2 + h * k3b
    S1, C1 = turn(s1, c1, x1, d1)
    S2, C2 = turn(s2, c2, x2, d2)
    k4a, k4b = acc(a1, a2, a3, g1, g2, b1, b2, fc1, fc2, C1, S2, C2, C1 * C2 - S1 * S2,
                     w1, w2, u1 + dn1, u2 + dn2)  # fmt: skip
    big = 1.0 if (m1 > ROT_MAX or m2 > ROT_MAX) else 0.0
    return (
        x1 + h6 * (v1 + 2.0 * (p1 + z1) + w1),
        x2 + h6 * (v2 + 2.0 * (p2 + z2) + w2),
        v1 + h6 * (k1a + 2.0 * (k2a + k3a) + k4a),
        v2 + h6 * (k1b + 2.0 * (k2b + k3b) + k4b),
        big,
    )


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def rk4_step_exact(a1, a2, a3, g1, g2, b1, b2, fc1, fc2, x1, x2, v1, v2, s1, c1, s2, c2,
                   u1, u2, da1, da2, dh1, dh2, dn1, dn2, h):  # fmt: skip
    """:func:`rk4_step` in exact mode, compiled once (not into every law's loop: it runs
    only for the arms the fast mode reports)."""
    return rk4_step(_turn_exact, accel, a1, a2, a3, g1, g2, b1, b2, fc1, fc2, x1, x2, v1, v2,
                    s1, c1, s2, c2, u1, u2, da1, da2, dh1, dh2, dn1, dn2, h)  # fmt: skip


@inline_jit
def rk4_step_fast(a1, a2, a3, g1, g2, b1, b2, fc1, fc2, x1, x2, v1, v2, s1, c1, s2, c2,
                  u1, u2, da1, da2, dh1, dh2, dn1, dn2, h):  # fmt: skip
    """:func:`rk4_step` in fast mode (inlined into the loop, where it vectorises)."""
    return rk4_step(_turn_fast, accel, a1, a2, a3, g1, g2, b1, b2, fc1, fc2, x1, x2, v1, v2,
                    s1, c1, s2, c2, u1, u2, da1, da2, dh1, dh2, dn1, dn2, h)  # fmt: skip


@inline_jit
def rk4_step_fast_rigid(a1, a2, a3, g1, g2, b1, b2, fc1, fc2, x1, x2, v1, v2, s1, c1, s2, c2,
                        u1, u2, da1, da2, dh1, dh2, dn1, dn2, h):  # fmt: skip
    """:func:`rk4_step_fast` for an arm without friction: the same numbers (``u - 0 qd`` is
    ``u``), fewer operations."""
    return rk4_step(_turn_fast, accel_frictionless, a1, a2, a3, g1, g2, b1, b2, fc1, fc2,
                    x1, x2, v1, v2, s1, c1, s2, c2, u1, u2, da1, da2, dh1, dh2, dn1, dn2,
                    h)  # fmt: skip


# ---- the extended plant (the loop's UNMODELLED variant) ----------------------------------
@inline_jit
def _act(dyn, c0, c1, c2, c3, c4, c5, c6, c7, u, za, zb, qd):
    """Actuator of one joint at one stage: ``(tau_a, za', zb')`` (model in
    :mod:`armlab.model.unmodelled`: ``za' = c0 u + c1 za + c2 zb + c3 qd``,
    ``zb' = c4 u + c5 za + c6 zb``; the torque is ``c7 za``, or ``u`` itself when the
    model is ``none`` (``dyn = 0``), so that the arm then sees the command bit for bit)."""
    tq = c7 * za if dyn != 0.0 else u
    return tq, c0 * u + c1 * za + c2 * zb + c3 * qd, c4 * u + c5 * za + c6 * zb


@inline_jit
def rk4_step_ext(turn, acc, pl, fr, x, z, ca, cb, u, d, h):
    """:func:`rk4_step` of the arm with its actuators: one RK4 step of ``h`` s of the state
    ``(q, qd, za, zb)``, with :func:`armlab.model.dynamics.accel_ext` (or its form ``acc``).

    ``turn`` is as in :func:`rk4_step`; ``acc`` is ``accel_ext``, or ``accel_ext_coulomb``
    for arms without Stribeck friction and regularised sign (compile-time choices).  The
    other arguments are tuples (a call of more than 30 arguments is one that numba cannot
    inline): ``pl`` the plant row (``PLANT_FIELDS``); ``fr`` the Stribeck rows
    ``(fs1, fs2, 1/vs1, 1/vs2, 1/eps1, 1/eps2)`` (``1/eps`` 0 for none) and the rotor
    inertia ``(jr1, jr2)``; ``x`` the
    state ``(q1, q2, qd1, qd2)`` and ``(sin q1, cos q1, sin q2, cos q2)``; ``z`` the
    actuator state ``(za1, zb1, za2, zb2)``; ``ca``, ``cb`` the actuator rows of joint 1,
    2 (``dynamic, c0 .. c7``); ``u`` the actuator input (N m, the rate-limited command) at
    ``t``, ``t + h/2`` and ``t + h`` of joint 1 then 2; ``d`` the disturbance as in
    :func:`rk4_step`.  With the model ``none`` and no Stribeck, regularisation or rotor
    inertia it gives :func:`rk4_step`'s numbers for ``(q, qd)`` bit for bit.

    Returns
    -------
    (q1, q2, qd1, qd2, za1, zb1, za2, zb2, big)
    """
    a1, a2, a3, g1, g2, b1, b2, fc1, fc2 = pl
    fs1, fs2, iv1, iv2, ie1, ie2, jr1, jr2 = fr
    x1, x2, v1, v2, s1, c1, s2, c2 = x
    za1, zb1, za2, zb2 = z
    e1, p01, p11, p21, p31, p41, p51, p61, p71 = ca
    e2, p02, p12, p22, p32, p42, p52, p62, p72 = cb
    ua1, uh1, un1, ua2, uh2, un2 = u
    da1, da2, dh1, dh2, dn1, dn2 = d
    hh = 0.5 * h
    h6 = h / 6.0
    # stage 1
    t1, ka1, kb1 = _act(e1, p01, p11, p21, p31, p41, p51, p61, p71, ua1, za1, zb1, v1)
    t2, ka2, kb2 = _act(e2, p02, p12, p22, p32, p42, p52, p62, p72, ua2, za2, zb2, v2)
    k1a, k1b = acc(a1, a2, a3, g1, g2, b1, b2, fc1, fc2, fs1, fs2, iv1, iv2, ie1, ie2,
                         jr1, jr2, c1, s2, c2, c1 * c2 - s1 * s2, v1, v2, t1 + da1,
                         t2 + da2)  # fmt: skip
    # stage 2: q + h/2 qd
    d1 = hh * v1
    d2 = hh * v2
    m1 = abs(d1)
    m2 = abs(d2)
    p1 = v1 + hh * k1a
    p2 = v2 + hh * k1b
    qa1 = za1 + hh * ka1
    qb1 = zb1 + hh * kb1
    qa2 = za2 + hh * ka2
    qb2 = zb2 + hh * kb2
    S1, C1 = turn(s1, c1, x1, d1)
    S2, C2 = turn(s2, c2, x2, d2)
    t1, la1, lb1 = _act(e1, p01, p11, p21, p31, p41, p51, p61, p71, uh1, qa1, qb1, p1)
    t2, la2, lb2 = _act(e2, p02, p12, p22, p32, p42, p52, p62, p72, uh2, qa2, qb2, p2)
    k2a, k2b = acc(a1, a2, a3, g1, g2, b1, b2, fc1, fc2, fs1, fs2, iv1, iv2, ie1, ie2,
                         jr1, jr2, C1, S2, C2, C1 * C2 - S1 * S2, p1, p2, t1 + dh1,
                         t2 + dh2)  # fmt: skip
    # stage 3: q + h/2 qd_2
    d1 = hh * p1
    d2 = hh * p2
    m1 = abs(d1) if abs(d1) > m1 else m1
    m2 = abs(d2) if abs(d2) > m2 else m2
    z1 = v1 + hh * k2a
    z2 = v2 + hh * k2b
    ra1 = za1 + hh * la1
    rb1 = zb1 + hh * lb1
    ra2 = za2 + hh * la2
    rb2 = zb2 + hh * lb2
    S1, C1 = turn(s1, c1, x1, d1)
    S2, C2 = turn(s2, c2, x2, d2)
    t1, na1, nb1 = _act(e1, p01, p11, p21, p31, p41, p51, p61, p71, uh1, ra1, rb1, z1)
    t2, na2, nb2 = _act(e2, p02, p12, p22, p32, p42, p52, p62, p72, uh2, ra2, rb2, z2)
    k3a, k3b = acc(a1, a2, a3, g1, g2, b1, b2, fc1, fc2, fs1, fs2, iv1, iv2, ie1, ie2,
                         jr1, jr2, C1, S2, C2, C1 * C2 - S1 * S2, z1, z2, t1 + dh1,
                         t2 + dh2)  # fmt: skip
    # stage 4: q + h qd_3
    d1 = h * z1
    d2 = h * z2
    m1 = abs(d1) if abs(d1) > m1 else m1
    m2 = abs(d2) if abs(d2) > m2 else m2
    w1 = v1 + h * k3a
    w2 = v2 + h * k3b
    sa1 = za1 + h * na1
    sb1 = zb1 + h * nb1
    sa2 = za2 + h * na2
    sb2 = zb2 + h * nb2
    S1, C1 = turn(s1, c1, x1, d1)
    S2, C2 = turn(s2, c2, x2, d2)
    t1, oa1, ob1 = _act(e1, p01, p11, p21, p31, p41, p51, p61, p71, un1, sa1, sb1, w1)
    t2, oa2, ob2 = _act(e2, p02, p12, p22, p32, p42, p52, p62, p72, un2, sa2, sb2, w2)
    k4a, k4b = acc(a1, a2, a3, g1, g2, b1, b2, fc1, fc2, fs1, fs2, iv1, iv2, ie1, ie2,
                         jr1, jr2, C1, S2, C2, C1 * C2 - S1 * S2, w1, w2, t1 + dn1,
                         t2 + dn2)  # fmt: skip
    big = 1.0 if (m1 > ROT_MAX or m2 > ROT_MAX) else 0.0
    return (
        x1 + h6 * (v1 + 2.0 * (p1 + z1) + w1),
        x2 + h6 * (v2 + 2.0 * (p2 + z2) + w2),
        v1 + h6 * (k1a + 2.0 * (k2a + k3a) + k4a),
        v2 + h6 * (k1b + 2.0 * (k2b + k3b) + k4b),
        za1 + h6 * (ka1 + 2.0 * (la1 + na1) + oa1),
        zb1 + h6 * (kb1 + 2.0 * (lb1 + nb1) + ob1),
        za2 + h6 * (ka2 + 2.0 * (la2 + na2) + oa2),
        zb2 + h6 * (kb2 + 2.0 * (lb2 + nb2) + ob2),
        big,
    )


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def rk4_step_ext_exact(pl, fr, x, z, ca, cb, u, d, h):
    """:func:`rk4_step_ext` in exact mode, compiled once (the reported arms only)."""
    return rk4_step_ext(_turn_exact, accel_ext, pl, fr, x, z, ca, cb, u, d, h)


@inline_jit
def ramp(u0: float, target: float, lim: float) -> float:
    """The rate-limited command after a time ``dt``: ``u0`` moved towards ``target`` by at
    most ``lim = rate dt`` (N m); ``target`` itself, bit for bit, once within reach (so
    an infinite rate gives the command unchanged)."""
    x = target - u0
    y = u0 + (lim if x > lim else (-lim if x < -lim else x))
    return target if abs(x) <= lim else y
