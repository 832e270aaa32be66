"""Tests of the joint references in :mod:`armlab.trajectory`."""

from __future__ import annotations

import json
import pickle
from types import SimpleNamespace

import numpy as np
import pytest

from armlab.errors import ExpressionError, ParameterError, WorkspaceError
from armlab.trajectory import (
    REFERENCE_KINDS,
    THESIS_FAST,
    THESIS_SLOW,
    CartesianPath,
    ExpressionReference,
    QuinticMove,
    Reference,
    Setpoint,
    Step,
    reference_from_dict,
)

T = np.linspace(0.0, 6.0, 61)


def fd_check(ref: Reference, t: np.ndarray, rtol: float = 1e-6, atol: float = 1e-6) -> None:
    """qd and qdd of ``ref`` agree with central differences of q and qd."""
    h = 1e-5
    q, qd, qdd = ref.evaluate(t)
    qp, qdp, _ = ref.evaluate(t + h)
    qm, qdm, _ = ref.evaluate(t - h)
    np.testing.assert_allclose(qd, (qp - qm) / (2 * h), rtol=rtol, atol=atol)
    np.testing.assert_allclose(qdd, (qdp - qdm) / (2 * h), rtol=rtol, atol=atol)
    h2 = 1e-4
    qp2, _, _ = ref.evaluate(t + h2)
    qm2, _, _ = ref.evaluate(t - h2)
    np.testing.assert_allclose(qdd, (qp2 - 2 * q + qm2) / h2**2, rtol=1e-4, atol=1e-4)


def fk(q: np.ndarray, l1: float, l2: float) -> np.ndarray:
    """Thesis eqs. 3.1-3.2, written out independently of the module under test."""
    return np.stack(
        [
            l1 * np.cos(q[:, 0]) + l2 * np.cos(q[:, 0] + q[:, 1]),
            l1 * np.sin(q[:, 0]) + l2 * np.sin(q[:, 0] + q[:, 1]),
        ],
        axis=-1,
    )


# ---- the thesis references (eqs. 6.1-6.4) ----------------------------------------------


def test_thesis_slow_closed_form():
    q, qd, qdd = THESIS_SLOW.evaluate(T)
    np.testing.assert_allclose(q[:, 0], 0.2 + 0.3 * np.cos(T), atol=1e-15)
    np.testing.assert_allclose(q[:, 1], 0.2 - 0.4 * np.sin(T), atol=1e-15)
    np.testing.assert_allclose(qd[:, 0], -0.3 * np.sin(T), atol=1e-15)
    np.testing.assert_allclose(qd[:, 1], -0.4 * np.cos(T), atol=1e-15)
    np.testing.assert_allclose(qdd[:, 0], -0.3 * np.cos(T), atol=1e-15)
    np.testing.assert_allclose(qdd[:, 1], 0.4 * np.sin(T), atol=1e-15)
    # thesis degrees: 11.45 + 17.19 cos t, 11.45 - 22.91 sin t
    np.testing.assert_allclose(np.degrees(q[0]), [11.459 + 17.189, 11.459], atol=1e-2)


def test_thesis_fast_closed_form():
    q, qd, qdd = THESIS_FAST.evaluate(T)
    c1, c2, s1, s2 = np.cos(T), np.cos(2 * T), np.sin(T), np.sin(2 * T)
    np.testing.assert_allclose(q[:, 0], 0.2 + 0.3 * (c1 + c2), atol=1e-15)
    np.testing.assert_allclose(q[:, 1], 0.2 - 0.4 * (s1 + s2), atol=1e-15)
    np.testing.assert_allclose(qd[:, 0], -0.3 * (s1 + 2 * s2), atol=1e-14)
    np.testing.assert_allclose(qd[:, 1], -0.4 * (c1 + 2 * c2), atol=1e-14)
    np.testing.assert_allclose(qdd[:, 0], -0.3 * (c1 + 4 * c2), atol=1e-14)
    np.testing.assert_allclose(qdd[:, 1], 0.4 * (s1 + 4 * s2), atol=1e-14)


@pytest.mark.parametrize("ref", [THESIS_SLOW, THESIS_FAST], ids=["slow", "fast"])
def test_thesis_references_match_finite_differences(ref):
    fd_check(ref, T)


