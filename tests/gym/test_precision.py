"""The environments' ``precision="float32"``: the float32 RK4 step of the plain arm
(:mod:`armlab.sim.rk4_float32`) against the float64 one, the environment against the
float64 environment, Gymnasium's checker and the input checks.

The bounds are float32's: one rounding is at most ``2**-24`` relative (``EPS``).
"""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from numba import njit

from armlab.errors import ParameterError
from armlab.gym import ArmTrackEnv, ArmTrackVectorEnv
from armlab.model.arm import TwoLinkArm
from armlab.model.dynamics import plant_row
from armlab.scenarios import load_scenario
from armlab.sim import rk4_float32 as R
from armlab.sim.plant_step import rk4_block
from armlab.sim.workspace import _C1, _C2, _DA1, _PL, _Q1, _RS, _S1, _S2, _TAU1, _W1, N_ROWS_ALL

EPS = 2.0**-24


@njit(cache=True)
def _sincos_many(x):
    s = np.empty_like(x)
    c = np.empty_like(x)
    for i in range(x.size):
        s[i], c[i] = R.sincos32(x[i])
    return s, c


def test_float32_sincos_is_within_one_ulp_of_one():
    x = np.linspace(-20.0, 20.0, 100_001).astype(np.float32)
    s, c = _sincos_many(x)
    assert s.dtype == np.float32 and c.dtype == np.float32
    exact = x.astype(np.float64)  # (the float32 input itself: its rounding is not the sine's)
    assert np.abs(s - np.sin(exact)).max() <= 2 * EPS
    assert np.abs(c - np.cos(exact)).max() <= 2 * EPS


def _block(rng, plant):
    """64 arms of ``plant`` at random states in a float64 block workspace, three of them
    fast enough for the exact mode (a stage increment above ROT_MAX = 0.125 rad)."""
    W = np.zeros((N_ROWS_ALL, _RS))
    q = rng.uniform(-1.5, 1.5, (2, 64))
    v = rng.uniform(-3.0, 3.0, (2, 64))
    v[0, :3] = (3000.0, -2600.0, 0.0)
    W[_PL : _PL + 9, :64] = plant_row(plant)[:, None]
    W[_Q1 : _Q1 + 2, :64] = q
    W[_W1 : _W1 + 2, :64] = v
    W[_S1, :64], W[_C1, :64] = np.sin(q[0]), np.cos(q[0])
    W[_S2, :64], W[_C2, :64] = np.sin(q[1]), np.cos(q[1])
    W[_TAU1 : _TAU1 + 2, :64] = rng.uniform(-5.0, 5.0, (2, 64))
    W[_DA1 : _DA1 + 6, :64] = rng.uniform(-1.0, 1.0, (6, 64))
    return W


@pytest.mark.parametrize("plant", [TwoLinkArm(), TwoLinkArm(b1=0.1, fc2=0.3)],
                         ids=["rigid", "friction"])  # fmt: skip
def test_float32_block_step_is_the_float64_step_to_float32_rounding(plant):
    # one step of each arm: the inputs rounded to float32 (2**-24 relative), then about a
    # hundred float32 operations along each result's longest chain; the stated bound is
    # 16 roundings of the result's size (the measured gap is 2 to 3)
    h = 1e-4
    W = _block(np.random.default_rng(1), plant)
    F = np.zeros((R.F_ROWS, R.F_RS), np.float32)
    R.load_block(F, W, 64, False)
    W64 = W.copy()
    rk4_block(W64, 64, h, plant.b1 != 0.0 or plant.fc2 != 0.0)
    R.rk4_block32(F, 64, np.float32(h), plant.b1 != 0.0 or plant.fc2 != 0.0)
    W32 = W.copy()
    R.store_block(W32, F, 64)
    for r in range(8):  # q1 q2 (rad), qd1 qd2 (rad/s), the sines and cosines
        a, b = W64[_Q1 + r, :64], W32[_Q1 + r, :64]
        assert np.all(np.abs(a - b) <= 16 * EPS * np.maximum(np.abs(a), 1.0)), r
    # the fast arms went through the exact mode (with the fast one, 0.125 rad rotations
    # would still pass; what shows the exact mode is that they match at all)
    assert F[R.F_BIG, :3].tolist() == [1.0, 1.0, 0.0]


def _rollout(precision, actions, scenario):
    envs = ArmTrackVectorEnv(actions.shape[1], scenario, residual="smc", precision=precision,
                             physics_steps=3)  # fmt: skip
    envs.reset(seed=7)
    q = []
    for a in actions:
        envs.step(a)
        q.append(envs.arms.state())
    return np.array(q)


def test_float32_env_stays_within_the_rounding_drift_of_the_float64_env():
    # the thesis SMC with its boundary layer (smooth: a sign switch would turn any
    # rounding into a different switching sequence) sampled every 3 RK4 steps (0.3 ms),
    # viscous and Coulomb friction, small random residual actions, 1000 actions.  Bound:
    # one float32 rounding of the state per RK4 step, never damped, |q| <= 1 rad:
    # 3000 * 2**-24 = 1.8e-4 rad; the closed loop damps it (docs/gym.md, the measured gap)
    scenario = load_scenario("thesis_slow_sat").with_overrides(
        {"plant.b1": 0.1, "plant.fc2": 0.2, "sim.t_final": 0.3, "sim.transient": 0.0}
    )
    actions = np.random.default_rng(0).uniform(-0.05, 0.05, (1000, 4, 2))
    q64 = _rollout("float64", actions, scenario)
    q32 = _rollout("float32", actions, scenario)
    assert np.abs(q64[:, :, :2]).max() <= 1.0
    gap = np.abs(q32[:, :, :2] - q64[:, :, :2]).max()
    assert 0.0 < gap <= 3000 * EPS


def test_gymnasiums_checker_passes_in_float32():
    check_env(ArmTrackEnv(precision="float32"), skip_render_check=True)


@pytest.mark.parametrize("bad", ["float16", "Float32", 32, None, np.float32])
def test_precision_must_be_one_of_the_two_names(bad):
    with pytest.raises(ParameterError, match=r"`precision` must be one of 'float64', "
                                             r"'float32', got"):  # fmt: skip
        ArmTrackEnv(precision=bad)


def test_float32_refuses_the_extended_plant_naming_precision_and_the_scenario():
    sc = load_scenario("thesis_slow_sat").with_overrides({"actuator.model": "first_order"})
    match = r"`precision` = 'float32' steps the plain arm only.*thesis_slow_sat.*'float64'"
    with pytest.raises(ParameterError, match=match):
        ArmTrackVectorEnv(2, sc, precision="float32")
    env = ArmTrackEnv(precision="float32")  # and through reset(options={"scenario": ...})
    with pytest.raises(ParameterError, match="precision"):
        env.reset(options={"scenario": sc})
