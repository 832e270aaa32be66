"""The scenario's ``[sensor]`` in the environments (issue 12 item 4): what is observed is
what the sensor measures, the reward is of the true arm, the noise is the seeded counter
stream of the episode.

The bit-for-bit comparisons with :func:`armlab.sim.simulate` and between the vector and the
single environments are in ``test_envs.py`` (parametrised with a sensor).  These runs are
short (at most 0.2 s) and reuse the one compiled step and the ``smc`` law.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from armlab.gym import ArmReachEnv, ArmTrackEnv, ArmTrackVectorEnv
from armlab.scenarios import load_scenario

SHORT = {"sim.t_final": 0.2, "sim.transient": 0.0}


def with_sensor(name: str = "thesis_slow_sat", **sensor):
    return load_scenario(name).with_overrides(
        {**SHORT, **{f"sensor.{k}": v for k, v in sensor.items()}}
    )


def _angles(obs: np.ndarray) -> np.ndarray:
    """q1, q2 (rad) from the observation's cosines and sines."""
    return np.arctan2(obs[2:4].astype(float), obs[:2].astype(float))


def test_check_env_passes_with_a_sensor_on():
    for env in (ArmTrackEnv(scenario=with_sensor(counts_per_rev=2048, angle_noise=1e-3,
                                                 rate_noise=0.05, velocity="difference")),
                ArmReachEnv(scenario={"name": "reach", "sim": {"t_final": 0.2, "transient": 0.0},
                                      "sensor": {"angle_noise": 1e-3}})):  # fmt: skip
        check_env(env, skip_render_check=True)


def test_noise_repeats_with_the_seed_differs_across_seeds_and_has_the_stated_spread():
    sd_q, sd_r = 2e-3, 0.05
    env = ArmTrackEnv(scenario=with_sensor(angle_noise=sd_q, rate_noise=sd_r))

    def episode(seed):
        obs, info = env.reset(seed=seed)
        o, meas, true = [obs], [info["measured"]], [info["state"]]
        for _ in range(env.episode_steps):
            obs, *_, info = env.step(np.array([0.2, -0.1]))
            o.append(obs)
            meas.append(info["measured"])
            true.append(info["state"])
        return np.array(o), np.array(meas), np.array(true)

    o1, m1, x1 = episode(7)
    o2, m2, x2 = episode(7)
    o3, m3, x3 = episode(8)
    assert np.array_equal(o1, o2) and np.array_equal(m1, m2)
    # the noise does not act on the arm (open loop), only on what is seen
    np.testing.assert_array_equal(x1, x3)
    assert not np.any(m1[:, :2] == m3[:, :2])
    z = (m1 - x1) / np.array([sd_q, sd_q, sd_r, sd_r])  # standard normal, 201 x 4 samples
    assert abs(z.mean()) < 0.15 and 0.9 < z.std() < 1.1
    assert abs(np.corrcoef(z[:, 0], z[:, 1])[0, 1]) < 0.2  # streams 4, 5: independent
    # the observation is of the measured state
    np.testing.assert_allclose(_angles(o1.T).T, m1[:, :2], atol=1e-6)
    np.testing.assert_allclose(o1[:, 4:6], m1[:, 2:], rtol=1e-6)


def test_encoder_angles_are_on_the_grid_and_the_reward_is_of_the_true_arm():
    counts = 256
    dq = 2 * math.pi / counts
    env = ArmTrackEnv(scenario=with_sensor(counts_per_rev=counts), physics_steps=5)
    env.reset(seed=1)
    off_grid = 0
    for _ in range(40):
        obs, rew, *_, info = env.step(np.array([0.3, -0.2]))
        q_obs = _angles(obs)
        n = np.round(q_obs / dq)
        np.testing.assert_allclose(q_obs, n * dq, atol=1e-6)  # on the encoder grid
        assert np.all(np.abs(q_obs - info["state"][:2]) <= 0.5 * dq + 1e-6)  # the nearest
        off_grid += np.count_nonzero(np.abs(info["state"][:2] / dq - n) > 1e-3)
        t = info["t"]  # the reference of thesis_slow_sat (as in test_envs.py)
        qr = np.array([0.2 + 0.3 * np.cos(t), 0.2 - 0.4 * np.sin(t)])
        np.testing.assert_allclose(obs[10:12], qr - info["measured"][:2], atol=1e-6)
        e = qr - info["state"][:2]  # the true error: the reward's
        assert rew == pytest.approx(-100.0 * e @ e - 0.01 * (0.3**2 + 0.2**2), rel=1e-9)
        np.testing.assert_array_equal(info["measured"][2:], info["state"][2:])  # true rates
    assert off_grid > 60  # the arm itself is between the grid lines


def test_difference_velocity_is_the_filtered_backward_difference_of_the_measured_angle():
    fc = 80.0
    env = ArmTrackEnv(scenario=with_sensor(counts_per_rev=8192, velocity="difference",
                                           velocity_cutoff=fc))  # fmt: skip
    _, info = env.reset(seed=0)
    Tc = env.config.period
    alpha = 1.0 - math.exp(-2 * math.pi * fc * Tc)  # y' = 2 pi fc (v - y), v held
    meas = [info["measured"]]
    for _ in range(60):
        meas.append(env.step(np.array([0.5, 0.5]))[4]["measured"])
    meas = np.array(meas)
    vf = meas[0, 2:].copy()
    np.testing.assert_array_equal(vf, env.scenario.to_run().qd0)  # starts at the initial rate
    for k in range(1, len(meas)):
        vf = vf + alpha * ((meas[k, :2] - meas[k - 1, :2]) / Tc - vf)
        np.testing.assert_allclose(meas[k, 2:], vf, rtol=1e-9, atol=1e-9)
    assert np.ptp(meas[:, 2]) > 1.0  # the arm moved


def test_vector_env_observes_each_arms_own_noise():
    envs = ArmTrackVectorEnv(3, scenario=with_sensor(angle_noise=1e-3))
    obs, _ = envs.reset(seed=[4, 4, 5])
    assert np.array_equal(obs[0], obs[1]) and not np.array_equal(obs[0], obs[2])
    meas = envs.unwrapped.arms.measured()
    true = envs.unwrapped.arms.state()
    np.testing.assert_array_equal(meas[:, 2:], true[:, 2:])
    assert np.all(meas[:, :2] != true[:, :2])
    # reset(options=...) switches the sensor off (and on) with the scenario
    envs.reset(seed=4, options={"scenario": load_scenario("thesis_slow_sat").with_overrides(SHORT)})
    np.testing.assert_array_equal(envs.unwrapped.arms.measured(), envs.unwrapped.arms.state())
    again, _ = envs.reset(seed=[4, 4, 5], options={"scenario": with_sensor(angle_noise=1e-3)})
    np.testing.assert_array_equal(again, obs)
