"""How a run ended: status texts, partial trajectories, inputs that are not finite."""

from __future__ import annotations

import numpy as np
import pytest

from armlab.control import make_controller
from armlab.disturbance import Disturbance, Expression
from armlab.errors import ParameterError, ScenarioError, SimulationError
from armlab.model import TwoLinkArm
from armlab.sim import Run, SimConfig, simulate, simulate_batch
from armlab.sim.status import (
    DIVERGED,
    FINISHED,
    STATE_LIMIT,
    STATUS_CODE,
    STATUS_TEXT,
    status_message,
)
from armlab.trajectory import THESIS_SLOW, ExpressionReference

CFG = SimConfig(t_final=0.5, dt=1e-3, control_rate=1e3, transient=0.0)
WILD = dict(Kp=(1e6, 1e6), Kd=(1e5, 1e5))  # diverges within a few samples at 1 kHz


def _wild():
    return make_controller("computed_torque", **WILD)


def test_status_texts_are_defined_once_and_invert():
    assert set(STATUS_TEXT.values()) == {FINISHED, DIVERGED, STATE_LIMIT}
    assert all(STATUS_TEXT[STATUS_CODE[s]] == s for s in STATUS_TEXT.values())
    assert status_message(0, 20.0) == "finished: ran to t_final = 20 s"
    msg = status_message(1, 20.0, 0.25, (np.nan, 1.0, 2.0, 3.0))
    assert msg.startswith("diverged at t = 0.25 s") and "q = [nan, 1] rad" in msg


def test_finished_run_says_so():
    res = simulate(TwoLinkArm(), make_controller("smc"), THESIS_SLOW, config=CFG, warn=False)
    assert res.status == FINISHED and res.success
    assert res.message == "finished: ran to t_final = 0.5 s"
    assert res.t.size == CFG.n_ctrl + 1 and np.isfinite(res.metrics["rms_error"]).all()


def test_failed_run_is_a_result_with_the_trajectory_up_to_the_failure():
    res = simulate(TwoLinkArm(), _wild(), THESIS_SLOW, config=CFG, warn=False)
    assert res.status in (DIVERGED, STATE_LIMIT) and not res.success
    t_fail = res.info["fail_time"]
    assert f"at t = {t_fail:.6g} s" in res.message and res.message.startswith(res.status)
    # every sample before the failure, none after (the loop restarts the arm at rest)
    assert res.t.size == int(round(t_fail / CFG.period)) and res.t[-1] < t_fail
    assert np.isnan(res.metrics["rms_error"]).all()
    # the kept samples are those of the batch's recording, bit for bit
    out = simulate_batch([Run(controller=_wild(), reference=THESIS_SLOW)], CFG,
                         record_stride=1, warn=False)  # fmt: skip
    np.testing.assert_array_equal(res.q, out.trajectories[0:2, : res.t.size, 0].T)
    assert out.status_text[0] == res.status and not out.success[0]
    assert out.message(0) == res.message


def test_raise_on_failure_raises_with_time_and_state():
    with pytest.raises(SimulationError, match=r"(diverged|state_limit) at t = .* q = \["):
        simulate(TwoLinkArm(), _wild(), THESIS_SLOW, config=CFG, warn=False,
                 raise_on_failure=True)  # fmt: skip
    ok = simulate(TwoLinkArm(), make_controller("smc"), THESIS_SLOW, config=CFG, warn=False,
                  raise_on_failure=True)  # fmt: skip
    assert ok.success


def test_batch_result_gives_the_status_texts():
    runs = [
        Run(controller=_wild(), reference=THESIS_SLOW),
        Run(controller=make_controller("computed_torque"), reference=THESIS_SLOW),
    ]
    out = simulate_batch(runs, CFG, warn=False)
    assert out.status_text[1] == FINISHED and out.status_text[0] in (DIVERGED, STATE_LIMIT)
    assert [STATUS_TEXT[c] for c in out.status] == list(out.status_text)
    assert out.success.tolist() == [False, True]
    assert out.message(1) == "finished: ran to t_final = 0.5 s"


def test_record_every_thins_the_trajectory_not_the_metrics():
    smc = make_controller("smc")
    full = simulate(TwoLinkArm(), smc, THESIS_SLOW, config=CFG, warn=False)
    thin = simulate(TwoLinkArm(), smc, THESIS_SLOW, config=CFG, warn=False, record_every=7)
    np.testing.assert_array_equal(thin.t, full.t[::7])
    np.testing.assert_array_equal(thin.tau, full.tau[::7])
    np.testing.assert_array_equal(thin.q_ref, full.q_ref[::7])
    for k, v in full.metrics.items():
        np.testing.assert_array_equal(thin.metrics[k], v)
    with pytest.raises(ParameterError, match="`record_every`"):
        simulate(TwoLinkArm(), smc, THESIS_SLOW, config=CFG, record_every=0)


@pytest.mark.parametrize(
    ("q1", "t_bad", "what"),
    [
        ("1e308*1e308", 0.0, "angle q1 is inf"),
        ("9**9**9**9", 0.0, "angle q1 is inf"),
        ("sqrt(t - 0.5)", 0.0, "angle q1 is nan"),
        ("log(t - 2)", 0.0, "angle q1 is nan"),
        ("1/(t - 0.25)", 0.25, "angle q1 is"),
        ("sqrt(t)", 0.0, "rate qd1 is inf"),
    ],
)
def test_reference_not_finite_is_an_input_error_naming_key_and_time(q1, t_bad, what):
    ref = ExpressionReference(q1, "0")
    with pytest.raises(ParameterError) as info:
        simulate(TwoLinkArm(), make_controller("smc"), ref, config=CFG, warn=False)
    msg = str(info.value)
    assert msg.startswith("`reference.q1` is not finite") and f"at t = {t_bad:g} s" in msg
    assert what in msg


def test_batch_names_the_run_of_a_bad_reference_or_disturbance():
    good = Run(controller=make_controller("smc"), reference=THESIS_SLOW)
    bad_ref = Run(controller=make_controller("smc"), reference=ExpressionReference("0", "log(t)"))
    with pytest.raises(ParameterError, match=r"^`runs\[1\]\.reference\.q2` .* t = 0 s"):
        simulate_batch([good, bad_ref], CFG, warn=False)
    dist = Disturbance(Expression("0"), Expression("1/(t - 0.125)"))
    bad_d = Run(controller=make_controller("smc"), reference=THESIS_SLOW, disturbance=dist)
    with pytest.raises(ParameterError, match=r"^`runs\[2\]\.disturbance\.d2` .* t = 0\.125 s"):
        simulate_batch([good, good, bad_d], CFG, warn=False)


def test_disturbance_not_finite_names_the_argument():
    dist = Disturbance(Expression("sqrt(t - 0.25)"), Expression("0"))
    with pytest.raises(ParameterError, match=r"^`disturbance\.d1` is not finite .* t = 0 s"):
        simulate(TwoLinkArm(), make_controller("smc"), THESIS_SLOW, dist, config=CFG, warn=False)


def test_scenario_names_its_reference_key():
    from armlab.scenarios import load_scenario

    sc = load_scenario("thesis_slow_sign").with_overrides(
        {"reference.q1": "sqrt(t - 0.5)", "sim.t_final": 1.0, "sim.transient": 0.5}
    )
    with pytest.raises(ScenarioError, match=r"^thesis_slow_sign: `reference\.q1` .* t = 0 s"):
        sc.simulate(warn=False)
