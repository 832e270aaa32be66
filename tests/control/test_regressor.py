"""The numba regressor and mass solve against the NumPy model (independent references)."""

import math

import numpy as np
import pytest

from armlab.control._regressor import regressor_numpy, sig, sig_lin, solve_mass
from armlab.model import TwoLinkArm
from armlab.model.dynamics import plant_row

ARMS = [TwoLinkArm(), TwoLinkArm(m1=1.3, lc1=0.4, lc2=0.3, I1=0.05, I2=0.02, payload=0.4, g=9.81)]


@pytest.mark.parametrize("arm", ARMS)
def test_regressor_matches_numpy_and_dynamics(arm):
    rng = np.random.default_rng(0)
    for _ in range(50):
        q, qd, v, a = rng.uniform(-2, 2, (4, 2))
        y = regressor_numpy(q, qd, v, a, arm.g)
        np.testing.assert_allclose(y, arm.regressor(q, qd, v, a), rtol=1e-13, atol=1e-13)
        direct = arm.mass_matrix(q) @ a + arm.coriolis_matrix(q, qd) @ v + arm.gravity(q)
        np.testing.assert_allclose(y @ arm.parameters(), direct, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("arm", ARMS)
def test_solve_mass_is_the_inverse_of_the_nominal_inertia(arm):
    P = plant_row(arm)[:, None].copy()
    for q2 in np.linspace(-3, 3, 13):
        b = np.array([1.7, -0.4])
        x = solve_mass(P, 0, math.cos(q2), b[0], b[1])
        np.testing.assert_allclose(arm.mass_matrix([0.0, q2]) @ np.array(x), b, rtol=1e-12)


def test_sig_and_its_chord():
    assert sig(-8.0, 1 / 3) == pytest.approx(-2.0)
    assert sig(0.0, 0.5) == 0.0
    d = 1e-3
    # outside the band sig_lin is sig, inside it is the chord, continuous at the edge
    assert sig_lin(0.5, 1 / 3, d) == pytest.approx(sig(0.5, 1 / 3))
    assert sig_lin(d, 1 / 3, d) == pytest.approx(sig(d, 1 / 3))
    assert sig_lin(-d / 2, 1 / 3, d) == pytest.approx(-0.5 * d ** (1 / 3))
