"""Input checks of the environments (armlab.gym.checks): parameters, reset arguments and
actions are refused with a ParameterError naming the field, the value and what is allowed
(audit of issue 12: D-nan-action, D-rewards-shape, D-gym-param-validation)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import armlab.gym  # noqa: F401  (registers the ids)
from armlab.errors import ParameterError
from armlab.gym import ArmTrackEnv, ArmTrackVectorEnv, Rewards
from armlab.scenarios import load_scenario

SHORT = load_scenario("thesis_slow_sat").with_overrides({"sim.t_final": 0.05,
                                                          "sim.transient": 0.0})  # fmt: skip
NOT_PAIRS = [(1, 2, 3), "ab", [[1, 2]], (10,), True, (True, 1.0), (1.0, np.nan), {"a": 1},
             None, np.array([1.0, 2.0, 3.0])]  # fmt: skip


# ---- parameters ------------------------------------------------------------------------
@pytest.mark.parametrize("value", [*NOT_PAIRS, (-1.0, 1.0), 3.0])
def test_reward_error_weights_must_be_a_pair_of_finite_numbers_at_least_zero(value):
    with pytest.raises(
        ParameterError, match=r"`Rewards.error` must be a pair of finite numbers >= 0"
    ):
        Rewards(error=value)


@pytest.mark.parametrize("field", ["action", "distance", "fail"])
@pytest.mark.parametrize("value", [True, "1", (1.0, 2.0), -1.0, np.inf, np.nan, None])
def test_scalar_reward_weights_must_be_finite_numbers_at_least_zero(field, value):
    with pytest.raises(ParameterError, match=rf"`Rewards.{field}` must be a finite number >= 0"):
        Rewards(**{field: value})


def test_reward_weights_accept_numbers_of_any_real_type_and_keep_them_as_floats():
    r = Rewards(error=np.array([1, 2]), action=np.float32(0.5), distance=0, fail=np.int64(3))
    assert r.error == (1.0, 2.0) and type(r.error[0]) is float
    assert (r.action, r.distance, r.fail) == (0.5, 0.0, 3.0)
    assert r.array().tolist() == [1.0, 2.0, 0.5, 0.0, 3.0]


@pytest.mark.parametrize("value", [*[v for v in NOT_PAIRS if v is not None], 0.0, (10.0, -1.0),
                                   (10.0, np.inf), np.bool_(True)])  # fmt: skip
def test_tau_max_must_be_a_positive_number_or_a_pair_and_the_message_says_so(value):
    with pytest.raises(ParameterError) as exc:
        ArmTrackEnv(SHORT, tau_max=value)
    msg = str(exc.value)
    assert msg.startswith("`tau_max` must be a finite number > 0 or a pair of them")
    assert repr(value) in msg and "N m" in msg


ACCEPTED = [(7, [7.0, 7.0]), (np.float32(2.5), [2.5, 2.5]), ((3, 4.5), [3.0, 4.5]),
            (np.array(6.0), [6.0, 6.0])]  # fmt: skip


@pytest.mark.parametrize("value, scale", ACCEPTED)
def test_tau_max_accepts_one_number_or_a_pair(value, scale):
    assert ArmTrackEnv(SHORT, tau_max=value)._arms.tau_scale.tolist() == scale


@pytest.mark.parametrize("field", ["physics_steps", "max_episode_steps"])
@pytest.mark.parametrize("value", [True, 2.5, "3", 0, -1, (2,)])
def test_step_counts_must_be_integers_at_least_one_and_not_booleans(field, value):
    with pytest.raises(ParameterError, match=rf"`{field}` must be an integer >= 1 or None, got"):
        ArmTrackEnv(SHORT, **{field: value})
    with pytest.raises(ParameterError, match=rf"`{field}` must be an integer >= 1"):
        gym.make_vec("armlab/ArmTrack-v0", num_envs=2, vectorization_mode="vector_entry_point",
                     scenario=SHORT, **{field: value})  # fmt: skip


@pytest.mark.parametrize("value", [True, 0, 2.5, "4"])
def test_num_envs_must_be_an_integer_at_least_one(value):
    with pytest.raises(ParameterError, match="`num_envs` must be an integer >= 1"):
        ArmTrackVectorEnv(value, scenario=SHORT)


@pytest.mark.parametrize("kwargs, match", [
    ({"rewards": {"error": (1, 1)}}, "`rewards` must be an armlab.gym.Rewards"),
    ({"render_mode": ["rgb_array"]}, "`render_mode` must be None or one of"),
    ({"residual": 1.5}, "`residual` must be None, True, a controller name"),
])  # fmt: skip
def test_other_constructor_arguments_are_refused_by_name(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        ArmTrackEnv(SHORT, **kwargs)


# ---- reset arguments --------------------------------------------------------------------
@pytest.mark.parametrize("seed", [True, -1, 2.0, "0"])
def test_reset_seed_must_be_none_or_an_integer_at_least_zero(seed):
    with pytest.raises(ParameterError, match="`seed` must be None or an integer >= 0"):
        ArmTrackEnv(SHORT).reset(seed=seed)
    envs = ArmTrackVectorEnv(3, scenario=SHORT)
    with pytest.raises(ParameterError, match="`seed` must be None"):
        envs.reset(seed=seed)
    with pytest.raises(ParameterError, match=r"`seed\[2\]` must be None or an integer >= 0"):
        envs.reset(seed=[0, None, seed])


@pytest.mark.parametrize("options, match", [
    ("abc", "`options` must be None or a dict"), ([("scenario", "x")], "`options` must be"),
    ({"reset_mask": [True, True, True]}, r"`options\['reset_mask'\]` must be a numpy bool array"),
])  # fmt: skip
def test_reset_options_must_be_a_dict_of_known_keys_and_values(options, match):
    with pytest.raises(ParameterError, match=match):
        ArmTrackVectorEnv(3, scenario=SHORT).reset(options=options)


# ---- actions ------------------------------------------------------------------------------
@pytest.mark.parametrize("bad", [[np.nan, 0.0], [0.0, np.inf], [-np.inf, np.nan]])
def test_single_env_refuses_a_non_finite_action_before_any_work(bad):
    env, fresh = ArmTrackEnv(SHORT), ArmTrackEnv(SHORT)
    env.reset(seed=3)
    with pytest.raises(ParameterError) as exc:
        env.step(np.array(bad, dtype=np.float32))
    msg = str(exc.value)
    assert msg.startswith("`action` must be finite") and "clipped to [-1, 1]" in msg
    assert "nan" in msg or "inf" in msg
    # nothing happened: the next step is the first step of a fresh environment
    fresh.reset(seed=3)
    a = np.array([0.3, -0.2])
    got, want = env.step(a), fresh.step(a)
    assert np.array_equal(got[0], want[0]) and got[1] == want[1] and got[4]["t"] == want[4]["t"]


NOT_ACTIONS = [("ab", "dtype <U2"), ([True, False], "dtype bool"),
               ([[0.1, 0.2]], r"shape \(2,\), got shape \(1, 2\)")]  # fmt: skip


@pytest.mark.parametrize("bad, match", NOT_ACTIONS)
def test_single_env_refuses_actions_that_are_not_two_real_numbers(bad, match):
    env = ArmTrackEnv(SHORT)
    env.reset(seed=0)
    with pytest.raises(ParameterError, match=match):
        env.step(bad)


def test_finite_actions_outside_the_box_are_clipped_to_it():
    envs = [ArmTrackEnv(SHORT), ArmTrackEnv(SHORT)]
    for e in envs:
        e.reset(seed=1)
    for _ in range(3):
        big, unit = envs[0].step([5.0, -1e300]), envs[1].step([1.0, -1.0])
        assert np.array_equal(big[0], unit[0]) and big[1] == unit[1]


def test_vector_env_names_every_arm_with_a_non_finite_action_and_steps_none():
    n = 12
    envs = ArmTrackVectorEnv(n, scenario=SHORT)
    obs0, _ = envs.reset(seed=0)
    a = np.zeros((n, 2))
    a[3, 1], a[5, 0] = np.nan, -np.inf
    with pytest.raises(ParameterError) as exc:
        envs.step(a)
    msg = str(exc.value)
    assert "`actions` must be finite" in msg and "at 2 env(s)" in msg
    assert "env 3 [0.0, nan]" in msg and "env 5 [-inf, 0.0]" in msg and "env 4" not in msg
    assert np.all(envs.arms.time() == 0.0)  # no arm stepped
    a[:] = np.nan
    with pytest.raises(ParameterError, match=r"at 12 env\(s\): env 0 .* and 7 more$"):
        envs.step(a)
    obs1 = envs.step(np.zeros((n, 2)))[0]
    assert np.all(envs.arms.time() == envs.arms.config.period) and obs1.shape == obs0.shape


def test_vector_env_ignores_the_action_of_an_arm_it_autoresets_even_if_not_finite():
    envs = ArmTrackVectorEnv(4, scenario=SHORT, max_episode_steps=2)
    first, _ = envs.reset(seed=0)
    envs.step(np.zeros((4, 2)))
    a = np.zeros((4, 2))
    a[1] = 0.5
    trunc = envs.step(a)[3]
    assert trunc.all()
    nan = np.full((4, 2), np.nan)
    obs, rew, term, trunc, _ = envs.step(nan)  # every arm resets: its action is ignored
    np.testing.assert_array_equal(obs, first)  # the first observation of a new episode
    assert not rew.any() and not (term | trunc).any()
    with pytest.raises(ParameterError, match="at 4 env"):
        envs.step(nan)  # now it would be used


def test_an_episode_over_the_memory_budget_is_refused_before_allocating(monkeypatch):
    monkeypatch.setenv("ARMLAB_MEMORY_LIMIT", "1MB")
    long = load_scenario("thesis_slow_sat").with_overrides({"sim.t_final": 100.0})
    # 100,001 action instants x 7 float64 (time and reference) = 5.6 MB > 1 MB
    with pytest.raises(ParameterError, match=r"`sim.t_final` = 100 s .* needs about 5.6 MB"):
        ArmTrackEnv(long)
    assert ArmTrackEnv(long, max_episode_steps=1000).episode_steps == 1000  # 56 kB


def test_a_workspace_over_the_memory_budget_is_refused_before_allocating(monkeypatch):
    monkeypatch.setenv("ARMLAB_MEMORY_LIMIT", "1MB")
    # 16 blocks of 64 arms x N_ROWS x 72 float64 (1.85 MB with N_ROWS = 201) > 1 MB
    with pytest.raises(ParameterError, match=r"`num_envs` = 1024 .* needs about 1\.\d+ MB"):
        ArmTrackVectorEnv(1024, scenario=SHORT)
    assert ArmTrackVectorEnv(64, scenario=SHORT).num_envs == 64  # one block, 116 kB
