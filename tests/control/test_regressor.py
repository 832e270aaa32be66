"""The numba regressor and the nominal-model helpers of laws against the NumPy model
(independent references: ``TwoLinkArm``'s mass, Coriolis, gravity, friction, regressor)."""

import math

import numpy as np
import pytest

from armlab.control._regressor import regressor_numpy
from armlab.control.base import nominal_rows
from armlab.control.functions import sig, sig_lin
from armlab.model import TwoLinkArm
from armlab.sim import law_helpers as H
from armlab.sim import loop as L

ARMS = [TwoLinkArm(), TwoLinkArm(m1=1.3, lc1=0.4, lc2=0.3, I1=0.05, I2=0.02, payload=0.4, g=9.81,
                                 b1=0.3, b2=0.1, fc1=0.5, fc2=0.2)]  # fmt: skip


@pytest.mark.parametrize("arm", ARMS)
def test_regressor_matches_numpy_and_dynamics(arm):
    rng = np.random.default_rng(0)
    for _ in range(50):
        q, qd, v, a = rng.uniform(-2, 2, (4, 2))
        y = regressor_numpy(q, qd, v, a, arm.g)
        np.testing.assert_allclose(y, arm.regressor(q, qd, v, a), rtol=1e-13, atol=1e-13)
        direct = arm.mass_matrix(q) @ a + arm.coriolis_matrix(q, qd) @ v + arm.gravity(q)
        np.testing.assert_allclose(y @ arm.parameters(), direct, rtol=1e-12, atol=1e-12)


def _workspace(arm, q, qd):
    W = np.zeros((L.N_ROWS_ALL, L._RS))
    row = nominal_rows(arm)
    W[L._CP:L._CP + row.size, 0] = row
    W[L._Q1, 0], W[L._Q2, 0], W[L._W1, 0], W[L._W2, 0] = *q, *qd
    W[L._S1, 0], W[L._C1, 0] = math.sin(q[0]), math.cos(q[0])
    W[L._S2, 0], W[L._C2, 0] = math.sin(q[1]), math.cos(q[1])
    return W


@pytest.mark.parametrize("arm", ARMS)
def test_nominal_helpers_are_the_model(arm):
    rng = np.random.default_rng(1)
    for _ in range(20):
        q, qd, v, a = rng.uniform(-2, 2, (4, 2))
        W = _workspace(arm, q, qd)
        M, C, G, F = (arm.mass_matrix(q), arm.coriolis_matrix(q, qd), arm.gravity(q),
                      arm.friction(qd))  # fmt: skip
        close = {"rtol": 1e-12, "atol": 1e-12}
        np.testing.assert_allclose(H.nominal_torque(W, 0, *v, *a), M @ a + C @ v + G + F, **close)
        np.testing.assert_allclose(H.nominal_gravity(W, 0), G, **close)
        np.testing.assert_allclose(H.nominal_friction(W, 0), F, **close)
        np.testing.assert_allclose(H.nominal_mass_times(W, 0, *v), M @ v, **close)
        np.testing.assert_allclose(M @ np.array(H.nominal_solve(W, 0, *v)), v, **close)
        y = np.array(H.nominal_regressor(W, 0, *v, *a)).reshape(2, 5)
        np.testing.assert_allclose(y, arm.regressor(q, qd, v, a), **close)
        np.testing.assert_allclose(W[L._CP + 10:L._CP + 15, 0], arm.parameters())


def test_sig_and_its_chord():
    assert sig(-8.0, 1 / 3) == pytest.approx(-2.0)
    assert sig(0.0, 0.5) == 0.0
    d = 1e-3
    # outside the band sig_lin is sig, inside it is the chord, continuous at the edge
    assert sig_lin(0.5, 1 / 3, d) == pytest.approx(sig(0.5, 1 / 3))
    assert sig_lin(d, 1 / 3, d) == pytest.approx(sig(d, 1 / 3))
    assert sig_lin(-d / 2, 1 / 3, d) == pytest.approx(-0.5 * d ** (1 / 3))
