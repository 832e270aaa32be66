"""The compiled loop against the plain-Python oracle, and the engine's guarantees."""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
import pytest

from armlab.control import make_controller
from armlab.disturbance import (
    THESIS_SET_1,
    THESIS_SET_3,
    Constant,
    Disturbance,
    Expression,
    Gaussian,
    Sine,
    Step,
    Sum,
    UniformHeld,
    evaluate_term,
)
from armlab.errors import ParameterError, SamplingWarning, SimulationError
from armlab.model import TwoLinkArm
from armlab.scenarios import load_scenario
from armlab.sim import Run, SimConfig, simulate, simulate_batch
from armlab.trajectory import THESIS_FAST, THESIS_SLOW

from .oracle import simulate_oracle

SHORT = SimConfig(t_final=0.5, dt=1e-4, control_rate=1e4, transient=0.2)


@pytest.mark.parametrize("switch", ["sign", "sat", "tanh"])
@pytest.mark.parametrize("n_sub", [1, 5])
def test_compiled_loop_matches_plain_python_oracle(switch, n_sub):
    plant = TwoLinkArm(m1=1.2)
    nominal = TwoLinkArm()
    K, lam, phi = np.array([24.0, 19.0]), np.array([4.0, 4.0]), np.array([0.1, 0.1])
    ctrl = make_controller("smc", nominal=nominal, K=K, lam=lam, phi=phi, switch=switch)
    cfg = SimConfig(t_final=0.3, dt=1e-4, control_rate=1e4 / n_sub, transient=0.1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SamplingWarning)
        res = simulate(plant, ctrl, THESIS_FAST, THESIS_SET_1, q0=(0.35, -0.35), config=cfg)

    def dist(t):
        return np.array([8 * math.sin(t), 8.0])

    t, q, tau = simulate_oracle(plant, nominal, THESIS_FAST, dist, q0=(0.35, -0.35),
                                t_final=0.3, h=1e-4, n_sub=n_sub, K=K, lam=lam, phi=phi,
                                switch=switch)  # fmt: skip
    np.testing.assert_allclose(res.t, t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.q, q, rtol=0, atol=1e-10)
    # sign() flips on rounding-level differences of s; compare torque away from s = 0
    ok = np.abs(res.s) > 1e-6 if switch == "sign" else np.ones_like(res.s, bool)
    np.testing.assert_allclose(res.tau[ok], tau[ok], rtol=0, atol=1e-7)


def test_large_stage_increments_take_the_exact_sincos_and_match_the_oracle():
    # qd0 = 60 rad/s with h = 5 ms gives h/2 qd = 0.15 rad > ROT_MAX: the fast RK4 mode
    # is not valid for this arm, the loop redoes it with a full sincos per stage.
    from armlab.numerics.fastmath import ROT_MAX

    plant, nominal = TwoLinkArm(m1=1.2), TwoLinkArm()
    K, lam, phi = np.array([2.0, 2.0]), np.array([1.0, 1.0]), np.array([1.0, 1.0])
    ctrl = make_controller("smc", nominal=nominal, K=K, lam=lam, phi=phi)
    h, qd0 = 5e-3, (60.0, -50.0)
    assert 0.5 * h * qd0[0] > ROT_MAX
    cfg = SimConfig(t_final=0.3, dt=h, control_rate=1 / h, transient=0.1)
    res = simulate(plant, ctrl, THESIS_FAST, q0=(0.35, -0.35), qd0=qd0, config=cfg)
    t, q, _ = simulate_oracle(plant, nominal, THESIS_FAST, lambda t: np.zeros(2),
                              q0=(0.35, -0.35), qd0=qd0, t_final=0.3, h=h, n_sub=1, K=K,
                              lam=lam, phi=phi, switch="sat")  # fmt: skip
    assert np.abs(res.qd).max() > 2 * ROT_MAX / h  # the fallback was needed
    np.testing.assert_allclose(res.q, q, rtol=0, atol=1e-10)
    # the same arm among slow ones (one block, mostly fast mode) gives the same bits
    fast = Run(plant=plant, controller=ctrl, reference=THESIS_FAST, q0=(0.35, -0.35), qd0=qd0)
    slow = dataclasses.replace(fast, qd0=(0.0, 0.0))
    batch = simulate_batch([slow] * 9 + [fast] + [slow] * 6, cfg)
    assert np.array_equal(batch.final_state[9], np.r_[res.q[-1], res.qd[-1]])
    alone = simulate_batch([slow], cfg)
    assert np.array_equal(batch.final_state[0], alone.final_state[0])


