"""Tests of armlab.model.TwoLinkArm against independent references and invariants."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import sympy as sp

from armlab.errors import ParameterError, WorkspaceError
from armlab.model import TwoLinkArm

THESIS = TwoLinkArm()
GENERAL = TwoLinkArm(
    m1=1.3, m2=0.9, l1=0.9, l2=0.6, lc1=0.4, lc2=0.25, I1=0.07, I2=0.03, payload=0.35, g=9.81
)
FRICTION = GENERAL.with_changes(b1=0.3, b2=0.2, fc1=0.5, fc2=0.25)
ARMS = {"thesis": THESIS, "general": GENERAL, "friction": FRICTION}


def random_states(rng: np.random.Generator, n: int) -> tuple[np.ndarray, ...]:
    q = rng.uniform(-np.pi, np.pi, (n, 2))
    qd = rng.uniform(-3.0, 3.0, (n, 2))
    qdd = rng.uniform(-5.0, 5.0, (n, 2))
    return q, qd, qdd


def matvec(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.einsum("...ij,...j->...i", m, v)


# --------------------------------------------------------------------------- sympy reference


@pytest.fixture(scope="module")
def lagrange():
    """M, C, G and the Euler-Lagrange torque derived symbolically from the Lagrangian."""
    q1, q2, qd1, qd2, qdd1, qdd2 = sp.symbols("q1 q2 qd1 qd2 qdd1 qdd2", real=True)
    m1, m2, l1, l2, lc1, lc2, i1, i2, mp, g = sp.symbols(
        "m1 m2 l1 l2 lc1 lc2 I1 I2 mp g", positive=True
    )
    q, qd, qdd = [q1, q2], [qd1, qd2], [qdd1, qdd2]

    def velocity(p):
        return [sum(sp.diff(c, qi) * qdi for qi, qdi in zip(q, qd, strict=True)) for c in p]

    com1 = [lc1 * sp.cos(q1), lc1 * sp.sin(q1)]
    elbow = [l1 * sp.cos(q1), l1 * sp.sin(q1)]
    com2 = [elbow[0] + lc2 * sp.cos(q1 + q2), elbow[1] + lc2 * sp.sin(q1 + q2)]
    tip = [elbow[0] + l2 * sp.cos(q1 + q2), elbow[1] + l2 * sp.sin(q1 + q2)]
    kinetic = sp.Rational(1, 2) * (
        m1 * sum(v**2 for v in velocity(com1))
        + m2 * sum(v**2 for v in velocity(com2))
        + mp * sum(v**2 for v in velocity(tip))
        + i1 * qd1**2
        + i2 * (qd1 + qd2) ** 2
    )
    potential = g * (m1 * com1[1] + m2 * com2[1] + mp * tip[1])
    lag = kinetic - potential

    # Euler-Lagrange: d/dt dL/dqd - dL/dq, time derivative by the chain rule.
    tau = []
    for k in range(2):
        p = sp.diff(lag, qd[k])
        dp = sum(sp.diff(p, q[j]) * qd[j] + sp.diff(p, qd[j]) * qdd[j] for j in range(2))
        tau.append(dp - sp.diff(lag, q[k]))

    mass = sp.Matrix(2, 2, lambda i, j: sp.diff(kinetic, qd[i], qd[j]))
    grav = sp.Matrix([sp.diff(potential, qi) for qi in q])
    cor = sp.zeros(2, 2)
    for k in range(2):
        for j in range(2):
            cor[k, j] = sum(
                sp.Rational(1, 2)
                * (
                    sp.diff(mass[k, j], q[i])
                    + sp.diff(mass[k, i], q[j])
                    - sp.diff(mass[i, j], q[k])
                )
                * qd[i]
                for i in range(2)
            )
    args = [q1, q2, qd1, qd2, qdd1, qdd2, m1, m2, l1, l2, lc1, lc2, i1, i2, mp, g]
    return {
        "M": sp.lambdify(args, mass, "numpy"),
        "C": sp.lambdify(args, cor, "numpy"),
        "G": sp.lambdify(args, grav, "numpy"),
        "tau": sp.lambdify(args, tau, "numpy"),
        "T": sp.lambdify(args, kinetic, "numpy"),
        "V": sp.lambdify(args, potential, "numpy"),
    }


def sym_eval(fn, arm: TwoLinkArm, q, qd, qdd) -> np.ndarray:
    p = (arm.m1, arm.m2, arm.l1, arm.l2, arm.lc1, arm.lc2, arm.I1, arm.I2, arm.payload, arm.g)
    return np.array(fn(*q, *qd, *qdd, *p), dtype=float)


@pytest.mark.parametrize("arm", [THESIS, GENERAL], ids=["thesis", "general"])
def test_dynamics_match_lagrangian_derivation(lagrange, arm):
    rng = np.random.default_rng(1)
    q, qd, qdd = random_states(rng, 20)
    m, c, g = arm.mass_matrix(q), arm.coriolis_matrix(q, qd), arm.gravity(q)
    tau = arm.inverse_dynamics(q, qd, qdd)
    kin, pot = arm.energy(q, qd)
    for k in range(len(q)):
        args = (q[k], qd[k], qdd[k])
        np.testing.assert_allclose(m[k], sym_eval(lagrange["M"], arm, *args), rtol=1e-12)
        np.testing.assert_allclose(
            c[k], sym_eval(lagrange["C"], arm, *args), rtol=1e-12, atol=1e-12
        )
        np.testing.assert_allclose(
            g[k], sym_eval(lagrange["G"], arm, *args).ravel(), rtol=1e-12, atol=1e-12
        )
        np.testing.assert_allclose(tau[k], sym_eval(lagrange["tau"], arm, *args), rtol=1e-11)
        np.testing.assert_allclose(kin[k], sym_eval(lagrange["T"], arm, *args), rtol=1e-12)
        np.testing.assert_allclose(
            pot[k], sym_eval(lagrange["V"], arm, *args), rtol=1e-12, atol=1e-12
        )


def test_thesis_matrices_match_the_model_page():
    """The tip-mass model is exactly docs/model.md section 1 (thesis 3.20 with erratum 1)."""
    m1, m2, l1, l2, g = 0.7, 0.5, 1.0, 0.8, 9.8
    q = np.array([0.3, -1.1])
    qd = np.array([0.7, -0.4])
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    m = [
        [(m1 + m2) * l1**2 + m2 * l2**2 + 2 * m2 * l1 * l2 * c2, m2 * l2**2 + m2 * l1 * l2 * c2],
        [m2 * l2**2 + m2 * l1 * l2 * c2, m2 * l2**2],
    ]
    h = m2 * l1 * l2 * s2
    c = [[-h * qd[1], -h * (qd[0] + qd[1])], [h * qd[0], 0.0]]
    gv = [
        g * ((m1 + m2) * l1 * np.cos(q[0]) + m2 * l2 * np.cos(q[0] + q[1])),
        g * m2 * l2 * np.cos(q[0] + q[1]),
    ]
    np.testing.assert_allclose(THESIS.mass_matrix(q), m, rtol=1e-14)
    np.testing.assert_allclose(THESIS.coriolis_matrix(q, qd), c, rtol=1e-14)
    np.testing.assert_allclose(THESIS.gravity(q), gv, rtol=1e-14)
    np.testing.assert_allclose(
        THESIS.parameters(),
        [(m1 + m2) * l1**2, m2 * l2**2, m2 * l1 * l2, (m1 + m2) * l1, m2 * l2],
        rtol=1e-14,
    )


# --------------------------------------------------------------------------- invariants


@pytest.mark.parametrize("arm", ARMS.values(), ids=ARMS.keys())
def test_mass_matrix_symmetric_positive_definite(arm):
    q = np.random.default_rng(2).uniform(-np.pi, np.pi, (200, 2))
    m = arm.mass_matrix(q)
    np.testing.assert_array_equal(m, np.swapaxes(m, -1, -2))
    assert np.all(np.linalg.eigvalsh(m) > 0)


@pytest.mark.parametrize("arm", ARMS.values(), ids=ARMS.keys())
def test_mdot_minus_2c_is_skew(arm):
    rng = np.random.default_rng(3)
    q, qd, _ = random_states(rng, 50)
    eps = 1e-6
    mdot = (arm.mass_matrix(q + eps * qd) - arm.mass_matrix(q - eps * qd)) / (2 * eps)
    n = mdot - 2 * arm.coriolis_matrix(q, qd)
    np.testing.assert_allclose(n + np.swapaxes(n, -1, -2), 0.0, atol=1e-7)
    # and the skew part is not trivially zero
    assert np.max(np.abs(n)) > 0.1


@pytest.mark.parametrize("arm", ARMS.values(), ids=ARMS.keys())
def test_forward_and_inverse_dynamics_invert_each_other(arm):
    rng = np.random.default_rng(4)
    q, qd, qdd = random_states(rng, 100)
    tau = arm.inverse_dynamics(q, qd, qdd)
    np.testing.assert_allclose(arm.forward_dynamics(q, qd, tau), qdd, rtol=1e-10, atol=1e-10)
    tau2 = rng.uniform(-20, 20, (100, 2))
    np.testing.assert_allclose(
        arm.inverse_dynamics(q, qd, arm.forward_dynamics(q, qd, tau2)), tau2, rtol=1e-10
    )


def test_friction_terms():
    qd = np.array([[0.5, -2.0], [0.0, 0.0], [-1.0, 3.0]])
    expected = np.array(
        [[0.3 * 0.5 + 0.5, 0.2 * -2.0 - 0.25], [0.0, 0.0], [-0.3 - 0.5, 0.6 + 0.25]]
    )
    np.testing.assert_allclose(FRICTION.friction(qd), expected, rtol=1e-14)
    q = np.array([0.2, 0.4])
    diff = FRICTION.inverse_dynamics(q, qd, 0 * qd) - GENERAL.inverse_dynamics(q, qd, 0 * qd)
    np.testing.assert_allclose(diff, expected, rtol=1e-12, atol=1e-14)


# --------------------------------------------------------------------------- integration


def rk4(arm: TwoLinkArm, q, qd, dt: float, steps: int):
    """Classical RK4 of the passive arm (tau = 0); returns the final state and the largest
    joint-angle excursion from the start seen on the way, per batch element."""
    zero = np.zeros_like(q)
    q0 = q
    excursion = np.zeros(q.shape[:-1])

    def f(x, v):
        return v, arm.forward_dynamics(x, v, zero)

    for _ in range(steps):
        k1q, k1v = f(q, qd)
        k2q, k2v = f(q + 0.5 * dt * k1q, qd + 0.5 * dt * k1v)
        k3q, k3v = f(q + 0.5 * dt * k2q, qd + 0.5 * dt * k2v)
        k4q, k4v = f(q + dt * k3q, qd + dt * k3v)
        q = q + dt / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
        qd = qd + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        excursion = np.maximum(excursion, np.max(np.abs(q - q0), axis=-1))
    return q, qd, excursion


Q0 = np.array([[0.4, 1.0], [-1.2, -0.5], [2.0, 2.5]])
QD0 = np.array([[0.5, -1.0], [1.5, 0.3], [-0.8, 2.0]])
# swings of moderate speed (released from rest, and two with initial rates) for the 5 s
# energy check; the fast states above tumble over the top and have larger RK4 error
QE = np.array([[0.3, -1.0], [-1.2, -0.5], [-0.5, 1.2]])
QDE = np.array([[0.0, 0.0], [1.5, 0.3], [1.0, -1.0]])


@pytest.mark.parametrize("arm", [THESIS, GENERAL], ids=["thesis", "general"])
def test_passive_arm_conserves_energy(arm):
    kin0, pot0 = arm.energy(QE, QDE)
    q, qd, excursion = rk4(arm, QE, QDE, 1e-3, 5000)
    e1 = sum(arm.energy(q, qd))
    # the motion is non-trivial: each arm swings far from where it started
    assert np.all(excursion > 1.0)
    # drift relative to the energy scale |T0| + |V0| (E0 itself may be near zero)
    drift = np.abs(e1 - (kin0 + pot0)) / (np.abs(kin0) + np.abs(pot0))
    assert np.all(drift < 1e-8)


def test_friction_dissipates_energy():
    e0 = sum(FRICTION.energy(Q0, QD0))
    q, qd, _ = rk4(FRICTION, Q0, QD0, 1e-3, 500)
    assert np.all(sum(FRICTION.energy(q, qd)) < e0)


def test_rk4_observed_order():
    t_end = 0.5
    ref_q, ref_qd, _ = rk4(GENERAL, Q0, QD0, t_end / 4000, 4000)
    dts = np.array([t_end / 20, t_end / 40, t_end / 80, t_end / 160])
    errors = []
    for dt in dts:
        q, qd, _ = rk4(GENERAL, Q0, QD0, float(dt), round(t_end / dt))
        errors.append(np.max(np.abs(np.concatenate([q - ref_q, qd - ref_qd]))))
    slope = np.polyfit(np.log(dts), np.log(errors), 1)[0]
    assert 3.7 < slope < 4.3


# --------------------------------------------------------------------------- kinematics


def test_forward_kinematics_formula():
    q = np.array([0.3, 0.9])
    elbow, tip = GENERAL.forward_kinematics(q)
    np.testing.assert_allclose(elbow, [0.9 * np.cos(0.3), 0.9 * np.sin(0.3)], rtol=1e-15)
    np.testing.assert_allclose(
        tip, [0.9 * np.cos(0.3) + 0.6 * np.cos(1.2), 0.9 * np.sin(0.3) + 0.6 * np.sin(1.2)]
    )


def wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


@pytest.mark.parametrize("arm", [THESIS, GENERAL], ids=["thesis", "general"])
@pytest.mark.parametrize("elbow, sign", [("down", 1.0), ("up", -1.0)])
def test_inverse_kinematics_recovers_angles(arm, elbow, sign):
    rng = np.random.default_rng(5)
    q = np.stack(
        [rng.uniform(-np.pi, np.pi, 100), sign * rng.uniform(0.05, np.pi - 0.05, 100)], axis=-1
    )
    _, tip = arm.forward_kinematics(q)
    q_ik = arm.inverse_kinematics(tip[:, 0], tip[:, 1], elbow=elbow)
    assert q_ik.shape == (100, 2)
    assert np.all(sign * q_ik[:, 1] >= 0)
    np.testing.assert_allclose(wrap(q_ik - q), 0.0, atol=1e-9)


def test_inverse_kinematics_elbows_reach_same_point():
    x, y = 0.7, 0.9
    down = THESIS.inverse_kinematics(x, y, elbow="down")
    up = THESIS.inverse_kinematics(x, y, elbow="up")
    assert down[1] > 0 > up[1]
    for q in (down, up):
        np.testing.assert_allclose(THESIS.forward_kinematics(q)[1], [x, y], atol=1e-12)
    # elbow "down": the elbow lies below the line from the base to the target
    elbow_down = THESIS.forward_kinematics(down)[0]
    elbow_up = THESIS.forward_kinematics(up)[0]
    cross = lambda p: x * p[1] - y * p[0]  # noqa: E731
    assert cross(elbow_down) < 0 < cross(elbow_up)


def test_inverse_kinematics_boundary_is_clipped():
    q = THESIS.inverse_kinematics(1.8 * (1 + 1e-14), 0.0)
    np.testing.assert_allclose(q, [0.0, 0.0], atol=1e-6)
    q = THESIS.inverse_kinematics(0.2, 0.0)
    np.testing.assert_allclose(np.abs(q[1]), np.pi, atol=1e-6)
    # just beyond the tolerance is unreachable, on both rims
    with pytest.raises(WorkspaceError):
        THESIS.inverse_kinematics(1.8 * (1 + 1e-9), 0.0)
    with pytest.raises(WorkspaceError):
        THESIS.inverse_kinematics(0.2 * (1 - 1e-9), 0.0)


@pytest.mark.parametrize("x, y", [(2.0, 0.0), (0.1, 0.05), (0.0, -1.81)])
def test_inverse_kinematics_unreachable(x, y):
    with pytest.raises(WorkspaceError, match=r"outside the workspace.*\[0\.2.*, 1\.8\]"):
        THESIS.inverse_kinematics(x, y)
    with pytest.raises(WorkspaceError, match=rf"\({x!r}, {y!r}\)"):
        THESIS.inverse_kinematics(np.array([1.0, x]), np.array([0.5, y]))


def test_inverse_kinematics_bad_arguments():
    with pytest.raises(ParameterError, match="`elbow`.*'left'"):
        THESIS.inverse_kinematics(1.0, 0.5, elbow="left")
    with pytest.raises(ParameterError, match="`x`"):
        THESIS.inverse_kinematics(np.nan, 0.5)


@pytest.mark.parametrize("arm", [THESIS, GENERAL], ids=["thesis", "general"])
def test_jacobian_matches_finite_differences(arm):
    rng = np.random.default_rng(6)
    q, qd, _ = random_states(rng, 30)
    eps = 1e-6
    jac = arm.jacobian(q)
    for j in range(2):
        dq = np.zeros(2)
        dq[j] = eps
        fd = (arm.forward_kinematics(q + dq)[1] - arm.forward_kinematics(q - dq)[1]) / (2 * eps)
        np.testing.assert_allclose(jac[..., :, j], fd, atol=1e-8)
    fd_dot = (arm.jacobian(q + eps * qd) - arm.jacobian(q - eps * qd)) / (2 * eps)
    np.testing.assert_allclose(arm.jacobian_dot(q, qd), fd_dot, atol=1e-7)


def test_cartesian_acceleration_from_jacobians():
    """Tip acceleration J qdd + Jdot qd equals the second derivative of FK along a path."""
    t, h = 0.4, 1e-4

    def path(s):
        return np.array([0.3 + np.sin(2 * s), -0.5 + s**2])

    qd = np.array([2 * np.cos(2 * t), 2 * t])
    qdd = np.array([-4 * np.sin(2 * t), 2.0])
    tips = [GENERAL.forward_kinematics(path(t + k * h))[1] for k in (-1, 0, 1)]
    fd = (tips[0] - 2 * tips[1] + tips[2]) / h**2
    q = path(t)
    acc = matvec(GENERAL.jacobian(q), qdd) + matvec(GENERAL.jacobian_dot(q, qd), qd)
    np.testing.assert_allclose(acc, fd, atol=1e-5)


# --------------------------------------------------------------------------- regressor


REGRESSOR_ARMS = [
    THESIS,
    GENERAL,
    TwoLinkArm(m1=2.0, m2=0.1, l1=0.3, l2=1.5, lc2=0.0, I2=0.01),
    TwoLinkArm(m1=0.2, m2=3.0, l1=2.0, l2=0.5, lc1=0.0, I1=0.5, payload=1.0),
]


@pytest.mark.parametrize("arm", REGRESSOR_ARMS)
def test_regressor_identity(arm):
    rng = np.random.default_rng(7)
    q, qd, a = random_states(rng, 50)
    v = rng.uniform(-3, 3, (50, 2))
    y = arm.regressor(q, qd, v, a)
    assert y.shape == (50, 2, 5)
    expected = (
        matvec(arm.mass_matrix(q), a) + matvec(arm.coriolis_matrix(q, qd), v) + arm.gravity(q)
    )
    np.testing.assert_allclose(y @ arm.parameters(), expected, rtol=1e-12, atol=1e-12)
    # with v = qd and a = qdd it is the frictionless inverse dynamics
    np.testing.assert_allclose(
        arm.regressor(q, qd, qd, a) @ arm.parameters(),
        arm.inverse_dynamics(q, qd, a) - arm.friction(qd),
        rtol=1e-12,
        atol=1e-12,
    )


def test_regressor_does_not_depend_on_parameters():
    """Y from one arm times phi of another arm gives the other arm's dynamics."""
    rng = np.random.default_rng(8)
    q, qd, a = random_states(rng, 20)
    v = rng.uniform(-3, 3, (20, 2))
    other = GENERAL.with_changes(g=THESIS.g)
    expected = (
        matvec(other.mass_matrix(q), a) + matvec(other.coriolis_matrix(q, qd), v) + other.gravity(q)
    )
    np.testing.assert_allclose(
        THESIS.regressor(q, qd, v, a) @ other.parameters(), expected, rtol=1e-12, atol=1e-12
    )


