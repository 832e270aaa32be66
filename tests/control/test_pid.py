"""PID: anti-windup against the torque limit, integral action, gravity compensation.

Measured (step 0 -> (0.8, 0.5) rad at 0.5 s, limit (25, 8) N m): overshoot without
anti-windup (1.67, 1.02) rad and no settling in 5 s; back-calculation (0.0002, 0.029) rad,
conditional integration (0.042, 0.041) rad.
"""

import numpy as np
import pytest

from armlab.compare.metrics_extra import overshoot
from armlab.control import make_controller
from armlab.disturbance import Constant, Disturbance
from armlab.errors import ParameterError
from armlab.model import TwoLinkArm
from armlab.sim import SimConfig, simulate
from armlab.trajectory import Setpoint, Step


def _step(anti_windup):
    lim = (25.0, 8.0)
    ref = Step((0.0, 0.0), (0.8, 0.5), 0.5)
    ctrl = make_controller("pid", anti_windup=anti_windup, tau_max=lim)
    return simulate(TwoLinkArm(), ctrl, ref, torque_limit=lim,
                    config=SimConfig(t_final=5.0, transient=2.0), warn=False)  # fmt: skip


def test_anti_windup_limits_the_overshoot_after_saturation():
    target = np.array([0.8, 0.5])
    ov = {aw: overshoot(_step(aw).q, (0, 0), target) for aw in
          ("none", "back_calculation", "conditional")}  # fmt: skip
    assert np.all(ov["none"] > 0.5)
    assert np.all(ov["back_calculation"] < 0.05)
    assert np.all(ov["conditional"] < 0.1)
    r = _step("back_calculation")
    assert np.abs(r.error[-1]).max() < 1e-5
    assert np.all(np.abs(r.tau) <= np.array([25.0, 8.0]) + 1e-12)


def test_integral_action_removes_a_constant_load_and_gravity_is_optional():
    d = Disturbance(Constant(5.0), Constant(-3.0))
    cfg = SimConfig(t_final=6.0, transient=3.0)
    for grav in (True, False):
        r = simulate(TwoLinkArm(), make_controller("pid", gravity=grav), Setpoint(0.4, 0.2), d,
                     q0=(0.4, 0.2), config=cfg, warn=False)  # fmt: skip
        assert np.abs(r.error[r.t >= 4.0]).max() < 1e-6


def test_pid_validation():
    with pytest.raises(ParameterError, match="anti_windup"):
        make_controller("pid", anti_windup="clamp")
    with pytest.raises(ParameterError, match="tau_max"):
        make_controller("pid", tau_max=(0.0, 1.0))


def test_anti_windup_sees_the_actuator_limit_without_its_own_copy():
    """Only the run's ``torque_limit`` is set (no ``tau_max``): the integrator still stops
    winding up, because the law sees the applied torque (``c.tau_applied``)."""
    lim = (25.0, 8.0)
    ref = Step((0.0, 0.0), (0.8, 0.5), 0.5)
    target = np.array([0.8, 0.5])
    cfg = SimConfig(t_final=5.0, transient=2.0)
    ov = {}
    for aw in ("none", "back_calculation", "conditional"):
        r = simulate(TwoLinkArm(), make_controller("pid", anti_windup=aw), ref,
                     torque_limit=lim, config=cfg, warn=False)  # fmt: skip
        ov[aw] = overshoot(r.q, (0, 0), target)
    assert np.all(ov["none"] > 0.5)
    assert np.all(ov["back_calculation"] < 0.05), ov  # measured (0.0002, 0.029) rad
    assert np.all(ov["conditional"] < 0.1), ov  # measured (0.042, 0.041) rad
