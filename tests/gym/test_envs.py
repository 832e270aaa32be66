"""The Gymnasium environments (issue 12 items 4-5): registration, Gymnasium's checker,
residual mode against :func:`armlab.sim.simulate`, the disturbance without state against
the loop's, and the vector environment against single ones.

One compiled step serves every test (numba's disk cache keeps it); residual mode reuses
the ``smc`` law the suite compiles anyway.  Episodes are a few hundred actions long.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import armlab.gym  # noqa: F401  (registers the ids)
from armlab.errors import ParameterError
from armlab.gym import ArmReachEnv, ArmTrackEnv, ArmTrackVectorEnv
from armlab.gym.envs import REACH_SCENARIO
from armlab.scenarios import Scenario, load_scenario

SHORT = {"sim.t_final": 0.2, "sim.transient": 0.0}


def short(name: str):
    return load_scenario(name).with_overrides(SHORT)


# ---- registration and Gymnasium's checker -------------------------------------------
@pytest.mark.parametrize("env_id", armlab.gym.ENV_IDS)
def test_both_envs_pass_gymnasiums_checker(env_id):
    env = gym.make(env_id, max_episode_steps=None, scenario=None)
    check_env(env.unwrapped, skip_render_check=True)
    env = gym.make(env_id, render_mode="rgb_array")
    check_env(env.unwrapped)


def test_make_with_the_module_prefix_and_make_vec_give_armlab_envs():
    env = gym.make("armlab.gym:armlab/ArmTrack-v0")
    assert isinstance(env.unwrapped, ArmTrackEnv)
    envs = gym.make_vec("armlab/ArmTrack-v0", num_envs=3, vectorization_mode="vector_entry_point")
    assert isinstance(envs, ArmTrackVectorEnv) and envs.num_envs == 3
    assert envs.metadata["autoreset_mode"] is gym.vector.AutoresetMode.NEXT_STEP


# ---- observations ----------------------------------------------------------------------
def test_observations_are_fresh_arrays_never_a_reused_buffer():
    env = ArmTrackEnv(scenario=short("thesis_dist2"))
    o0, _ = env.reset(seed=0)
    keep = o0.copy()
    o1 = env.step(np.ones(2, dtype=np.float32))[0]
    o2 = env.step(np.ones(2, dtype=np.float32))[0]
    assert np.array_equal(o0, keep) and not np.array_equal(o1, o2)
    assert not np.shares_memory(o1, o2) and not np.shares_memory(o0, o1)
    envs = ArmTrackVectorEnv(2, scenario=short("thesis_dist2"))
    v0, _ = envs.reset(seed=0)
    v1 = envs.step(np.ones((2, 2)))[0]
    assert not np.shares_memory(v0, v1) and not np.array_equal(v0, v1)


def test_track_observation_is_sin_cos_rates_reference_error_of_the_state():
    env = ArmTrackEnv(scenario=short("thesis_slow_sat"), physics_steps=5)
    env.reset(seed=1)
    for _ in range(20):
        obs, rew, *_, info = env.step(np.array([0.3, -0.2]))
    q, qd = info["state"][:2], info["state"][2:]
    t = info["t"]
    assert t == pytest.approx(20 * 5 * 1e-4)
    qr = np.array([0.2 + 0.3 * np.cos(t), 0.2 - 0.4 * np.sin(t)])
    qdr = np.array([-0.3 * np.sin(t), -0.4 * np.cos(t)])
    expect = np.concatenate([np.cos(q), np.sin(q), qd, qr, qdr, qr - q])
    np.testing.assert_allclose(obs, expect, rtol=1e-6, atol=1e-6)
    e = qr - q  # reward of docs/gym.md with the default weights
    assert rew == pytest.approx(-100.0 * e @ e - 0.01 * (0.3**2 + 0.2**2), rel=1e-9)
    np.testing.assert_array_equal(info["torque"], [0.3 * 50.0, -0.2 * 50.0])


def test_reach_target_is_drawn_per_episode_from_the_seed_and_observed():
    env = ArmReachEnv()
    o1, _ = env.reset(seed=5)
    o2, _ = env.reset()
    o3, _ = env.reset(seed=5)
    assert np.array_equal(o1, o3) and not np.array_equal(o1[6:8], o2[6:8])
    arm = env.scenario.plant.arm()
    assert np.hypot(*o1[6:8]) <= arm.l1 + arm.l2 + 1e-6
    _, tip = arm.forward_kinematics(env.unwrapped._arms.state()[0, :2])
    np.testing.assert_allclose(o1[8:10], tip, atol=1e-6)
    np.testing.assert_allclose(o1[10:12], o1[6:8] - o1[8:10], atol=1e-6)


# ---- residual mode and the disturbance against the loop -------------------------------------
ALL_KINDS = {
    "disturbance": {
        "d1": {"kind": "sum", "terms": [1.5, {"kind": "step", "time": 0.05, "value": 2.0},
                                        {"kind": "sine", "amplitude": 3.0, "omega": 7.0,
                                         "phase": 0.2},
                                        "4*cos(3*t)",
                                        {"kind": "uniform", "low": -5.0, "high": 5.0,
                                         "hold": 0.013},
                                        {"kind": "gaussian", "mean": 0.5, "std": 2.0,
                                         "hold": 0.007}]},
        "d2": {"kind": "sum", "terms": ["-10*sin(2*t)",
                                        {"kind": "uniform", "low": -1.0, "high": 3.0,
                                         "hold": 0.02},
                                        {"kind": "gaussian", "mean": 0.0, "std": 1.0,
                                         "hold": 0.011}]},
    },
}  # fmt: skip


def _record(env, n, action=None, seed=3):
    _, info = env.reset(seed=seed)
    rows = [info]
    for _ in range(n):
        a = np.zeros(2) if action is None else action
        rows.append(env.step(a)[4])
    return rows


#: A sensor with every part on: encoder, noise on both signals, difference velocity.
SENSOR = {"counts_per_rev": 4096, "angle_noise": [1e-4, 2e-4], "rate_noise": [0.02, 0.01],
          "velocity": "difference", "velocity_cutoff": 150.0}  # fmt: skip


@pytest.mark.parametrize("sensor", [None, SENSOR], ids=["true_state", "sensor"])
def test_residual_smc_with_zero_action_is_simulate_bit_for_bit_with_every_disturbance_kind(
    sensor,
):
    sc = short("thesis_dist2").with_overrides({
        **{f"disturbance.{k}": v for k, v in ALL_KINDS["disturbance"].items()},
        "torque_limit": [40.0, 30.0],
        **({} if sensor is None else {f"sensor.{k}": v for k, v in sensor.items()}),
    })  # fmt: skip
    env = ArmTrackEnv(scenario=sc, residual="smc")
    rows = _record(env, env.episode_steps)
    assert rows[-1]["t"] == pytest.approx(0.2)
    res = sc.with_overrides({"seed": rows[0]["seed"]}).simulate(config=env.config, warn=False)
    assert res.t.size == len(rows)
    state = np.array([r["state"] for r in rows])
    np.testing.assert_array_equal(state[:, :2], res.q)
    np.testing.assert_array_equal(state[:, 2:], res.qd)
    # what the law got: the loop's sensor (the same counter streams 4-5, the same seed)
    measured = np.array([r["measured"] for r in rows])
    if sensor is None:
        np.testing.assert_array_equal(measured, state)
    else:
        np.testing.assert_array_equal(measured[:, :2], res.q_meas)
        np.testing.assert_array_equal(measured[:, 2:], res.qd_meas)
        assert np.all(measured[:, :2] != state[:, :2])  # noise on every angle sample
    # the stateless disturbance (armlab.gym.disturbance) equals the loop's d1, d2
    dist = np.array([r["disturbance"] for r in rows])
    np.testing.assert_array_equal(dist, res.disturbance)
    assert np.ptp(res.disturbance[:, 0]) > 5.0  # the terms did act
    # torque over each period: the loop records it at the period's start
    torque = np.array([r["torque"] for r in rows[1:]])
    np.testing.assert_array_equal(torque, res.tau[:-1])


def test_residual_action_adds_to_the_controllers_torque_within_the_limit():
    sc = short("thesis_slow_sat").with_overrides({"torque_limit": [40.0, 40.0]})
    base = ArmTrackEnv(scenario=sc, residual=True)
    plus = ArmTrackEnv(scenario=sc, residual=True, tau_max=2.0)
    b0, p0 = base.reset(seed=0)[1], plus.reset(seed=0)[1]
    tb = base.step(np.zeros(2))[4]["torque"]
    tp = plus.step(np.array([1.0, -0.5]))[4]["torque"]
    np.testing.assert_allclose(tp - tb, [2.0, -1.0], rtol=1e-12)
    big = ArmTrackEnv(scenario=sc, residual=True, tau_max=1e3)
    big.reset(seed=0)
    np.testing.assert_array_equal(big.step(np.array([1.0, -1.0]))[4]["torque"], [40.0, -40.0])
    assert b0["seed"] == p0["seed"]


# ---- the vector environment against single ones -------------------------------------------
def _single_rollout(env_cls, kw, seed, actions):
    """A single env driven as one arm of a vector env with next-step autoreset."""
    env = env_cls(**kw)
    obs, _ = env.reset(seed=seed)
    out, done = [(obs, 0.0, False, False)], False
    for a in actions:
        if done:
            obs, _ = env.reset()
            out.append((obs, 0.0, False, False))
            done = False
            continue
        obs, r, te, tr, _ = env.step(a)
        out.append((obs, r, te, tr))
        done = te or tr
    return out


#: Actuator (second order, rate limit), command and measurement delay, Stribeck friction
#: with a regularised sign, and the sensor (``test_unmodelled.py``).
UNMODELLED = {
    "actuator.model": "second_order", "actuator.rate_limit": [3000.0, 2000.0],
    "delay.command_periods": 2, "delay.measurement_periods": 1,
    "plant.fc1": 0.2, "plant.fc2": 0.1, "plant.fs1": 0.5, "plant.fs2": 0.3,
    "plant.coulomb_eps": 0.01, **{f"sensor.{k}": v for k, v in SENSOR.items()},
}  # fmt: skip


SENSOR_PARTS = {f"sensor.{k}": v for k, v in SENSOR.items()}


@pytest.mark.parametrize(("parts", "precision"), [
    (None, "float64"), (SENSOR_PARTS, "float64"), (UNMODELLED, "float64"),
    ({**SENSOR_PARTS, "delay.command_periods": 2, "delay.measurement_periods": 1}, "float32"),
], ids=["true_state", "sensor", "actuator_delay_stribeck", "sensor_delays_float32"])  # fmt: skip
@pytest.mark.parametrize("env_id", armlab.gym.ENV_IDS)
def test_vector_env_gives_the_transitions_of_single_envs_bit_for_bit(env_id, parts, precision):
    n, steps = 5, 23
    scenario = short("thesis_dist3") if "Track" in env_id else Scenario.from_dict(REACH_SCENARIO)
    kw = {"scenario": scenario, "max_episode_steps": 7, "physics_steps": 4,
          "precision": precision}  # fmt: skip
    if parts is not None:  # the sensor's noise, and the law reading it in residual mode
        kw["scenario"] = scenario.with_overrides(parts)
        kw["residual"] = "smc"
    envs = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kw)
    actions = np.random.default_rng(0).uniform(-1, 1, (steps, n, 2))
    obs, _ = envs.reset(seed=100)
    vec = [(obs, np.zeros(n), np.zeros(n, bool), np.zeros(n, bool))]
    for a in actions:
        vec.append(envs.step(a)[:4])
    single_cls = type(gym.make(env_id).unwrapped)
    for i in range(n):
        one = _single_rollout(single_cls, kw, 100 + i, actions[:, i])
        for k, (o, r, te, tr) in enumerate(one):
            np.testing.assert_array_equal(vec[k][0][i], o)
            assert (vec[k][1][i], vec[k][2][i], vec[k][3][i]) == (r, te, tr), (i, k)
    truncs = np.array([v[3] for v in vec])
    assert truncs[7].all() and not truncs[8].any()  # truncated, then reset on the next step


def test_divergence_terminates_and_restores_the_last_state():
    env = ArmTrackEnv(scenario=short("thesis_slow_sat"), tau_max=1e6)
    env.reset(seed=0)
    for _ in range(200):
        obs, r, te, tr, info = env.step(np.ones(2))
        if te:
            break
    k = round(info["t"] / env.config.period)  # actions taken
    assert te and not tr and 1 < k < 200
    limit = env.config.qd_limit  # 1e4 rad/s
    assert np.all(np.abs(info["state"][2:]) <= limit) and np.all(np.isfinite(obs))
    assert r < -100.0 * (env.episode_steps - k)
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.zeros(2))


# ---- rendering and bad input ---------------------------------------------------------------
def test_rgb_array_draws_the_arm_where_it_is():
    env = ArmTrackEnv(scenario=short("thesis_slow_sat"), render_mode="rgb_array")
    env.reset(seed=0)
    f0 = env.render()
    for _ in range(100):
        env.step(np.array([1.0, 1.0]))
    f1 = env.render()
    assert f0.shape == (256, 256, 3) and f0.dtype == np.uint8
    assert (f0 != 255).any() and (f0 != f1).any()
    assert ArmTrackEnv().render() is None


@pytest.mark.parametrize(
    "kwargs, match",
    [({"physics_steps": 0}, "`physics_steps`"), ({"residual": "no_such"}, "unknown controller"),
     ({"tau_max": -1.0}, "`tau_max`"), ({"render_mode": "human"}, "`render_mode`"),
     ({"scenario": 3}, "`scenario`"), ({"max_episode_steps": 0}, "`max_episode_steps`")],
)  # fmt: skip
def test_bad_arguments_name_the_field(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        ArmTrackEnv(**kwargs)


def test_reset_options_switch_the_scenario_and_reject_unknown_keys():
    env = ArmTrackEnv(scenario=short("thesis_slow_sat"))
    env.reset(seed=0, options={"scenario": short("thesis_dist2")})
    assert env.scenario.name == "thesis_dist2"
    with pytest.raises(ParameterError, match="unknown reset option `scenery`"):
        env.reset(options={"scenery": "x"})


def test_vector_reset_mask_resets_only_those_arms_and_renders_each_arm():
    envs = ArmTrackVectorEnv(3, scenario=short("thesis_slow_sat"), render_mode="rgb_array")
    first, _ = envs.reset(seed=0)
    moved = envs.step(np.ones((3, 2)))[0]
    mask = np.array([True, False, True])
    again, _ = envs.reset(options={"reset_mask": mask})
    np.testing.assert_array_equal(again[mask], first[mask])
    np.testing.assert_array_equal(again[1], moved[1])
    frames = envs.render()
    assert len(frames) == 3 and frames[0].shape == (256, 256, 3)
    with pytest.raises(ParameterError, match="`actions` must have shape"):
        envs.step(np.zeros(2))


def test_reach_in_residual_mode_the_smc_brings_the_tip_to_the_target():
    env = ArmReachEnv(residual="smc", max_episode_steps=1500)  # 1.5 s of the 2 s episode
    obs, _ = env.reset(seed=11)
    start = np.hypot(*obs[10:12])
    for _ in range(env.episode_steps):
        obs, r, te, tr, _ = env.step(np.zeros(2))
    assert tr and not te and start > 0.1
    assert np.hypot(*obs[10:12]) < 0.01 * start  # the set-point is the target's angles
    assert r == pytest.approx(-1.0 * float(obs[10] ** 2 + obs[11] ** 2), rel=1e-3)


def test_reach_residual_controller_starts_from_the_target_it_tracks_not_the_scenarios_reference():
    """The integral SMC's sigma = s - s(0) + z is 0 at t = 0 whatever the initial error
    (control/integral_smc.py): so its s(0) must be that of the set-point the law tracks in
    ArmReach, the target's joint angles, for every episode (the scenario's reference,
    0.2 + 0.3 cos t, ..., is not the law's)."""
    from armlab.gym import kernel as K

    env = ArmReachEnv(residual="integral_smc", max_episode_steps=3)
    for seed in (5, 6):
        obs, _ = env.reset(seed=seed)
        q_t = env.arms.set_points()[0]  # the law's set-point this episode
        _, tip = env.arms.plant.forward_kinematics(q_t[None, :])
        np.testing.assert_allclose(tip[0], obs[6:8], rtol=1e-6)  # the target is its tip
        env.step(np.zeros(2))  # the law ran once, at t = 0
        W = env.arms.WS[0]
        sigma0 = W[K._OUT + 2 : K._OUT + 4, 0]  # the law's sliding variable (loop rows)
        s0 = np.asarray(env.controller.lam) * (q_t - env.scenario.to_run().q0)  # qd0 = 0
        assert np.abs(s0).max() > 0.1  # a real initial error
        np.testing.assert_allclose(sigma0, 0.0, atol=1e-12)