def test_expression_reference_general():
    ref = ExpressionReference("exp(-t)*sin(3*t)", "t**2/(1 + t**2)")
    fd_check(ref, T)
    assert ref.to_dict() == {
        "kind": "expression",
        "q1": "exp(-t)*sin(3*t)",
        "q2": "t**2/(1 + t**2)",
    }


def test_expression_reference_constant_expressions_broadcast():
    q, qd, qdd = ExpressionReference("0.5", 0.25).evaluate(T)
    assert q.shape == qd.shape == qdd.shape == (T.size, 2)
    np.testing.assert_array_equal(q, np.broadcast_to([0.5, 0.25], q.shape))
    assert not qd.any() and not qdd.any()


def test_expression_reference_bad_expression_names_the_argument():
    with pytest.raises(ExpressionError, match=r"^`q2`: invalid expression 'x\+1': name `x`"):
        ExpressionReference("t", "x+1")


# ---- shapes and the evaluate contract ----------------------------------------------------

ALL_REFS = [
    THESIS_SLOW,
    THESIS_FAST,
    Setpoint(0.1, -0.2),
    Step((0.0, 0.1), (0.5, -0.5), 1.0),
    QuinticMove((0.0, 0.2), (1.0, -0.4), t_start=0.5, duration=2.0),
    CartesianPath("1.2 + 0.3*cos(t)", "0.3 + 0.3*sin(t)"),
    CartesianPath("1.2 + 0.3*cos(t)", "0.3 + 0.3*sin(t)", elbow="up"),
]
ALL_IDS = ["slow", "fast", "setpoint", "step", "quintic", "cartesian-down", "cartesian-up"]


@pytest.mark.parametrize("ref", ALL_REFS, ids=ALL_IDS)
def test_evaluate_shapes_and_types(ref):
    for t, n in ((T, T.size), (np.array([1.3]), 1), (2.0, 1), (np.array([]), 0)):
        out = ref.evaluate(t)
        assert len(out) == 3
        for a in out:
            assert isinstance(a, np.ndarray) and a.shape == (n, 2) and a.dtype == float
            assert np.all(np.isfinite(a))
    q1, _, _ = ref(T)
    np.testing.assert_array_equal(q1, ref.evaluate(T)[0])


@pytest.mark.parametrize(
    ("t", "fragment"),
    [
        (np.zeros((2, 2)), "must be 1-D"),
        ([0.0, np.nan], "finite"),
        ("abc", "array of times"),
    ],
)
def test_evaluate_rejects_bad_times(t, fragment):
    with pytest.raises(ParameterError, match=fragment):
        THESIS_SLOW.evaluate(t)


