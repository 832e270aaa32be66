"""Defining properties of the sliding-mode family (not only "it tracks").

Numbers measured on the thesis arm at 10 kHz (docs/controllers.md):
* integral_smc: sigma(0) = 0 and max |sigma| = (0.042, 0.053) rad/s < phi on set 2 from a
  0.5 rad initial error; the thesis SMC needs 0.19 s to reach its layer.
* pid_smc: steady error 2e-15 rad under a constant 8 N m load; the linear surface keeps
  phi d / (K lambda) = (0.0083, 0.0105) rad.
* super_twisting: torque variation 110 / 53 N m/s against 3.0e5 / 2.5e5 N m/s for sign-SMC;
  |s| < 1e-5 rad/s and |sdot| < 0.2 rad/s^2 after 5 s.
* terminal_smc: |e| < 1e-3 rad after 0.69 / 0.48 s from a 0.5 rad error, linear surface
  1.72 / 1.57 s; no chattering at rest.
"""

import numpy as np
import pytest

from armlab.disturbance import THESIS_SET_2, Constant, Disturbance
from armlab.trajectory import THESIS_SLOW, Setpoint

from ._util import settling, sim


def test_integral_smc_has_no_reaching_phase():
    r = sim("integral_smc", THESIS_SLOW, THESIS_SET_2, t_final=5.0)
    smc = sim("smc", THESIS_SLOW, THESIS_SET_2, t_final=5.0)
    assert np.all(r.s[0] == 0.0)  # sigma(0) = 0 by construction, whatever the initial error
    assert np.all(np.abs(smc.s[0]) > 0.3)  # the linear surface starts far outside its layer
    phi = np.array([0.1, 0.1])
    assert np.all(np.abs(r.s).max(axis=0) < 0.6 * phi)  # inside the layer from t = 0
    assert np.all(r.metrics["reaching_time"] == 0.0)
    assert smc.metrics["reaching_time"][0] > 0.1


def test_pid_surface_removes_the_steady_error_of_a_constant_load():
    sp, d = Setpoint(0.5, 0.3), Disturbance(Constant(8.0), Constant(8.0))
    pid = sim("pid_smc", sp, d, q0=(0.5, 0.3), t_final=8.0)
    lin = sim("smc", sp, d, q0=(0.5, 0.3), t_final=8.0)
    late = pid.t >= 6.0
    assert np.abs(pid.error[late]).max() < 1e-8
    # linear surface: s -> phi d / K, e -> phi d / (K lambda)
    np.testing.assert_allclose(np.abs(lin.error[-1]), 0.1 * 8 / (np.array([24, 19]) * 4),
                               rtol=1e-3)  # fmt: skip


def test_super_twisting_torque_is_continuous_and_s_sdot_converge():
    st = sim("super_twisting", THESIS_SLOW, THESIS_SET_2, t_final=8.0)
    sign = sim("smc", THESIS_SLOW, THESIS_SET_2, t_final=8.0, switch="sign")
    tv_st, tv_sign = st.metrics["torque_variation"], sign.metrics["torque_variation"]
    assert np.all(tv_st < 1e-3 * tv_sign)  # measured ratio ~ 1 / 2700
    late = st.t >= 5.0
    sdot = np.diff(st.s, axis=0) / np.diff(st.t)[:, None]
    assert np.abs(st.s[late]).max() < 1e-4
    assert np.abs(sdot[late[1:]]).max() < 1.0
    # the integral term is an estimate of the disturbance
    rms = np.sqrt(np.mean((st.estimate[late] - st.disturbance[late]) ** 2, axis=0))
    assert np.all(rms < 0.1)


@pytest.mark.parametrize("band", [1e-3, 1e-4])
def test_terminal_smc_converges_in_finite_time_faster_than_the_linear_surface(band):
    sp = Setpoint(0.5, 0.3)
    kw = dict(q0=(0.0, -0.2), t_final=4.0)
    ts = sim("terminal_smc", sp, **kw)
    lin = sim("smc", sp, **kw)
    t_ts, t_lin = settling(ts.t, ts.error, band), settling(lin.t, lin.error, band)
    assert np.all(t_ts < 0.8) and np.all(t_ts < 0.5 * t_lin)
    # the linear surface's time grows by ln(10) / lambda per decade, the terminal one barely
    rest = ts.t >= 2.0
    assert np.abs(np.diff(ts.tau[rest], axis=0)).sum(axis=0).max() < 1e-3  # no chattering


def test_terminal_smc_rejects_bad_exponents():
    from armlab.control import make_controller
    from armlab.errors import ParameterError

    with pytest.raises(ParameterError, match="p/q"):
        make_controller("terminal_smc", p=7, q=3)
    with pytest.raises(ParameterError, match="odd"):
        make_controller("terminal_smc", p=4, q=3)