def test_a_batch_may_mix_controllers_and_time_settings():
    other = SimConfig(t_final=0.3, dt=2e-4, control_rate=2.5e3, transient=0.1)
    runs = [Run(controller=make_controller(name), reference=THESIS_SLOW, disturbance=THESIS_SET_3)
            for name in ("smc", "pd_gravity", "smc", "pid")]  # fmt: skip
    runs[2] = dataclasses.replace(runs[2], controller=make_controller("smc", switch="tanh"))
    configs = [SHORT, SHORT, other, other]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SamplingWarning)
        batch = simulate_batch(runs, configs)
        for k, (r, c) in enumerate(zip(runs, configs, strict=True)):
            one = simulate_batch([r], c)
            assert np.array_equal(batch.final_state[k], one.final_state[0])
            for name in one.metrics:
                assert np.array_equal(batch.metrics[name][k], one.metrics[name][0],
                                      equal_nan=True)  # fmt: skip
            n_state = one.final_controller_state.shape[0]
            assert np.array_equal(batch.final_controller_state[:n_state, k],
                                  one.final_controller_state[:, 0])  # fmt: skip
        with pytest.raises(ParameterError, match="needs one time setting"):
            simulate_batch(runs, configs, record_stride=10)
        with pytest.raises(ParameterError, match="`config` has 2 entries for 4 runs"):
            simulate_batch(runs, configs[:2])


def test_loop_metrics_equal_metrics_module():
    res = simulate(TwoLinkArm(), make_controller("smc"), THESIS_SLOW, THESIS_SET_3,
                   config=SimConfig(t_final=2.0, transient=1.0))  # fmt: skip
    again = res.summary(transient=1.0)
    for name, v in res.metrics.items():
        np.testing.assert_allclose(v, again[name], rtol=1e-9, atol=1e-12, err_msg=name)


def test_batch_members_equal_single_runs():
    base = Run(controller=make_controller("smc"), reference=THESIS_SLOW,
               disturbance=THESIS_SET_3)  # fmt: skip
    runs = [dataclasses.replace(base, plant=TwoLinkArm(m1=0.7 + 0.1 * k), seed=k) for k in range(5)]
    runs.append(dataclasses.replace(base, reference=THESIS_FAST, q0=(0.3, -0.3)))
    batch = simulate_batch(runs, SHORT, record_stride=1)
    for k, r in enumerate(runs):
        one = simulate(r.plant, r.controller, r.reference, r.disturbance, q0=r.q0,
                       seed=r.seed, config=SHORT)  # fmt: skip
        np.testing.assert_allclose(batch.trajectories[0:2, :, k].T, one.q, rtol=0, atol=1e-12)
        for name in batch.metrics:  # the loop's; the single run adds its chattering metrics
            np.testing.assert_allclose(batch.metrics[name][k], one.metrics[name], rtol=0,
                                       atol=1e-12)  # fmt: skip


def test_equal_inputs_and_seed_are_bit_identical_and_seed_matters():
    args = (TwoLinkArm(), make_controller("smc"), THESIS_SLOW, THESIS_SET_3)
    a = simulate(*args, seed=7, config=SHORT)
    b = simulate(*args, seed=7, config=SHORT)
    c = simulate(*args, seed=8, config=SHORT)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.tau, b.tau)
    assert not np.array_equal(a.disturbance, c.disturbance)