def test_residual_controller_sampled_too_slowly_warns_as_simulate_does():
    # the base controller runs at the action rate (1 kHz here); where its gains are too
    # high for that period the environment passes on the SamplingWarning simulate gives
    import warnings

    from armlab.errors import SamplingWarning

    sc = load_scenario("thesis_dist2")
    with pytest.warns(SamplingWarning) as env_w:
        ArmTrackEnv(scenario=sc, residual="smc")
    at_1khz = sc.with_overrides({"sim.control_rate": 1000.0, "sim.t_final": 0.01,
                                 "sim.transient": 0.0})  # fmt: skip
    with pytest.warns(SamplingWarning) as sim_w:
        at_1khz.simulate()
    assert str(env_w[0].message) == f"residual controller at the action rate: {sim_w[0].message}"
    with warnings.catch_warnings():
        warnings.simplefilter("error", SamplingWarning)
        ArmTrackEnv(scenario=sc, residual="smc", physics_steps=1)  # 10 kHz: no warning


def test_import_without_gymnasium_says_how_to_install_it(tmp_path):
    import os
    import subprocess
    import sys
    from pathlib import Path

    # a module named gymnasium that cannot be imported stands for its absence
    (tmp_path / "gymnasium").mkdir()
    (tmp_path / "gymnasium" / "__init__.py").write_text(
        "raise ModuleNotFoundError(\"No module named 'gymnasium'\", name='gymnasium')\n"
    )
    src = str(Path(armlab.gym.__file__).resolve().parents[2])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), src])}
    p = subprocess.run([sys.executable, "-c", "import armlab.gym"], capture_output=True,
                       text=True, env=env, timeout=120)  # fmt: skip
    assert p.returncode != 0 and "pip install 'armlab[gym]'" in p.stderr, p.stderr


def test_first_compile_of_the_step_is_announced(tmp_path):
    # a step not in numba's disk cache takes minutes to compile: a CompileNote says so
    import types
    import warnings

    from armlab.errors import CompileNote
    from armlab.gym.arms import _note_first_compile

    fn = types.SimpleNamespace(__name__="step_arms", stats=types.SimpleNamespace(
        cache_path=str(tmp_path)))  # fmt: skip
    with pytest.warns(CompileNote, match="step_arms.*first use"):
        _note_first_compile(fn)
    (tmp_path / "kernel.step_arms-594.py311.nbi").write_bytes(b"")
    with warnings.catch_warnings():
        warnings.simplefilter("error", CompileNote)
        _note_first_compile(fn)  # cached: nothing to say
