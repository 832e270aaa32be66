"""Adaptive and robust-bound controllers: parameter convergence and bound adaptation.

Measured: Slotine-Li from a nominal 40-42 % heavy, sum-of-sines reference, estimates within
2.1 % of ``arm.parameters()`` after 10 s (0.12 % after 20 s).  Robust bound on the thesis
parametric case: rho_hat(10 s) = 0.79 (true ``|phi0 - phi|`` = 0.71), error norm after the
transient 2.9e-3 rad against 4.8e-3 rad with the bound held at 0.
"""

import numpy as np

from armlab.control import make_controller
from armlab.model import TwoLinkArm
from armlab.trajectory import THESIS_SLOW, ExpressionReference

from ._util import final_state

PE = ExpressionReference("0.5*sin(1.3*t) + 0.3*sin(3.1*t)",
                         "0.2 + 0.6*cos(1.7*t) + 0.3*sin(4.3*t)")  # fmt: skip


def test_slotine_li_estimates_converge_to_the_plant_parameters():
    plant = TwoLinkArm()
    nominal = TwoLinkArm(m1=1.0, m2=0.7)  # every parameter 40-42 % off
    ctrl = make_controller("slotine_li", nominal)
    true = plant.parameters()
    assert np.all(np.abs(nominal.parameters() / true - 1) > 0.39)
    state, out = final_state(ctrl, PE, t_final=10.0, plant=plant)
    est = ctrl.estimates(state)
    np.testing.assert_allclose(est, true, rtol=0.05)
    assert np.all(out.metrics["rms_error_after"] < 2e-4)


def test_slotine_li_keeps_exact_parameters():
    ctrl = make_controller("slotine_li")
    state, _ = final_state(ctrl, PE, t_final=2.0)
    np.testing.assert_allclose(ctrl.estimates(state), TwoLinkArm().parameters(), rtol=1e-3)


def test_robust_bound_adapts_rho_and_reduces_the_error():
    plant, nominal = TwoLinkArm(m1=1.2), TwoLinkArm()
    bound = np.linalg.norm(nominal.parameters() - plant.parameters())
    q0 = (0.0, 0.0)
    fixed, out0 = final_state(make_controller("robust_bound", gamma=0.0), THESIS_SLOW,
                              t_final=10.0, plant=plant, q0=q0, qd0=q0)  # fmt: skip
    adapt, out1 = final_state(make_controller("robust_bound"), THESIS_SLOW, t_final=10.0,
                              plant=plant, q0=q0, qd0=q0)  # fmt: skip
    assert fixed[0] == 0.0
    assert 0.5 * bound < adapt[0] < 3.0 * bound
    e0 = np.linalg.norm(out0.metrics["rms_error_after"][0])
    e1 = np.linalg.norm(out1.metrics["rms_error_after"][0])
    assert e1 < 0.75 * e0