def test_random_disturbance_repeats_from_seed_and_matches_numpy_reference():
    dist = Disturbance(UniformHeld(-10, 10, 0.05), Sum((Gaussian(1.0, 2.0, 0.02), Sine(3, 5))))
    res = simulate(TwoLinkArm(), make_controller("smc"), THESIS_SLOW, dist, seed=123,
                   config=SHORT)  # fmt: skip
    d1 = evaluate_term(dist.d1, res.t, seed=123, joint=0)
    d2 = evaluate_term(dist.d2, res.t, seed=123, joint=1)
    np.testing.assert_allclose(res.disturbance[:, 0], d1, atol=1e-12)
    np.testing.assert_allclose(res.disturbance[:, 1], d2, atol=1e-12)
    # held for 0.05 s: 10 distinct values over 0.5 s, all inside (-10, 10)
    assert len(np.unique(res.disturbance[:-1, 0])) == 10
    assert np.all(np.abs(res.disturbance[:, 0]) < 10)


def test_deterministic_disturbances_are_applied_exactly():
    dist = Disturbance(Sum((Constant(2.0), Step(0.25, 3.0))), Expression("-10*sin(2*t)"))
    res = simulate(TwoLinkArm(), make_controller("smc"), THESIS_SLOW, dist, config=SHORT)
    expect1 = 2.0 + 3.0 * (res.t >= 0.25)
    np.testing.assert_allclose(res.disturbance[:, 0], expect1, atol=1e-12)
    np.testing.assert_allclose(res.disturbance[:, 1], -10 * np.sin(2 * res.t), atol=1e-12)


def test_torque_limit_is_respected():
    res = simulate(TwoLinkArm(), make_controller("smc"), THESIS_FAST, q0=(0.35, -0.35),
                   torque_limit=(15.0, 5.0), config=SHORT)  # fmt: skip
    assert np.abs(res.tau[:, 0]).max() <= 15.0 + 1e-12
    assert np.abs(res.tau[:, 1]).max() <= 5.0 + 1e-12
    assert np.isclose(np.abs(res.tau[:, 0]).max(), 15.0)


def test_divergence_raises_with_time_and_state_and_batch_goes_on():
    wild = make_controller("computed_torque", Kp=(1e6, 1e6), Kd=(1e5, 1e5))
    cfg = SimConfig(t_final=0.5, dt=1e-3, control_rate=1e3, transient=0.0)
    failed = r"(diverged|state_limit) at t = [0-9.e-]+ s .*q = \["
    with pytest.raises(SimulationError, match=failed):
        simulate(TwoLinkArm(), wild, THESIS_SLOW, config=cfg, warn=False, raise_on_failure=True)
    good = make_controller("computed_torque")
    runs = [
        Run(controller=wild, reference=THESIS_SLOW),
        Run(controller=good, reference=THESIS_SLOW),
    ]
    out = simulate_batch(runs, cfg, warn=False)
    assert out.status.tolist()[0] != 0 and out.status[1] == 0
    assert np.isfinite(out.fail_time[0]) and np.isnan(out.metrics["rms_error"][0]).all()
    assert np.isfinite(out.metrics["rms_error"][1]).all()


