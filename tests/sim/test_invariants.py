"""The loop's invariants where they can break: friction in the fast RK4 path, and batch
members equal to single runs across every block shape.

The loop keeps one RK4 kernel without friction terms for blocks of frictionless arms and
one with them (:mod:`armlab.sim.rk4`), and splits a batch into blocks of up to
``loop.BLOCK`` arms whose size depends on the batch size and the thread count; inside a
block the arm loops vectorise, with a scalar remainder for the last arms.  A run must come
out the same bits whichever of these paths it takes.
"""

from __future__ import annotations

import dataclasses
import math
import warnings

import numba
import numpy as np
import pytest

from armlab.control import make_controller
from armlab.disturbance import (
    Constant,
    Disturbance,
    Expression,
    Gaussian,
    Sine,
    Step,
    Sum,
    UniformHeld,
)
from armlab.errors import SamplingWarning
from armlab.model import TwoLinkArm
from armlab.sim import Run, SimConfig, simulate, simulate_batch
from armlab.sim import loop as L
from armlab.trajectory import THESIS_FAST, THESIS_SLOW

from .oracle import simulate_oracle

K, LAM, PHI = np.array([24.0, 19.0]), np.array([4.0, 4.0]), np.array([0.1, 0.1])
FRICTION = {"b1": 0.8, "b2": 0.5, "fc1": 1.5, "fc2": 1.0}  # N m s/rad and N m


# ---- friction against the oracle --------------------------------------------------------


def test_forward_dynamics_includes_viscous_and_coulomb_friction():
    """The oracle's dynamics (``TwoLinkArm.forward_dynamics``) against the manipulator
    equation written out here: ``M qdd + C qd + G + b qd + fc sign(qd) = tau``, with
    ``sign(0) = 0`` (no friction torque at rest, no stiction)."""
    arm = TwoLinkArm(m1=1.2, **FRICTION)
    rng = np.random.default_rng(5)
    q = rng.uniform(-2, 2, (50, 2))
    qd = rng.uniform(-3, 3, (50, 2))
    qd[:10, 0] = 0.0  # joint 1 at rest
    qd[5:15, 1] = 0.0  # joint 2 at rest
    tau = rng.uniform(-20, 20, (50, 2))
    qdd = arm.forward_dynamics(q, qd, tau)
    b = np.array([FRICTION["b1"], FRICTION["b2"]])
    fc = np.array([FRICTION["fc1"], FRICTION["fc2"]])
    friction = b * qd + fc * np.where(qd > 0, 1.0, np.where(qd < 0, -1.0, 0.0))
    lhs = (arm.mass_matrix(q) @ qdd[..., None])[..., 0]
    lhs += (arm.coriolis_matrix(q, qd) @ qd[..., None])[..., 0] + arm.gravity(q) + friction
    np.testing.assert_allclose(lhs, tau, rtol=0, atol=1e-11)
    rigid = dataclasses.replace(arm, b1=0.0, b2=0.0, fc1=0.0, fc2=0.0)
    gap = np.abs(rigid.forward_dynamics(q, qd, tau) - qdd)
    assert gap[15:].min() > 1e-3  # both joints moving: friction counts
    assert np.all(gap[5:10] == 0.0)  # both at rest: no Coulomb torque (sign(0) = 0)


@pytest.mark.parametrize(
    ("h", "qd0", "exact"),
    [
        (1e-4, (0.0, 0.0), False),  # from rest: the first stage has qd = 0 exactly
        (5e-3, (60.0, -50.0), True),  # stage increments beyond ROT_MAX: the exact mode
    ],
    ids=["fast", "exact"],
)
def test_friction_through_the_compiled_loop_matches_the_oracle(h, qd0, exact):
    from armlab.numerics.fastmath import ROT_MAX

    plant, nominal = TwoLinkArm(m1=1.2, **FRICTION), TwoLinkArm()
    ctrl = make_controller("smc", nominal=nominal, K=K, lam=LAM, phi=PHI)
    cfg = SimConfig(t_final=0.3, dt=h, control_rate=1 / h, transient=0.1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SamplingWarning)
        res = simulate(plant, ctrl, THESIS_FAST, q0=(0.35, -0.35), qd0=qd0, config=cfg)
        rigid = simulate(dataclasses.replace(plant, b1=0.0, b2=0.0, fc1=0.0, fc2=0.0), ctrl,
                         THESIS_FAST, q0=(0.35, -0.35), qd0=qd0, config=cfg)  # fmt: skip
    t, q, tau = simulate_oracle(plant, nominal, THESIS_FAST, lambda t: np.zeros(2),
                                q0=(0.35, -0.35), qd0=qd0, t_final=0.3, h=h, n_sub=1, K=K,
                                lam=LAM, phi=PHI, switch="sat")  # fmt: skip
    assert (np.abs(res.qd).max() > 2 * ROT_MAX / h) == exact  # the intended RK4 mode
    assert np.abs(rigid.q - res.q).max() > 1e-4  # friction changes the run
    assert np.any(np.diff(np.sign(res.qd), axis=0) != 0)  # Coulomb's switch is crossed
    np.testing.assert_allclose(res.t, t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.q, q, rtol=0, atol=1e-10)
    np.testing.assert_allclose(res.tau, tau, rtol=0, atol=1e-7)


# ---- batch members against single runs ---------------------------------------------------

CFG = SimConfig(t_final=0.3, dt=1e-4, control_rate=1e4, transient=0.1)
STRIDE = 7  # does not divide the 3000 control periods: the last sample is not recorded
N_MAX = 200