# --------------------------------------------------------------------------- parameters


@pytest.mark.parametrize(
    "kwargs, pattern",
    [
        ({"m1": -1}, r"`m1` must be > 0, got -1"),
        ({"m2": 0.0}, r"`m2` must be > 0, got 0\.0"),
        ({"l2": 0}, r"`l2` must be > 0, got 0"),
        ({"m1": float("nan")}, r"`m1` must be finite, got nan"),
        ({"l1": float("inf")}, r"`l1` must be finite, got inf"),
        ({"g": -9.8}, r"`g` must be > 0"),
        ({"lc1": 1.5}, r"`lc1` must be in \[0, l1\] = \[0, 1\.0\], got 1\.5"),
        ({"lc2": -0.1}, r"`lc2` must be >= 0, got -0\.1"),
        ({"I1": -0.1}, r"`I1` must be >= 0"),
        ({"payload": -1.0}, r"`payload` must be >= 0"),
        ({"b2": float("nan")}, r"`b2` must be finite"),
        ({"fc1": -0.5}, r"`fc1` must be >= 0"),
        ({"m2": "heavy"}, r"`m2` must be a number, got 'heavy'"),
        ({"l1": True}, r"`l1` must be a number, got True"),
        ({"m1": None}, r"`m1` must be a number, got None"),
    ],
)
def test_bad_parameters_are_rejected(kwargs, pattern):
    with pytest.raises(ParameterError, match=pattern):
        TwoLinkArm(**kwargs)