def test_sampling_warning_at_1khz_not_at_10khz():
    smc = make_controller("smc")
    with pytest.warns(SamplingWarning, match="too long for the gains"):
        simulate(TwoLinkArm(), smc, THESIS_SLOW,
                 config=SimConfig(t_final=0.1, control_rate=1e3, transient=0.0))  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("error", SamplingWarning)
        simulate(TwoLinkArm(), smc, THESIS_SLOW, config=SimConfig(t_final=0.1, transient=0.0))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"dt": -1.0}, "`dt` must be a finite number > 0"),
        ({"control_rate": 3e3}, "`control_rate` 3000 Hz: the control period must be a whole"),
        ({"t_final": 10.00005}, "`t_final` 10.00005 s must be a whole number"),
        ({"transient": 30.0}, "`transient` must be in"),
    ],
)
def test_bad_config_names_the_field(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        SimConfig(**kwargs)


def test_bad_controller_and_disturbance_parameters_name_the_field():
    with pytest.raises(ParameterError, match=r"`K` must be in \(0, inf\) \(N m\), got \(-1, 2\)"):
        make_controller("smc", K=(-1, 2))
    with pytest.raises(ParameterError, match="`switch` must be one of sign, sat, tanh"):
        make_controller("smc", switch="sgn")
    with pytest.raises(ParameterError, match="unknown controller `nope`"):
        make_controller("nope")
    with pytest.raises(ParameterError, match="`hold` must be > 0"):
        UniformHeld(-1, 1, 0.0)


def test_results_are_frozen_and_export(tmp_path):
    res = simulate(TwoLinkArm(), make_controller("smc"), THESIS_SLOW, config=SHORT)
    with pytest.raises(ValueError):
        res.q[0, 0] = 1.0
    df = res.to_pandas()
    for col in ("t", "q1", "q2", "qd1", "qd2", "q1_ref", "q2_ref", "tau1", "tau2", "d1", "d2",
                "s1", "s2"):  # fmt: skip
        assert col in df.columns
    res.to_csv(tmp_path / "a.csv")
    res.to_parquet(tmp_path / "a.parquet")
    import pandas as pd

    back = pd.read_parquet(tmp_path / "a.parquet")
    np.testing.assert_array_equal(back["q1"].to_numpy(), res.q[:, 0])


def test_one_batch_of_the_seven_thesis_cases_equals_their_single_runs():
    from armlab.scenarios import THESIS_CASES, load_scenario

    scenarios = [
        load_scenario(n).with_overrides({"sim.t_final": 1.0, "sim.transient": 0.5})
        for n in THESIS_CASES
    ]
    assert len(scenarios) == 7
    cfg = scenarios[0].sim_config()
    batch = simulate_batch([s.to_run() for s in scenarios], cfg, record_stride=1)
    for k, sc in enumerate(scenarios):
        one = sc.simulate()
        for row, name in ((0, "q"), (2, "qd"), (6, "tau")):
            got = batch.trajectories[row : row + 2, :, k].T
            np.testing.assert_allclose(got, getattr(one, name), rtol=0, atol=1e-12, err_msg=sc.name)


def test_one_compiled_loop_per_law_whatever_the_batch(monkeypatch):
    """Batch size, recording and disturbances never change the loop's argument types
    (a second signature would compile the whole loop again, about 15 s), in the inlined
    loop of a law and in the generic loop shared by all laws."""
    from armlab.sim import kernels

    ctrl = make_controller("smc")
    base = Run(controller=ctrl, reference=THESIS_SLOW)
    cfg = SimConfig(t_final=0.05, transient=0.0)
    for mode in ("always", "never"):
        monkeypatch.setenv("ARMLAB_INLINE", mode)
        simulate_batch([base], cfg)
        simulate_batch([base] * 3, cfg, record_stride=5)
        simulate_batch([dataclasses.replace(base, disturbance=THESIS_SET_3, q0=(0.1, 0.2),
                                            seed=k) for k in range(70)], cfg)  # fmt: skip
        simulate(TwoLinkArm(m1=1.2), ctrl, THESIS_FAST, THESIS_SET_1, config=cfg)
    law = kernels.law_module(ctrl.compiled_law())
    assert len(kernels._loop_for(law).run_batch.signatures) == 1  # loaded or compiled, once
    assert len(kernels._generic_loop().run_batch.signatures) == 1


def test_generic_and_inlined_loops_give_the_same_bits(monkeypatch):
    """A new law first runs through the loop shared by all laws (no inlining, a second to
    compile); the inlined loop of that law must give the same numbers, bit for bit."""
    runs = [load_scenario(c).to_run() for c in ("thesis_dist3", "thesis_parametric")]
    cfg = SimConfig(t_final=0.5, transient=0.25)
    out = {}
    for mode in ("always", "never"):
        monkeypatch.setenv("ARMLAB_INLINE", mode)
        out[mode] = simulate_batch(runs, cfg, record_stride=10, warn=False)
    for key, v in out["always"].metrics.items():
        np.testing.assert_array_equal(v, out["never"].metrics[key], err_msg=key)
    np.testing.assert_array_equal(out["always"].trajectories, out["never"].trajectories)
