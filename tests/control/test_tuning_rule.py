"""The one tuning rule: its numbers and that every controller's defaults follow it."""

import numpy as np
import pytest

from armlab.control import make_controller
from armlab.control import tuning_rule as R
from armlab.model import TwoLinkArm


def test_rule_numbers():
    assert R.K_S == (240.0, 190.0)
    np.testing.assert_allclose(R.KAPPA, (240 / 2.32, 190 / 0.32))
    k1, k2 = R.super_twisting_gains()
    assert k2 == (44.0, 44.0)
    np.testing.assert_allclose(k1, 1.5 * np.sqrt(40 * np.array(R.effective_inertia())))


def test_defaults_follow_the_rule():
    lam, ks, K, phi = R.LAMBDA, R.K_S, R.K_SWITCH, R.PHI
    for name in ("integral_smc", "pid_smc", "smc_pe", "smc"):
        c = make_controller(name)
        assert c.lam == lam and c.K == K and c.phi == phi
    for name, field in (
        ("integral_smc", "K_s"),
        ("super_twisting", "K_s"),
        ("ude", "K_s"),
        ("ndob_ct", "K_s"),
        ("slotine_li", "K_D"),
        ("robust_bound", "K"),
    ):
        assert getattr(make_controller(name), field) == ks, name
    pid = make_controller("pid")
    np.testing.assert_allclose(pid.Kd, ks)
    np.testing.assert_allclose(pid.Kp, 2 * np.array(lam) * ks)
    np.testing.assert_allclose(pid.Ki, np.array(lam) ** 2 * ks)
    assert make_controller("tdc").kappa == R.KAPPA
    assert make_controller("ude").T == pytest.approx(1 / R.OMEGA_E)
    # terminal SMC: rate of the surface equals lambda at |e| = 1 rad
    t = make_controller("terminal_smc")
    assert t.beta[0] ** (1 / t.gamma) == pytest.approx(lam[0])


def test_rule_params_of_the_existing_controllers():
    ct = R.rule_params("computed_torque")
    np.testing.assert_allclose(ct["Kd"], np.array(R.LAMBDA) + R.KAPPA)
    np.testing.assert_allclose(ct["Kp"], np.array(R.LAMBDA) * R.KAPPA)
    pd = R.rule_params("pd_gravity")
    np.testing.assert_allclose(pd["Kd"], R.K_S)
    assert R.rule_params("smc") == {}


def test_tdc_inertia_keeps_the_time_delay_estimate_stable():
    # eigenvalues of I - M^-1 Mbar in [0, 1) for every q2 (Youcef-Toumi & Ito's condition)
    arm = TwoLinkArm()
    mbar = np.diag(make_controller("tdc").Mbar)
    for q2 in np.linspace(-np.pi, np.pi, 73):
        ev = np.linalg.eigvals(np.eye(2) - np.linalg.solve(arm.mass_matrix([0, q2]), mbar))
        assert np.all(ev.real > -1e-9) and np.all(ev.real < 1.0)


def test_ndob_slowest_rate_is_omega_e():
    arm = TwoLinkArm()
    c = make_controller("ndob_ct").c
    q2 = np.linspace(-np.pi, np.pi, 721)
    minv = np.linalg.inv(arm.mass_matrix(np.stack([0 * q2, q2], axis=-1)))
    assert c * np.linalg.eigvalsh(minv).min() == pytest.approx(R.OMEGA_E, rel=1e-3)
