"""The unmodelled dynamics (actuator, delays, sensors, Stribeck friction) in the loop.

Each part is switched on alone and compared with ``tests/sim/oracle.py``'s plain-Python
simulation of the same equations (written in the physical variables of docs/model.md
section 8, RK4 of the whole state with the same step).  The extended loop variant must
give the runs with everything off the numbers of the plain loop bit for bit, and seeded
sensor noise must not depend on threads or on how a batch is split.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from armlab.control import make_controller
from armlab.errors import ParameterError, ScenarioError
from armlab.model import TwoLinkArm
from armlab.model.unmodelled import Actuator, Delay, Friction, Sensor, Unmodelled
from armlab.scenarios import validate
from armlab.sim import Run, SimConfig, simulate, simulate_batch
from armlab.trajectory import THESIS_FAST

from .oracle import gauss, simulate_oracle_unmodelled

K, LAM, PHI = np.array([24.0, 19.0]), np.array([4.0, 4.0]), np.array([0.1, 0.1])
NOMINAL = TwoLinkArm()
CTRL = make_controller("smc", nominal=NOMINAL, K=K, lam=LAM, phi=PHI, switch="sat")
CFG = SimConfig(t_final=0.3, dt=1e-4, control_rate=2e3, transient=0.1)
SHORT = SimConfig(t_final=0.1, dt=1e-4, control_rate=2e3, transient=0.05)
Q0 = (0.35, -0.35)

CASES = {
    "first_order": Unmodelled(actuator=Actuator(model="first_order", time_constant=[0.004, 0.002])),
    "second_order": Unmodelled(actuator=Actuator(model="second_order", natural_frequency=400.0,
                                                 damping=[0.5, 0.9])),
    "dc_motor": Unmodelled(actuator=Actuator(model="dc_motor", gear_ratio=[40.0, 30.0])),
    "rate_limit": Unmodelled(actuator=Actuator(rate_limit=[300.0, 200.0])),
    "command_delay": Unmodelled(delay=Delay(command_periods=3)),
    "measurement_delay": Unmodelled(delay=Delay(measurement_periods=2)),
    "encoder_noise": Unmodelled(sensor=Sensor(counts_per_rev=4096, angle_noise=[1e-4, 2e-4],
                                              rate_noise=0.01)),
    "difference_velocity": Unmodelled(sensor=Sensor(velocity="difference",
                                                    velocity_cutoff=[150.0, 80.0])),
    "stribeck": Unmodelled(friction=Friction(fs=[3.0, 2.0], vs=0.05, coulomb_eps=[0.01, 0.02])),
}  # fmt: skip


@pytest.mark.parametrize("name", list(CASES))
def test_each_part_alone_matches_the_oracle(name):
    um = CASES[name]
    plant = TwoLinkArm(m1=1.2, b1=0.3, fc1=1.0, fc2=0.5)
    res = simulate(plant, CTRL, THESIS_FAST, q0=Q0, config=SHORT, unmodelled=um, seed=7,
                   warn=False)  # fmt: skip
    ref = simulate_oracle_unmodelled(
        plant, NOMINAL, THESIS_FAST, q0=Q0, t_final=SHORT.t_final, h=SHORT.dt, n_sub=SHORT.n_sub,
        K=K, lam=LAM, phi=PHI, switch="sat", unmodelled=um, seed=7,
    )  # fmt: skip
    assert res.success
    np.testing.assert_allclose(res.t, ref["t"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.q, ref["q"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(res.qd, ref["qd"], rtol=0, atol=1e-7)
    np.testing.assert_allclose(res.tau, ref["tau"], rtol=0, atol=1e-6)
    np.testing.assert_allclose(res.tau_applied, ref["tau_act"], rtol=0, atol=1e-6)
    np.testing.assert_allclose(res.q_meas, ref["q_meas"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(res.qd_meas, ref["qd_meas"], rtol=0, atol=1e-6)
    # the part changed the run (the comparison is not between two plain runs)
    plain = simulate(plant, CTRL, THESIS_FAST, q0=Q0, config=SHORT, warn=False)
    assert np.abs(plain.q - res.q).max() > 1e-7


def test_actuator_lag_and_delay_act_as_stated():
    """Independent of the oracle: the first sample's applied torque is zero with a lag
    (the actuator starts at rest) and the command with a delay of d periods arrives d
    samples later."""
    d = 4
    res = simulate(TwoLinkArm(), CTRL, THESIS_FAST, q0=Q0, config=CFG, warn=False,
                   unmodelled=Unmodelled(delay=Delay(command_periods=d)))  # fmt: skip
    np.testing.assert_array_equal(res.tau_applied[:d], 0.0)
    np.testing.assert_array_equal(res.tau_applied[d:], res.tau[:-d])
    lag = simulate(TwoLinkArm(), CTRL, THESIS_FAST, q0=Q0, config=CFG, warn=False,
                   unmodelled=CASES["first_order"])  # fmt: skip
    np.testing.assert_array_equal(lag.tau_applied[0], 0.0)
    # a first-order lag moves towards the held command and never overshoots it in a step
    gap0 = lag.tau[:-1] - lag.tau_applied[:-1]
    gap1 = lag.tau[:-1] - lag.tau_applied[1:]
    assert np.all(np.abs(gap1) <= np.abs(gap0) + 1e-9)


def test_noise_is_the_seeded_counter_stream():
    """Angle noise at sample k is angle_noise * N(seed, stream 4 + joint, k)."""
    um = Unmodelled(sensor=Sensor(angle_noise=1e-3))
    res = simulate(TwoLinkArm(), CTRL, THESIS_FAST, q0=Q0, config=CFG, warn=False,
                   unmodelled=um, seed=11)  # fmt: skip
    z = np.array([[gauss(11, 4 + j, k) for j in range(2)] for k in range(res.t.size)])
    np.testing.assert_allclose(res.q_meas - res.q, 1e-3 * z, rtol=0, atol=1e-15)


def _runs():
    plant = TwoLinkArm(fc1=0.5)
    base = Run(plant=plant, controller=CTRL, reference=THESIS_FAST, q0=Q0, seed=3)
    on = Unmodelled(actuator=Actuator(model="second_order", rate_limit=500.0),
                    delay=Delay(command_periods=1, measurement_periods=1),
                    sensor=Sensor(counts_per_rev=2**14, angle_noise=1e-4, rate_noise=0.02,
                                  velocity="difference"),
                    friction=Friction(fs=1.0, coulomb_eps=0.01))  # fmt: skip
    runs = []
    for k in range(20):
        r = dataclasses.replace(base, seed=k, q0=(0.35 + 0.01 * k, -0.35))
        runs.append(dataclasses.replace(r, unmodelled=on) if k % 3 else r)
    return runs


def test_arms_with_everything_off_give_the_plain_loops_bits_in_an_extended_batch():
    runs = _runs()
    cfg = dataclasses.replace(CFG, t_final=0.2)
    batch = simulate_batch(runs, cfg, record_stride=1, warn=False)
    off = [k for k in range(len(runs)) if not runs[k].unmodelled.active]
    plain = simulate_batch([runs[k] for k in off], cfg, record_stride=1, warn=False)
    assert np.array_equal(batch.trajectories[:, :, off], plain.trajectories, equal_nan=True)
    assert np.array_equal(batch.final_state[off], plain.final_state)
    for key in batch.metrics:
        assert np.array_equal(batch.metrics[key][off], plain.metrics[key], equal_nan=True)
    # the plain loop reports the true state as measured and the command as applied
    np.testing.assert_array_equal(plain.measured[0:4], plain.trajectories[0:4])
    np.testing.assert_array_equal(batch.measured[4:6, :, off], plain.trajectories[6:8])


def test_noise_does_not_depend_on_threads_or_batch_splits():
    runs = _runs()
    cfg = dataclasses.replace(CFG, t_final=0.2)
    one = simulate_batch(runs, cfg, record_stride=4, threads=1, warn=False)
    two = simulate_batch(runs, cfg, record_stride=4, threads=2, warn=False)
    assert np.array_equal(one.measured, two.measured)
    assert np.array_equal(one.final_state, two.final_state)
    part = simulate_batch(runs[7:13], cfg, record_stride=4, threads=1, warn=False)
    assert np.array_equal(one.measured[:, :, 7:13], part.measured)
    assert np.array_equal(one.trajectories[:, :, 7:13], part.trajectories, equal_nan=True)


def test_a_run_gives_the_same_bits_alone_as_beside_arms_that_take_other_paths():
    # Alone, a run with a sensor and delays only takes the plain RK4 step and block-wide
    # delay slots, and one with an actuator only the extended step without the Stribeck
    # and tanh terms; in one block with a Stribeck run and with other delays they take the
    # full extended step and per-arm slots.  Each path must give the same numbers.
    plant = TwoLinkArm(fc1=0.5)
    base = Run(plant=plant, controller=CTRL, reference=THESIS_FAST, q0=Q0, seed=5)
    sensed = Unmodelled(delay=Delay(command_periods=2, measurement_periods=1),
                        sensor=Sensor(counts_per_rev=2**14, angle_noise=1e-4))  # fmt: skip
    parts = [
        sensed,
        Unmodelled(delay=Delay(command_periods=1)),
        Unmodelled(
            actuator=Actuator(model="first_order", rate_limit=800.0),
            friction=Friction(fs=0.8, coulomb_eps=0.02),
        ),  # fmt: skip
        Unmodelled(sensor=Sensor(velocity="difference"), delay=Delay(measurement_periods=3)),
        Unmodelled(actuator=Actuator(model="dc_motor")),  # rotor inertia on the diagonal
    ]
    runs = [dataclasses.replace(base, seed=k, unmodelled=u) for k, u in enumerate(parts)]
    cfg = dataclasses.replace(CFG, t_final=0.15)
    mixed = simulate_batch(runs, cfg, record_stride=1, threads=1, warn=False)
    for k, run in enumerate(runs):
        alone = simulate_batch([run], cfg, record_stride=1, threads=1, warn=False)
        assert np.array_equal(mixed.trajectories[:, :, k], alone.trajectories[:, :, 0],
                              equal_nan=True), k  # fmt: skip
        assert np.array_equal(mixed.measured[:, :, k], alone.measured[:, :, 0]), k
        assert np.array_equal(mixed.final_state[k], alone.final_state[0]), k
        for key in mixed.metrics:
            assert np.array_equal(mixed.metrics[key][k], alone.metrics[key][0],
                                  equal_nan=True), (k, key)  # fmt: skip


@pytest.mark.parametrize(
    ("table", "words"),
    [
        ({"actuator": {"model": "third_order"}}, ["`actuator.model`", "first_order"]),
        ({"actuator": {"time_constant": -1.0}}, ["`actuator.time_constant`", "> 0"]),
        ({"actuator": {"damping": [0.7, 0.7, 0.7]}}, ["`actuator.damping`"]),
        ({"delay": {"command_periods": 1.5}}, ["`delay.command_periods`", "integer"]),
        ({"delay": {"measurement_periods": -2}}, ["`delay.measurement_periods`", "[0, 10000]"]),
        ({"sensor": {"velocity": "estimated"}}, ["`sensor.velocity`", "difference"]),
        ({"sensor": {"angle_noise": -0.1}}, ["`sensor.angle_noise`", ">= 0"]),
        ({"plant": {"fc1": 2.0, "fs1": 1.0}}, ["`plant.fs1`", "fc1"]),
        ({"plant": {"vs2": 0.0}}, ["`plant.vs2`", "> 0"]),
        ({"nominal": {"fs1": 1.0}}, ["`nominal.fs1`", "[plant]"]),
        ({"actuator": {"modle": "none"}}, ["`actuator.modle`", "unknown key"]),
    ],
)  # fmt: skip
def test_bad_keys_are_named(table, words):
    with pytest.raises(ScenarioError) as info:
        validate(table, "case.toml")
    msg = str(info.value)
    assert msg.startswith("case.toml: ") and "\n" not in msg
    for w in words:
        assert w in msg, (w, msg)


def test_scenario_tables_build_the_run_round_trip_and_take_overrides():
    sc = validate({
        "plant": {"fs1": 2.0, "vs1": 0.02, "coulomb_eps": 0.01},
        "actuator": {"model": "first_order", "time_constant": [0.01, 0.02]},
        "delay": {"command_periods": 2},
        "sensor": {"counts_per_rev": 4096, "velocity": "difference"},
    })  # fmt: skip
    um = sc.to_run().unmodelled
    assert um.actuator.time_constant == (0.01, 0.02)
    assert um.delay.command_periods == 2 and um.friction.fs == (2.0, 0.0)
    assert um.friction.coulomb_eps == (0.01, 0.01) and um.sensor.velocity == "difference"
    import tomllib

    again = validate(tomllib.loads(sc.to_toml()))
    assert again.to_run().unmodelled == um
    moved = sc.with_overrides({"actuator.time_constant": 0.005, "delay.measurement_periods": 1,
                               "sensor.angle_noise": 1e-3})  # fmt: skip
    new = moved.to_run().unmodelled
    assert new.actuator.time_constant == (0.005, 0.005) and new.delay.measurement_periods == 1
    off = validate({}).to_run().unmodelled
    assert not off.active and "actuator" not in validate({}).to_dict()


def test_api_errors_name_the_field():
    with pytest.raises(ParameterError, match=r"`actuator.rate_limit`"):
        Actuator(rate_limit=0.0)
    with pytest.raises(ParameterError, match=r"`runs\[0\].plant.fs1`"):
        simulate_batch(
            [
                Run(
                    plant=TwoLinkArm(fc1=2.0),
                    controller=CTRL,
                    reference=THESIS_FAST,
                    unmodelled=Unmodelled(friction=Friction(fs=1.0)),
                )
            ],
            CFG,
            warn=False,
        )
    assert math.isinf(Actuator().rate_limit[0])


SWEEP = """
name = "unmodelled"
base = "thesis_slow_sat"
root_seed = 5
n_samples = 2
chunk_size = {chunk}