def test_singular_mass_matrix_is_rejected():
    # massless link 1 carrying one point mass: M singular with the arm stretched
    with pytest.raises(ParameterError, match="singular.*`lc1`"):
        TwoLinkArm(lc1=0.0)
    # an inertia on link 1 makes it regular again
    TwoLinkArm(lc1=0.0, I1=0.01)
    with pytest.raises(ParameterError, match="singular"):
        TwoLinkArm(lc2=0.0)


def test_fields_are_resolved_and_frozen():
    arm = TwoLinkArm(m1=1, l2=0.5)
    assert arm.lc1 == 1.0 and arm.lc2 == 0.5
    assert isinstance(arm.m1, float)
    with pytest.raises(dataclasses.FrozenInstanceError):
        arm.m1 = 2.0  # type: ignore[misc]
    with pytest.raises(TypeError):
        TwoLinkArm(0.7, 0.5)  # type: ignore[misc]
    assert TwoLinkArm() == THESIS and hash(TwoLinkArm()) == hash(THESIS)
    assert THESIS.reach == pytest.approx((0.2, 1.8))


def test_with_changes():
    arm = THESIS.with_changes(m1=1.2)
    assert arm.m1 == 1.2 and THESIS.m1 == 0.7
    assert arm.m2 == THESIS.m2
    # a tip mass stays at the tip when the length changes
    shorter = THESIS.with_changes(l1=0.5)
    assert shorter.lc1 == 0.5
    assert GENERAL.with_changes(l1=2.0).lc1 == GENERAL.lc1
    with pytest.raises(ParameterError, match="`m2` must be > 0"):
        THESIS.with_changes(m2=-1.0)
    with pytest.raises(TypeError):
        THESIS.with_changes(mass=1.0)