@pytest.mark.parametrize("ref", ALL_REFS, ids=ALL_IDS)
def test_round_trip_through_dict_and_json(ref):
    d = ref.to_dict()
    assert d["kind"] == ref.kind
    again = reference_from_dict(json.loads(json.dumps(d)))
    assert type(again) is type(ref)
    assert again == ref and hash(again) == hash(ref)
    assert again.to_dict() == d
    for a, b in zip(again.evaluate(T), ref.evaluate(T), strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("ref", ALL_REFS, ids=ALL_IDS)
def test_references_are_immutable_and_picklable(ref):
    again = pickle.loads(pickle.dumps(ref))
    assert again == ref
    np.testing.assert_array_equal(again.evaluate(T)[2], ref.evaluate(T)[2])
    with pytest.raises(AttributeError, match="immutable"):
        ref.kind = "other"
    assert type(ref).__name__ in repr(ref)


def test_registry_has_all_kinds():
    assert set(REFERENCE_KINDS) == {"expression", "setpoint", "step", "quintic", "cartesian"}


def test_equality_compares_expressions_not_text():
    a = ExpressionReference("0.2+0.3*cos(t)", "0.2 - 0.4*sin(t)")
    assert a == THESIS_SLOW
    assert a != THESIS_FAST
    assert Setpoint(0, 0) != Step((0, 0), (0, 0), 0.0)


# ---- set-points and steps ---------------------------------------------------------------


def test_setpoint():
    q, qd, qdd = Setpoint(0.3, -0.7).evaluate(T)
    np.testing.assert_array_equal(q, np.broadcast_to([0.3, -0.7], q.shape))
    assert not qd.any() and not qdd.any()
    assert Setpoint(1, 2).to_dict() == {"kind": "setpoint", "q1": 1.0, "q2": 2.0}


def test_step_switches_at_t_step():
    ref = Step(q_initial=(0.1, 0.2), q_final=(-0.3, 0.4), t_step=1.5)
    q, qd, qdd = ref.evaluate([0.0, 1.4999, 1.5, 3.0])
    np.testing.assert_array_equal(q, [[0.1, 0.2], [0.1, 0.2], [-0.3, 0.4], [-0.3, 0.4]])
    assert not qd.any() and not qdd.any()


# ---- quintic ---------------------------------------------------------------------------


def test_quintic_boundary_conditions_are_exact():
    q0, q1 = (0.1, -0.3), (0.7, 0.45)
    ref = QuinticMove(q_start=q0, q_end=q1, t_start=0.5, duration=2.0)
    q, qd, qdd = ref.evaluate([-1.0, 0.0, 0.5, 2.5, 3.0, 10.0])
    for i in range(3):  # at and before the start
        assert q[i].tolist() == list(q0)
        assert qd[i].tolist() == [0.0, 0.0] and qdd[i].tolist() == [0.0, 0.0]
    for i in range(3, 6):  # at and after the end
        assert q[i].tolist() == list(q1)
        assert qd[i].tolist() == [0.0, 0.0] and qdd[i].tolist() == [0.0, 0.0]


def test_quintic_end_is_exact_even_for_inexact_times():
    ref = QuinticMove((0.1, 0.2), (0.3, 0.7), t_start=0.1, duration=0.2)
    q, qd, qdd = ref.evaluate([0.1 + 0.2, 0.1, 1.0])
    assert q[0].tolist() == [0.3, 0.7] and q[2].tolist() == [0.3, 0.7]
    assert q[1].tolist() == [0.1, 0.2]
    assert not qd[[0, 2]].any() and not qdd[[0, 2]].any()


def test_quintic_profile():
    q0, q1, T_ = np.array([0.0, 1.0]), np.array([2.0, -1.0]), 4.0
    ref = QuinticMove(tuple(q0), tuple(q1), t_start=1.0, duration=T_)
    q, qd, qdd = ref.evaluate([3.0])  # midpoint: half-way, peak speed, zero acceleration
    np.testing.assert_allclose(q[0], (q0 + q1) / 2, atol=1e-15)
    np.testing.assert_allclose(qd[0], 1.875 * (q1 - q0) / T_, atol=1e-15)
    np.testing.assert_allclose(qdd[0], 0.0, atol=1e-15)
    # peak acceleration 10 / sqrt(3) (q1 - q0) / T^2 at tau = (3 - sqrt 3) / 6
    tau = (3 - np.sqrt(3)) / 6
    _, _, qdd = ref.evaluate([1.0 + tau * T_])
    np.testing.assert_allclose(qdd[0], 10 / np.sqrt(3) * (q1 - q0) / T_**2, rtol=1e-12)
    t = np.linspace(1.05, 4.95, 40)
    fd_check(ref, t)


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"q_start": (0, 0), "q_end": (1, 1), "duration": 0.0}, "`duration` must be > 0"),
        ({"q_start": (0, 0), "q_end": (1, 1), "duration": -1}, "`duration` must be > 0"),
        ({"q_start": (0, 0, 0), "q_end": (1, 1)}, "`q_start` must be a pair"),
        ({"q_start": 0.0, "q_end": (1, 1)}, "`q_start` must be a pair"),
        ({"q_start": "ab", "q_end": (1, 1)}, "`q_start` must be a pair"),
        ({"q_start": (0, 0), "q_end": (1, "x")}, "`q_end[1]` must be a number (rad)"),
        ({"q_start": (0, 0), "q_end": (1, np.inf)}, "`q_end[1]` must be finite"),
        ({"q_start": (0, 0), "q_end": (1, 1), "t_start": np.nan}, "`t_start` must be finite"),
    ],
)
def test_quintic_rejects_bad_parameters(kwargs, fragment):
    with pytest.raises(ParameterError) as info:
        QuinticMove(**kwargs)
    assert fragment in str(info.value)


# ---- Cartesian paths ---------------------------------------------------------------------

CIRCLE = ("1.2 + 0.3*cos(t)", "0.3 + 0.3*sin(t)")