[overrides]
"sim.t_final" = 0.2
"sim.transient" = 0.1
"sim.dt" = 2e-4
"sim.control_rate" = 5000.0
"sensor.angle_noise" = 1e-3
"sensor.velocity" = "difference"

[[grid]]
path = "delay.command_periods"
values = [0, 2]

[[grid]]
path = "actuator.model"
values = ["none", "first_order"]

[[random]]
path = "seed"
distribution = "integers"
"""


def test_sweeps_over_the_new_keys_repeat_whatever_the_chunks(tmp_path):
    import pyarrow.parquet as pq

    from armlab.batch import run_sweep

    tables = []
    for name, chunk, workers in (("a", 8, None), ("b", 3, None)):
        study = tmp_path / f"{name}.toml"
        study.write_text(SWEEP.format(chunk=chunk), encoding="utf-8")
        out = run_sweep(study, tmp_path / name, workers=workers, progress=False)
        tables.append(pq.read_table(out).to_pandas())
    a = tables[0]
    assert len(a) == 8 and a["status"].eq("finished").all()
    cols = [c for c in a.columns if c.startswith(("rms_error", "max_error", "torque_"))]
    for other in tables[1:]:
        assert np.array_equal(a[cols].to_numpy(), other[cols].to_numpy(), equal_nan=True)
    # the delay and the actuator changed the runs
    assert a["rms_error_1"].nunique() == len(a)


def test_the_step_check_refuses_the_lag_that_blows_up_and_runs_the_one_that_does_not():
    """Independent of the check: the oracle's own RK4 of a 3e-5 s lag at h = 1e-4 s blows
    up within 5 ms, that of 4e-5 s follows the command; the loop refuses the first before
    it starts and runs the second as the oracle does."""
    cfg = dataclasses.replace(SHORT, t_final=0.005, transient=0.0)
    for T, blows_up in ((4e-5, False), (3e-5, True)):
        um = Unmodelled(actuator=Actuator(model="first_order", time_constant=T))
        with np.errstate(all="ignore"):
            ref = simulate_oracle_unmodelled(
                TwoLinkArm(), NOMINAL, THESIS_FAST, q0=Q0, t_final=cfg.t_final, h=cfg.dt,
                n_sub=cfg.n_sub, K=K, lam=LAM, phi=PHI, switch="sat", unmodelled=um,
            )  # fmt: skip
        command = np.abs(ref["tau"][:5]).max()
        peak = np.abs(ref["tau_act"]).max()
        if blows_up:
            assert not peak < 1e6 * command  # inf or nan counts as blown up
            with pytest.raises(ParameterError, match=r"`actuator.time_constant`.*`sim.dt`"):
                simulate(TwoLinkArm(), CTRL, THESIS_FAST, q0=Q0, config=cfg, unmodelled=um,
                         warn=False)  # fmt: skip
        else:
            assert peak < 2 * command
            res = simulate(TwoLinkArm(), CTRL, THESIS_FAST, q0=Q0, config=cfg, unmodelled=um,
                           warn=False)  # fmt: skip
            assert res.success
            np.testing.assert_allclose(res.tau_applied, ref["tau_act"], rtol=0, atol=1e-6)


def test_the_friction_check_refuses_the_eps_whose_rates_never_settle():
    """Independent of the check: the oracle's own RK4 of the held arm (fc = 1 N m,
    h = 1e-4 s, a small initial rate) keeps oscillating near rest with eps = 3.5e-4 rad/s
    and settles with 4.5e-4; the check's bound lies between them, refuses the first and
    runs the second."""
    from armlab.model.dynamics import plant_row
    from armlab.model.unmodelled import friction_step_problem
    from armlab.scenarios import load_scenario

    run = load_scenario("hold_fixed").to_run()
    arm = TwoLinkArm(fc1=1.0, fc2=1.0)
    why = friction_step_problem(plant_row(arm), Unmodelled(friction=Friction(coulomb_eps=4e-4)),
                                1e-4, 1e-4)  # fmt: skip
    bound = float(why.split("`coulomb_eps` >= (")[1].split(",")[0])
    assert 3.5e-4 < bound < 4.5e-4
    cfg = SimConfig(t_final=0.1, dt=1e-4, control_rate=2e3, transient=0.0)
    for eps, settles in ((3.5e-4, False), (4.5e-4, True)):
        um = Unmodelled(friction=Friction(coulomb_eps=eps))
        ref = simulate_oracle_unmodelled(
            arm, NOMINAL, run.reference, q0=run.q0, qd0=(2e-5, -2e-5), t_final=cfg.t_final,
            h=cfg.dt, n_sub=cfg.n_sub, K=K, lam=LAM, phi=PHI, switch="sat", unmodelled=um,
        )  # fmt: skip
        late = np.abs(ref["qd"][-40:]).max()
        kw = dict(q0=run.q0, qd0=(2e-5, -2e-5), config=cfg, unmodelled=um, warn=False)
        if settles:
            assert late < 1e-7
            assert simulate(arm, CTRL, run.reference, **kw).success
        else:
            assert late > 1e-5
            with pytest.raises(ParameterError, match=r"`plant.coulomb_eps`.*instead of settling"):
                simulate(arm, CTRL, run.reference, **kw)