def _distinct_runs(n: int) -> list[Run]:
    """``n`` runs that differ in everything a batch lets differ under one compiled law:
    plant (a third with friction, so blocks mix both RK4 kernels), nominal model, gains,
    switch (sign / sat), reference, initial state, torque limit, seed and disturbance
    (constant, step, sine, tabulated expressions, held uniform and Gaussian noise)."""
    rng = np.random.default_rng(20261215)
    runs = []
    for k in range(n):
        u = rng.uniform(size=24)
        friction = (
            {"b1": 0.5 * u[0], "b2": 0.4 * u[1], "fc1": 1.5 * u[2], "fc2": 1.0 * u[3]}
            if k % 3 == 1
            else {}
        )
        plant = TwoLinkArm(m1=0.5 + 0.8 * u[4], m2=0.3 + 0.5 * u[5], **friction)
        nominal = TwoLinkArm(m1=0.6 + 0.2 * u[6], m2=0.4 + 0.2 * u[7])
        ctrl = make_controller(
            "smc", nominal=nominal, K=(15 + 15 * u[8], 10 + 15 * u[9]),
            lam=(3 + 2 * u[10], 3 + 2 * u[11]), phi=(0.05 + 0.1 * u[12], 0.05 + 0.1 * u[13]),
            switch="sign" if k % 5 == 2 else "sat",
        )  # fmt: skip
        kind = k % 4
        if kind == 0:
            d1, d2 = Constant(4 * u[14] - 2), Step(0.1 + 0.1 * u[15], 5 * u[16])
        elif kind == 1:
            d1 = Sum((Sine(8 * u[14], 1 + 5 * u[15], u[16]), Constant(u[17])))
            d2 = UniformHeld(-10 * u[18], 10 * u[19], 0.02 + 0.1 * u[20])
        elif kind == 2:
            d1 = Expression(f"{10 * u[14]:.6f}*sin({1 + 3 * u[15]:.6f}*t)")
            d2 = Gaussian(u[16], 2 * u[17], 0.005 + 0.02 * u[18])
        else:
            d1 = Sum((UniformHeld(-5, 5 * u[14], 0.01 + 0.05 * u[15]),
                      Gaussian(0.0, u[16], 0.003 + 0.01 * u[17])))  # fmt: skip
            d2 = Sum((Sine(3 * u[18], 2 + 4 * u[19]), Expression(f"-{u[20]:.6f}*t")))
        runs.append(Run(
            plant=plant, controller=ctrl, reference=THESIS_FAST if k % 2 else THESIS_SLOW,
            disturbance=Disturbance(d1, d2), q0=(0.6 * u[21] - 0.3, 0.6 * u[22] - 0.3),
            qd0=(u[23] - 0.5, 0.0), seed=int(rng.integers(2**63)),
            torque_limit=(math.inf, math.inf) if k % 7 else (20.0, 8.0),
        ))  # fmt: skip
    return runs


@pytest.fixture(scope="module")
def runs_and_singles():
    runs = _distinct_runs(N_MAX)
    singles = [simulate_batch([r], CFG, record_stride=STRIDE, warn=False) for r in runs]
    return runs, singles


@pytest.fixture
def restore_threads():
    before = numba.get_num_threads()
    yield
    numba.set_num_threads(before)


def _mismatches(batch, singles) -> list[str]:
    """``"arm k: field"`` for every field of every member that differs from its single run
    in any bit (NaN equal to NaN)."""
    out = []
    for k, one in enumerate(singles):
        fields = {f"metric {m}": (batch.metrics[m][k], one.metrics[m][0]) for m in one.metrics}
        fields["status"] = (batch.status[k], one.status[0])
        fields["final_state"] = (batch.final_state[k], one.final_state[0])
        fields["final_controller_state"] = (batch.final_controller_state[:, k],
                                            one.final_controller_state[:, 0])  # fmt: skip
        for r, name in enumerate(L.REC_FIELDS):
            fields[f"trajectory {name}"] = (batch.trajectories[r, :, k],
                                            one.trajectories[r, :, 0])  # fmt: skip
        for name, (a, b) in fields.items():
            a, b = np.asarray(a), np.asarray(b)
            same = a.shape == b.shape and np.array_equal(
                a.view(np.uint64) if a.dtype == np.float64 else a,
                b.view(np.uint64) if b.dtype == np.float64 else b,
            )
            if not same:
                out.append(f"arm {k}: {name}")
    return out


def test_the_distinct_runs_are_distinct_and_run_well(runs_and_singles):
    runs, singles = runs_and_singles
    assert all(one.status[0] == 0 for one in singles)
    assert len({r.controller for r in runs}) == len({r.plant for r in runs}) == N_MAX
    assert len({r.seed for r in runs}) == N_MAX
    assert len({one.final_state[0].tobytes() for one in singles}) == N_MAX
    assert sum(r.plant.fc1 > 0 for r in runs) > N_MAX // 4  # mixed friction blocks
    assert singles[0].trajectories.shape == (len(L.REC_FIELDS), CFG.n_ctrl // STRIDE + 1, 1)


@pytest.mark.parametrize("threads", [2, 1])
@pytest.mark.parametrize("n", [1, 63, 64, 65, 200])
def test_batch_members_equal_their_single_runs_bit_for_bit(
    n, threads, runs_and_singles, restore_threads
):
    """1 arm (all scalar), 63 (one partial block with 1 thread, two with 2), 64 (one full
    block), 65 (a block and a lone arm with 1 thread) and 200 (three full blocks and a
    partial one)."""
    runs, singles = runs_and_singles
    batch = simulate_batch(runs[:n], CFG, record_stride=STRIDE, threads=threads, warn=False)
    assert batch.trajectories.shape[2] == n
    assert _mismatches(batch, singles[:n]) == []