@pytest.mark.parametrize("elbow", ["down", "up"])
def test_cartesian_fk_reproduces_the_path(elbow):
    ref = CartesianPath(*CIRCLE, elbow=elbow)
    q, _, _ = ref.evaluate(T)
    xy = np.stack([1.2 + 0.3 * np.cos(T), 0.3 + 0.3 * np.sin(T)], axis=-1)
    np.testing.assert_allclose(fk(q, 1.0, 0.8), xy, atol=1e-12)
    if elbow == "down":
        assert np.all(q[:, 1] >= 0)
    else:
        assert np.all(q[:, 1] <= 0)


@pytest.mark.parametrize("elbow", ["down", "up"])
def test_cartesian_rates_match_finite_differences(elbow):
    fd_check(CartesianPath(*CIRCLE, elbow=elbow), T)


def test_cartesian_tip_velocity_and_acceleration_are_consistent():
    """d/dt FK(q) = xd and d^2/dt^2 FK(q) = xdd, using the reference's own qd and qdd."""
    ref = CartesianPath("0.3 + 0.1*t", "-1.0 + 0.4*sin(t)")
    q, qd, qdd = ref.evaluate(T)
    l1, l2 = 1.0, 0.8
    s1, c1 = np.sin(q[:, 0]), np.cos(q[:, 0])
    s12, c12 = np.sin(q.sum(1)), np.cos(q.sum(1))
    w1, w12 = qd[:, 0], qd.sum(1)
    a1, a12 = qdd[:, 0], qdd.sum(1)
    xd = -l1 * s1 * w1 - l2 * s12 * w12
    yd = l1 * c1 * w1 + l2 * c12 * w12
    xdd = -l1 * (c1 * w1**2 + s1 * a1) - l2 * (c12 * w12**2 + s12 * a12)
    ydd = l1 * (-s1 * w1**2 + c1 * a1) + l2 * (-s12 * w12**2 + c12 * a12)
    np.testing.assert_allclose(xd, 0.1, atol=1e-12)
    np.testing.assert_allclose(yd, 0.4 * np.cos(T), atol=1e-12)
    np.testing.assert_allclose(xdd, 0.0, atol=1e-12)
    np.testing.assert_allclose(ydd, -0.4 * np.sin(T), atol=1e-12)


def test_cartesian_uses_the_arm_lengths():
    arm = SimpleNamespace(l1=0.6, l2=0.5)
    ref = CartesianPath("0.7 + 0.1*cos(2*t)", "0.2*sin(t)", arm=arm)
    assert (ref.l1, ref.l2) == (0.6, 0.5) and ref.arm is arm
    q, _, _ = ref.evaluate(T)
    np.testing.assert_allclose(
        fk(q, 0.6, 0.5), np.stack([0.7 + 0.1 * np.cos(2 * T), 0.2 * np.sin(T)], -1), atol=1e-12
    )
    fd_check(ref, T)
    d = ref.to_dict()
    assert (d["l1"], d["l2"]) == (0.6, 0.5) and "arm" not in d
    assert reference_from_dict(d) == ref
    assert reference_from_dict(d, arm=arm) == ref


def test_cartesian_hanging_arm_configuration():
    """The tip straight below the shoulder at full reach minus a bit: q1 near -pi/2."""
    ref = CartesianPath("0", "-1.5")
    q, qd, qdd = ref.evaluate([0.0])
    np.testing.assert_allclose(fk(q, 1.0, 0.8), [[0.0, -1.5]], atol=1e-12)
    assert -np.pi / 2 - 0.6 < q[0, 0] < -np.pi / 2
    assert not qd.any() and not qdd.any()


def test_cartesian_unreachable_point_names_time_and_point():
    ref = CartesianPath("0.5 + t", "0")
    with pytest.raises(WorkspaceError) as info:
        ref.evaluate(np.array([0.0, 0.5, 1.0, 1.5, 2.0]))
    msg = str(info.value)
    assert "t = 1.5 s" in msg and "(x, y) = (2, 0) m" in msg
    assert "0.2 to 1.8 m" in msg
    with pytest.raises(WorkspaceError, match=r"t = 0 s.*\(0, 0\)"):
        CartesianPath("0", "0").evaluate([0.0, 1.0])  # inside the inner radius 0.2