def test_perturbed_is_reproducible_and_positive():
    a = GENERAL.perturbed(np.random.default_rng(42), 0.2)
    b = GENERAL.perturbed(np.random.default_rng(42), 0.2)
    c = GENERAL.perturbed(np.random.default_rng(43), 0.2)
    assert a == b and a != c
    assert a.m1 != GENERAL.m1 and a.m2 != GENERAL.m2 and a.payload != GENERAL.payload
    assert a.I1 / GENERAL.I1 == pytest.approx(a.m1 / GENERAL.m1)
    assert (a.l1, a.l2, a.lc1, a.lc2) == (GENERAL.l1, GENERAL.l2, GENERAL.lc1, GENERAL.lc2)
    assert GENERAL.perturbed(np.random.default_rng(0), 0.0) == GENERAL
    rng = np.random.default_rng(1)
    floor = 0
    for _ in range(50):
        big = THESIS.perturbed(rng, 5.0)
        assert big.m1 > 0 and big.m2 > 0
        floor += big.m1 == pytest.approx(1e-3 * THESIS.m1, rel=1e-12)
    assert floor > 0  # factors below 1e-3 are clipped to 1e-3, not reflected
    factors = np.array(
        [THESIS.perturbed(rng, 0.1).m1 / THESIS.m1 for _ in range(2000)]
    )  # mean 1, std 0.1
    assert abs(factors.mean() - 1) < 0.01 and abs(factors.std() - 0.1) < 0.01
    with pytest.raises(ParameterError, match="`rel_std`"):
        THESIS.perturbed(rng, -0.1)
    with pytest.raises(TypeError, match="`rng`"):
        THESIS.perturbed(42, 0.1)  # type: ignore[arg-type]


