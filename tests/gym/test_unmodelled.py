"""The scenario's actuator, delays and Stribeck friction in the environments (issue 12
item 4): a residual environment with zero action repeats :func:`armlab.sim.simulate` of the
same scenario bit for bit with every part on, the parts act as their equations say
(independent derivations: the delay in whole action periods, the first-order lag's
exponential, the rate limit's ramp), the actuator and the delay buffers start afresh at
every episode, and bad values are refused by name.

The vector environment against single ones with these parts on is in ``test_envs.py``
(parametrised).  Every run here is at most 0.2 s of the thesis arm; they share the one
compiled step, the ``smc`` law and the extended ``smc`` loop the sensor tests compile.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from scipy.optimize import brentq

from armlab.errors import ParameterError, ScenarioError
from armlab.gym import ArmReachEnv, ArmTrackEnv, ArmTrackVectorEnv
from armlab.gym.envs import REACH_SCENARIO
from armlab.scenarios import Scenario, load_scenario

SHORT = {"sim.t_final": 0.2, "sim.transient": 0.0}

#: Every part at once: second-order actuator behind a rate limit, command delay 2,
#: measurement delay 1, Stribeck friction with a regularised sign, and a sensor.
FULL = {
    "actuator.model": "second_order", "actuator.natural_frequency": [300.0, 250.0],
    "actuator.damping": 0.7, "actuator.rate_limit": [3000.0, 2000.0],
    "delay.command_periods": 2, "delay.measurement_periods": 1,
    "plant.fc1": 0.2, "plant.fc2": 0.1, "plant.fs1": 0.5, "plant.fs2": 0.3,
    "plant.vs1": 0.05, "plant.vs2": 0.02, "plant.coulomb_eps": 0.01,
    "sensor.counts_per_rev": 4096, "sensor.angle_noise": [1e-4, 2e-4],
    "sensor.rate_noise": [0.02, 0.01], "sensor.velocity": "difference",
    "sensor.velocity_cutoff": 150.0,
}  # fmt: skip
#: A DC motor behind its current loop (rotor inertia reflected to the joint) and delays.
MOTOR = {"actuator.model": "dc_motor", "actuator.gear_ratio": [50.0, 30.0],
         "delay.command_periods": 1, "delay.measurement_periods": 3}  # fmt: skip


def scenario(name: str = "thesis_dist2", **overrides):
    return load_scenario(name).with_overrides({**SHORT, **overrides})


def _episode(env, actions, seed=3):
    """The infos of a reset and one step per action."""
    _, info = env.reset(seed=seed)
    rows = [info]
    for a in actions:
        rows.append(env.step(a)[4])
    return rows


def _stack(rows, key):
    return np.array([r[key] for r in rows])


@pytest.mark.parametrize("parts", [FULL, MOTOR], ids=["second_order_delays_stribeck_sensor",
                                                      "dc_motor_delays"])  # fmt: skip
def test_residual_smc_with_zero_action_is_simulate_bit_for_bit_with_actuator_and_delays(parts):
    sc = scenario(**parts, torque_limit=[40.0, 30.0])
    env = ArmTrackEnv(scenario=sc, residual="smc")
    rows = _episode(env, [np.zeros(2)] * env.episode_steps)
    res = sc.with_overrides({"seed": rows[0]["seed"]}).simulate(config=env.config, warn=False)
    assert res.status == "finished" and res.t.size == len(rows)
    state = _stack(rows, "state")
    np.testing.assert_array_equal(state[:, :2], res.q)
    np.testing.assert_array_equal(state[:, 2:], res.qd)
    # what the law got and the policy sees: after the sensor and the measurement delay
    measured = _stack(rows, "measured")
    np.testing.assert_array_equal(measured[:, :2], res.q_meas)
    np.testing.assert_array_equal(measured[:, 2:], res.qd_meas)
    np.testing.assert_array_equal(_stack(rows, "disturbance"), res.disturbance)
    # the command and the torque at the joint over each period (recorded at its start)
    command = _stack(rows[1:], "torque")
    applied = _stack(rows[1:], "applied_torque")
    np.testing.assert_array_equal(command, res.tau[:-1])
    np.testing.assert_array_equal(applied, res.tau_applied[:-1])
    # the parts acted: the torque at the joint is neither the command nor late by the delay
    d = parts["delay.command_periods"]
    np.testing.assert_array_equal(applied[:d], 0.0)  # before the first command arrives
    assert np.abs(applied[d:] - command[:-d]).max() > 0.1
    m = parts["delay.measurement_periods"]
    np.testing.assert_array_equal(
        measured[: m + 1, :2], np.broadcast_to(measured[0, :2], (m + 1, 2))
    )


@pytest.mark.parametrize("env_cls, sc", [(ArmTrackEnv, scenario(**FULL)),
                                         (ArmReachEnv, Scenario.from_dict(REACH_SCENARIO)
                                          .with_overrides({**SHORT, **MOTOR}))])  # fmt: skip
def test_check_env_passes_with_actuator_delays_and_stribeck(env_cls, sc):
    check_env(env_cls(scenario=sc), skip_render_check=True)
    check_env(env_cls(scenario=sc, residual="smc"), skip_render_check=True)


def test_an_action_first_moves_the_arm_d_periods_later_and_the_policy_sees_it_m_later():
    d, m, n = 3, 2, 5
    sc = scenario("thesis_slow_sat", **{"delay.command_periods": d,
                                        "delay.measurement_periods": m})  # fmt: skip
    quiet = _episode(ArmTrackEnv(scenario=sc), [np.zeros(2)] * 15)
    kick = [np.zeros(2)] * 15
    kick[n] = np.array([0.8, -0.6])  # the action of sample n (the (n + 1)-th step)
    moved = _episode(ArmTrackEnv(scenario=sc), kick)
    x0, x1 = _stack(quiet, "state"), _stack(moved, "state")
    # instant c is after c steps: the command of sample n acts over period n + d
    np.testing.assert_array_equal(x1[: n + d + 1], x0[: n + d + 1])
    assert np.all(x1[n + d + 1, 2:] != x0[n + d + 1, 2:])  # both joints accelerated
    u = _stack(moved, "applied_torque")  # at the start of the period before instant c
    np.testing.assert_array_equal(u[n + d + 1], 50.0 * kick[n])
    np.testing.assert_array_equal(np.delete(u, n + d + 1, axis=0), 0.0)
    # the policy's view (no sensor): the true state of m action periods ago, the first
    # one before that
    seen = _stack(moved, "measured")
    np.testing.assert_array_equal(seen[m:], x1[:-m])
    np.testing.assert_array_equal(seen[:m], np.broadcast_to(x1[0], (m, 4)))


def test_first_order_lag_and_rate_limit_follow_their_equations():
    T, rate, u = 0.005, 2000.0, np.array([20.0, -12.0])
    lag = ArmTrackEnv(scenario=scenario("thesis_slow_sat", **{
        "actuator.model": "first_order", "actuator.time_constant": T}))  # fmt: skip
    ramp = ArmTrackEnv(scenario=scenario("thesis_slow_sat", **{"actuator.rate_limit": rate}))
    a = u / 50.0  # tau_max: the default 50 N m per unit action
    tc = lag.config.period
    k = np.arange(1, 41)
    # torque at the joint at sample k - 1 of a step command from sample 0
    applied = _stack(_episode(lag, [a] * 40)[1:], "applied_torque")
    # T tau' = u - tau, tau(0) = 0: tau = u (1 - exp(-t / T)); the classical RK4 of step h
    # multiplies tau - u by R(z) = 1 - z + z^2/2 - z^3/6 + z^4/24, z = h / T, per step
    n = (k - 1)[:, None] * lag.config.n_sub
    z = lag.config.h / T
    r = 1.0 - z + z**2 / 2 - z**3 / 6 + z**4 / 24
    np.testing.assert_allclose(applied, u * (1.0 - r**n), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(applied, u * (1.0 - np.exp(-n * z)), rtol=1e-7, atol=1e-12)
    applied = _stack(_episode(ramp, [a] * 40)[1:], "applied_torque")
    expect = np.sign(u) * np.minimum(np.abs(u), rate * (k - 1)[:, None] * tc)
    np.testing.assert_allclose(applied, expect, rtol=1e-12, atol=1e-12)
    assert applied[0, 0] == 0.0 and applied[-1, 0] == u[0]  # ramped from rest to the command


def test_actuator_and_delay_buffers_restart_at_rest_every_episode():
    sc = scenario(**FULL)
    env = ArmTrackEnv(scenario=sc, residual="smc")
    actions = list(np.random.default_rng(1).uniform(-1, 1, (30, 2)))
    first = _episode(env, actions, seed=9)
    assert np.abs(env.unwrapped._arms.actuator_state()).max() > 1.0  # it was moving
    again = _episode(env, actions, seed=9)  # the same env: state left by the last episode
    np.testing.assert_array_equal(again[0]["applied_torque"], 0.0)
    for a, b in zip(first, again, strict=True):
        for key in ("state", "measured", "torque", "applied_torque"):
            np.testing.assert_array_equal(a[key], b[key])
    env.reset(seed=9)
    np.testing.assert_array_equal(env.unwrapped._arms.actuator_state(), 0.0)
    # reset(options=...) to a scenario without them, and back
    env.reset(options={"scenario": scenario()})
    np.testing.assert_array_equal(env.unwrapped._arms.actuator_state(), 0.0)
    env.reset(seed=9, options={"scenario": sc})
    np.testing.assert_array_equal(env.step(actions[0])[4]["state"], first[1]["state"])


def test_below_the_breakaway_torque_the_joint_creeps_at_the_regularised_signs_rate():
    # the arm hanging down (gravity nearly balanced), joint 1 pushed by tau < fs: the
    # friction F(v) = (fc + (fs - fc) exp(-(v / vs)^2)) tanh(v / eps) + b v balances the
    # torque less gravity at the creep rate v (docs/model.md section 8, the thesis arm:
    # point masses at the tips); above fs the joint breaks away.  eps keeps the joints'
    # friction stiffness within RK4's stability at h = 1e-4 s (|h dF/dv / m| < 2.8).
    fc, fs, vs, eps, tau = 1.0, 4.0, 0.05, 3e-3, 3.0
    parts = {"initial.q": [-math.pi / 2, 0.0], "plant.fc1": fc, "plant.fc2": fc,
             "plant.fs1": fs, "plant.fs2": fs, "plant.vs1": vs, "plant.vs2": vs,
             "plant.coulomb_eps": eps}  # fmt: skip
    env = ArmTrackEnv(scenario=scenario("thesis_slow_sat", **parts), tau_max=10.0)
    arm = env.scenario.plant.arm()
    env.reset(seed=0)
    for _ in range(50):
        info = env.step(np.array([tau / 10.0, 0.0]))[4]
    q1, q2 = info["state"][:2]
    grav = (arm.m1 + arm.m2) * arm.g * arm.l1 * math.cos(q1) + arm.m2 * arm.g * arm.l2 * math.cos(
        q1 + q2
    )

    def balance(v):
        level = fc + (fs - fc) * math.exp(-((v / vs) ** 2))
        return level * math.tanh(v / eps) + arm.b1 * v - (tau - grav)

    creep = brentq(balance, 0.0, 10 * eps, xtol=1e-15)
    assert creep < 2 * eps  # within the regularised sign's width: held, not broken away
    assert info["state"][2] == pytest.approx(creep, rel=1e-3)
    for _ in range(50):
        info = env.step(np.array([0.5, 0.0]))[4]  # 5 N m > fs
    assert info["state"][2] > 10 * creep


def test_bad_values_are_refused_by_name():
    sc = {"name": "stick", "sim": {"t_final": 0.1, "transient": 0.0},
          "plant": {"fc1": 1.0, "fs1": 0.5}}  # fmt: skip
    msg = r"`plant.fs1`: value 0.5 is invalid: must be >= the Coulomb level `fc1` = 1 N m"
    with pytest.raises(ScenarioError, match=msg):
        ArmTrackEnv(scenario=sc)
    env = ArmTrackEnv(scenario=scenario())
    with pytest.raises(ScenarioError, match=msg):
        env.reset(options={"scenario": sc})
    with pytest.raises(ScenarioError, match=r"`delay.command_periods`: value -1 is invalid"):
        scenario(**{"delay.command_periods": -1})


def test_delay_buffers_over_the_memory_budget_are_refused(monkeypatch):
    monkeypatch.setenv("ARMLAB_MEMORY_LIMIT", "1MB")
    with pytest.raises(
        ParameterError,
        match=r"`delay.command_periods` = 1000 and "
        r"`delay.measurement_periods` = 0 for 64 arms",
    ):
        ArmTrackVectorEnv(64, scenario=scenario(**{"delay.command_periods": 1000}))
    ArmTrackVectorEnv(64, scenario=scenario(**{"delay.command_periods": 100}))  # 0.15 MB


def test_a_diverged_arm_keeps_its_actuator_state_of_the_periods_start():
    sc = scenario("thesis_slow_sat", **{"actuator.model": "first_order",
                                        "actuator.time_constant": 0.001})  # fmt: skip
    env = ArmTrackEnv(scenario=sc, tau_max=1e6)
    env.reset(seed=0)
    arms = env.unwrapped._arms
    before = arms.actuator_state()
    for _ in range(env.episode_steps):
        state = arms.state()
        obs, r, te, tr, info = env.step(np.ones(2))
        if te:
            break
        before = arms.actuator_state()
    assert te and np.abs(before).max() > 1e4  # the lag's torque was far up its way
    np.testing.assert_array_equal(arms.actuator_state(), before)
    np.testing.assert_array_equal(info["state"], state[0])


def test_the_threaded_step_gives_the_serial_steps_bits_with_every_part_on(monkeypatch):
    # Steps of PARALLEL_MIN_ARMS arms or more run their blocks on numba threads
    # (kernel.step_arms), smaller ones in the calling thread (step_arms_serial).  Three
    # blocks here (the last one partial), residual SMC, autoresets: the same transitions.
    from armlab.gym import arms

    n, steps = 130, 12
    kw = {"scenario": scenario("thesis_dist3", **FULL), "physics_steps": 4,
          "max_episode_steps": 5, "residual": "smc"}  # fmt: skip
    actions = np.random.default_rng(1).uniform(-1, 1, (steps, n, 2))

    def rollout():
        envs = ArmTrackVectorEnv(n, **kw)
        out = [envs.reset(seed=7)[0]]
        for a in actions:
            out.extend(envs.step(a)[:4])
        return out

    serial = rollout()
    monkeypatch.setattr(arms, "PARALLEL_MIN_ARMS", 1)
    threaded = rollout()
    assert "parallel" in arms._entry  # the threaded step did run
    for a, b in zip(serial, threaded, strict=True):
        np.testing.assert_array_equal(a, b)
    trunc = np.array(serial[4::4])
    assert trunc[4].all() and not trunc[5].any()  # the episodes restarted on the way