def test_cartesian_singular_configurations_are_rejected():
    arm = SimpleNamespace(l1=1.0, l2=1.0)
    with pytest.raises(WorkspaceError) as info:
        CartesianPath("t", "0", arm=arm).evaluate([1.0, 0.5, 0.0, -0.5])
    msg = str(info.value)
    assert "singular" in msg and "t = 0 s" in msg and "folded" in msg and "1e-09" in msg
    with pytest.raises(WorkspaceError, match=r"singular.*t = 2 s.*\(2, 0\).*stretched"):
        CartesianPath("t", "0", arm=arm).evaluate([1.0, 2.0])


@pytest.mark.parametrize(
    ("kwargs", "error", "fragment"),
    [
        ({"elbow": "left"}, ParameterError, "`elbow` must be 'down' or 'up', got 'left'"),
        ({"arm": object()}, ParameterError, "`arm` must have link lengths"),
        ({"arm": SimpleNamespace(l1=-1, l2=1)}, ParameterError, "`arm.l1` must be > 0"),
        ({"l1": 0.0}, ParameterError, "`l1` must be > 0"),
        (
            {"arm": SimpleNamespace(l1=1.0, l2=0.8), "l2": 0.7},
            ParameterError,
            "`l2` = 0.7 m disagrees with the arm's l2 = 0.8 m",
        ),
    ],
)
def test_cartesian_rejects_bad_parameters(kwargs, error, fragment):
    with pytest.raises(error) as info:
        CartesianPath(*CIRCLE, **kwargs)
    assert fragment in str(info.value)


def test_cartesian_bad_expression_names_the_argument():
    with pytest.raises(ExpressionError, match=r"^`y`: invalid expression 't\[0\]'"):
        CartesianPath("t", "t[0]")


# ---- reference_from_dict errors -----------------------------------------------------------


@pytest.mark.parametrize(
    ("d", "error", "fragment"),
    [
        ([1, 2], ParameterError, "must be a table"),
        ({}, ParameterError, "`kind` is required"),
        ({"kind": "spline"}, ParameterError, "`kind` must be one of 'cartesian', 'expression'"),
        ({"kind": 3}, ParameterError, "`kind` must be one of"),
        ({"kind": "expression", "q1": "t"}, ParameterError, "`q2` is required"),
        ({"kind": "setpoint", "q1": 0, "q2": 0, "q3": 0}, ParameterError, "unknown key `q3`"),
        ({"kind": "setpoint", "q1": "a", "q2": 0}, ParameterError, "`q1` must be a number (rad)"),
        ({"kind": "setpoint", "q1": True, "q2": 0}, ParameterError, "`q1` must be a number"),
        ({"kind": "setpoint", 1: 0}, ParameterError, "keys of a reference must be strings"),
        (
            {"kind": "step", "q_initial": [0, 0], "q_final": [1, 1], "t_step": -1},
            ParameterError,
            "`t_step` must be >= 0",
        ),
        ({"kind": "step", "q_initial": [0, 0], "q_final": [1, 1]}, ParameterError, "`t_step`"),
        ({"kind": "quintic", "q_start": [0, 0]}, ParameterError, "`q_end` is required"),
        (
            {"kind": "quintic", "q_start": [0, 0], "q_end": [1], "duration": 1},
            ParameterError,
            "`q_end` must be a pair",
        ),
        ({"kind": "cartesian", "x": "1", "y": "0", "arm": 1}, ParameterError, "unknown key `arm`"),
        ({"kind": "cartesian", "x": "1"}, ParameterError, "`y` is required"),
        (
            {"kind": "cartesian", "x": "1", "y": "0", "elbow": "sideways"},
            ParameterError,
            "`elbow`",
        ),
        ({"kind": "expression", "q1": "t", "q2": "sin(t"}, ExpressionError, "`q2`: invalid"),
        (
            {"kind": "expression", "q1": "__import__('os')", "q2": "t"},
            ExpressionError,
            "`q1`: invalid expression \"__import__('os')\"",
        ),
    ],
)
def test_reference_from_dict_errors_name_the_key(d, error, fragment):
    with pytest.raises(error) as info:
        reference_from_dict(d)
    assert fragment in str(info.value)


def test_reference_from_dict_with_arm_checks_lengths():
    arm = SimpleNamespace(l1=1.0, l2=0.8)
    d = {"kind": "cartesian", "x": CIRCLE[0], "y": CIRCLE[1]}
    assert reference_from_dict(d, arm=arm).arm is arm
    with pytest.raises(ParameterError, match="`l1` = 0.9 m disagrees"):
        reference_from_dict({**d, "l1": 0.9}, arm=arm)