# --------------------------------------------------------------------------- shapes


def test_batch_shapes_and_broadcasting():
    rng = np.random.default_rng(9)
    q = rng.uniform(-1, 1, (3, 4, 2))
    qd = rng.uniform(-1, 1, (3, 4, 2))
    arm = FRICTION
    assert arm.mass_matrix(q).shape == (3, 4, 2, 2)
    assert arm.coriolis_matrix(q, qd).shape == (3, 4, 2, 2)
    assert arm.gravity(q).shape == (3, 4, 2)
    assert arm.friction(qd).shape == (3, 4, 2)
    assert arm.inverse_dynamics(q, qd, qd).shape == (3, 4, 2)
    assert arm.forward_dynamics(q, qd, qd).shape == (3, 4, 2)
    assert arm.regressor(q, qd, qd, qd).shape == (3, 4, 2, 5)
    assert arm.jacobian(q).shape == (3, 4, 2, 2)
    assert arm.jacobian_dot(q, qd).shape == (3, 4, 2, 2)
    kin, pot = arm.energy(q, qd)
    assert kin.shape == pot.shape == (3, 4)
    elbow, tip = arm.forward_kinematics(q)
    assert elbow.shape == tip.shape == (3, 4, 2)
    assert arm.inverse_kinematics(tip[..., 0], tip[..., 1]).shape == (3, 4, 2)
    # batched results equal the element-wise ones
    np.testing.assert_allclose(arm.mass_matrix(q)[2, 1], arm.mass_matrix(q[2, 1]))
    np.testing.assert_allclose(
        arm.forward_dynamics(q, qd, qd)[1, 3], arm.forward_dynamics(q[1, 3], qd[1, 3], qd[1, 3])
    )
    # broadcasting: one velocity for all configurations
    assert arm.coriolis_matrix(q, qd[0, 0]).shape == (3, 4, 2, 2)
    assert arm.inverse_dynamics(q, np.zeros(2), np.zeros(2)).shape == (3, 4, 2)
    # single states give plain arrays
    kin1, pot1 = arm.energy([0.1, 0.2], [0.3, 0.4])
    assert isinstance(kin1, np.ndarray) and kin1.shape == ()
    assert arm.mass_matrix([0.1, 0.2]).shape == (2, 2)


def test_joint_axis_must_have_length_two():
    with pytest.raises(ParameterError, match=r"`q` must have a last \(joint\) axis of length 2"):
        THESIS.mass_matrix(np.zeros((4, 3)))
    with pytest.raises(ParameterError, match="`qd`"):
        THESIS.coriolis_matrix(np.zeros(2), 1.0)
