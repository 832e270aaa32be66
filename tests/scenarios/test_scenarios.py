"""Scenario files: the built-in cases, validation messages, round trips and overrides."""

from __future__ import annotations

import math

import numpy as np
import pytest

from armlab.control import make_controller
from armlab.errors import ScenarioError
from armlab.model import TwoLinkArm
from armlab.scenarios import (
    THESIS_CASES,
    Scenario,
    builtin_names,
    builtin_text,
    load_scenario,
    parse_scenario,
)
from armlab.sim import SimConfig, simulate
from armlab.trajectory import THESIS_SLOW

OTHER_CASES = ("hold_fixed", "step_setpoint", "p2p_move", "payload_05")


def test_builtin_names_thesis_first():
    names = builtin_names()
    assert tuple(names[:7]) == THESIS_CASES
    assert set(OTHER_CASES) <= set(names)


@pytest.mark.parametrize("name", THESIS_CASES + OTHER_CASES)
def test_each_builtin_loads_and_round_trips(name):
    sc = load_scenario(name)
    assert sc.name == name
    assert sc.description
    assert sc.sim.control_rate == 1e4 and sc.sim.dt == 1e-4
    assert "thesis" in builtin_text(name).lower() or "docs/model.md" in builtin_text(name)
    again = parse_scenario(sc.to_toml())
    assert again == sc
    run = sc.to_run()
    assert run.seed == sc.seed
    assert sc.sim_config() == SimConfig(t_final=sc.sim.t_final, transient=sc.sim.transient)


def test_thesis_cases_match_spec_table():
    deg20 = math.radians(20.0)
    expect = {
        "thesis_slow_sign": ([17, 15], "sign", [0, 0]),
        "thesis_slow_sat": ([17, 15], "sat", [0, 0]),
        "thesis_fast": ([24, 19], "sat", [deg20, -deg20]),
        "thesis_dist1": ([24, 19], "sat", [0, 0]),
        "thesis_dist2": ([24, 19], "sat", [0, 0]),
        "thesis_dist3": ([24, 19], "sat", [0, 0]),
        "thesis_parametric": ([24, 19], "sat", [0, 0]),
    }
    for name, (K, switch, q0) in expect.items():
        sc = load_scenario(name)
        p = sc.controller.params
        assert sc.controller.type == "smc"
        assert p["K"] == K and p["switch"] == switch, name
        assert p["lam"] == [4.0, 4.0] and p["phi"] == [0.1, 0.1]
        np.testing.assert_allclose(sc.initial.q, q0, atol=1e-15)
        assert sc.initial.qd == [0.0, 0.0]
        assert (sc.sim.t_final, sc.sim.transient) == (20.0, 5.0)
    par = load_scenario("thesis_parametric")
    assert par.plant.m1 == 1.2 and par.nominal.m1 == 0.7
    assert par.to_run().controller.nominal == TwoLinkArm()
    # disturbances evaluate to the thesis sets (table 6.3)
    from armlab.disturbance import THESIS_SET_1, THESIS_SET_2, evaluate_term

    t = np.linspace(0, 5, 11)
    for name, ref in (("thesis_dist1", THESIS_SET_1), ("thesis_dist2", THESIS_SET_2)):
        d = load_scenario(name).disturbance.disturbance()
        for a, b in ((d.d1, ref.d1), (d.d2, ref.d2)):
            np.testing.assert_allclose(evaluate_term(a, t), evaluate_term(b, t))
    d3 = load_scenario("thesis_dist3").disturbance.disturbance()
    assert d3.d1.to_dict() == {"kind": "uniform", "low": -10.0, "high": 10.0, "hold": 0.5}
    assert load_scenario("payload_05").plant.payload == 0.5
    assert load_scenario("payload_05").nominal.payload == 0.0


def test_defaults_are_the_thesis():
    sc = Scenario()
    run = sc.to_run()
    assert run.plant == TwoLinkArm()
    assert run.controller == make_controller("smc")
    assert run.reference == THESIS_SLOW
    assert sc.torque_limit is None and math.isinf(run.torque_limit[0])
    # nominal stays the thesis arm when only the plant changes
    sc2 = parse_scenario("[plant]\nm1 = 1.5\n")
    assert sc2.nominal.m1 == 0.7 and sc2.to_run().controller.nominal.m1 == 0.7


BAD = [
    # (toml, key path, words that must appear)
    ("[plant]\nm3 = 1\n", "plant.m3", ["unknown key", "m1"]),
    ("[plant]\nm1 = 'heavy'\n", "plant.m1", ['"heavy"', "number", "kg"]),
    ("[plant]\nm1 = true\n", "plant.m1", ["true", "number"]),
    ("[plant]\nm1 = -1\n", "plant.m1", ["-1", "> 0"]),
    ("[controller]\nK = [24]\n", "controller.K", ["[24]", "2 entries"]),
    ("[controller]\nswitch = 'sine'\n", "controller.switch", ['"sine"', "sign, sat, tanh"]),
    ("[controller]\nKp = 3\n", "controller.Kp", ["unknown parameter", "allowed"]),
    ("[controller]\ntype = 'nope'\n", "controller.type", ['"nope"', "smc"]),
    ("[disturbance]\nd1 = '8*sin(t'\n", "disturbance.d1", ['"8*sin(t"', "syntax", "allowed"]),
    ("[disturbance]\nd2 = 'open(t)'\n", "disturbance.d2", ["not allowed"]),
    ("[disturbance]\nd1 = { kind = 'sines' }\n", "disturbance.d1.kind", ['"sines"', "uniform"]),
    ("[disturbance]\nd1 = { kind = 'sine', amplitude = 'x' }\n", "disturbance.d1.amplitude",
     ['"x"', "number"]),
    ("[disturbance]\nd3 = 1\n", "disturbance.d3", ["unknown key", "d1, d2"]),
    ("[reference]\nkind = 'spline'\n", "reference.kind", ['"spline"', "'quintic'"]),
    ("[reference]\nkind = 'expression'\nq1 = 'sin(x)'\nq2 = '0'\n", "reference.q1",
     ['"sin(x)"', "`x`"]),
    ("[reference]\nkind = 'cartesian'\nx = '3'\ny = '0'\n", "reference", ["workspace"]),
    ("reference = 3\n", "reference", ["table"]),
    ("[initial]\nq = [0.1]\n", "initial.q", ["2 entries"]),
    ("[initial]\nqd = [0.0, 'a']\n", "initial.qd[1]", ['"a"', "number"]),
    ("[sim]\ncontrol_rate = 3000\n", "sim.control_rate", ["3000", "multiple"]),
    ("[sim]\nt_final = 1\n", "sim.t_final", ["default `sim.transient` = 5.0", "t_final"]),
    ("seed = -1\n", "seed", [">= 0"]),
    ("seed = 1.5\n", "seed", ["integer"]),
    ("torque_limit = [10, 0]\n", "torque_limit", ["> 0"]),
    ("colour = 'red'\n", "colour", ["unknown key", "controller"]),
]  # fmt: skip


@pytest.mark.parametrize(("text", "path", "words"), BAD)
def test_bad_file_message_names_key_value_and_allowed(tmp_path, text, path, words):
    f = tmp_path / "scenario.toml"
    f.write_text(text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(f)
    msg = str(info.value)
    assert msg.startswith(f"{f}: `{path}`"), msg
    assert "\n" not in msg
    for w in words:
        assert w in msg, (w, msg)


def test_bad_toml_syntax_and_missing_files(tmp_path):
    f = tmp_path / "broken.toml"
    f.write_text("[plant\nm1 = 1\n")
    with pytest.raises(ScenarioError, match="broken.toml: not valid TOML"):
        load_scenario(f)
    with pytest.raises(ScenarioError, match="no such scenario file"):
        load_scenario(tmp_path / "nothing.toml")
    with pytest.raises(ScenarioError, match="built-ins: thesis_slow_sign"):
        load_scenario("no_such_case")


def test_name_defaults_to_file_stem(tmp_path):
    f = tmp_path / "my_case.toml"
    f.write_text("[plant]\nm1 = 1.0\n")
    assert load_scenario(f).name == "my_case"


def test_with_overrides():
    sc = load_scenario("thesis_slow_sign")
    new = sc.with_overrides({
        "plant.m1": 1.2, "controller.K": (20, np.float64(15)), "initial.q[0]": 0.1,
        "seed": 3, "sim.control_rate": 1e3, "disturbance.d1": {"kind": "sine", "amplitude": 2},
    })  # fmt: skip
    assert new.plant.m1 == 1.2 and new.nominal.m1 == 0.7
    assert new.controller.params["K"] == [20.0, 15.0]
    assert new.controller.params["switch"] == "sign"
    assert new.initial.q == [0.1, 0.0] and new.seed == 3 and new.sim.control_rate == 1e3
    assert new.with_overrides({"disturbance.d1.amplitude": 5}).disturbance.d1["amplitude"] == 5
    assert sc.plant.m1 == 0.7 and sc.controller.params["K"] == [17.0, 15.0]  # unchanged
    # another controller: its parameters start afresh
    pd = sc.with_overrides({"controller.type": "pd_gravity"})
    assert pd.controller.type == "pd_gravity" and "switch" not in pd.controller.params


@pytest.mark.parametrize(
    ("overrides", "words"),
    [
        ({"plant.m3": 1}, ["`plant.m3`", "unknown key"]),
        ({"plant.m1": -2}, ["`plant.m1`", "-2", "> 0"]),
        ({"controller.K": [1]}, ["`controller.K`", "2 entries"]),
        ({"disturbance.d1.amplitude": 5}, ["`disturbance.d1.amplitude`", "not a table"]),
        ({"initial.q[4]": 1.0}, ["`initial.q[4]`", "no entry 4"]),
        ({"nope": 1}, ["`nope`", "unknown key"]),
        ({"plant..m1": 1}, ["plant..m1"]),
    ],
)
def test_with_overrides_bad_path_or_value(overrides, words):
    with pytest.raises(ScenarioError) as info:
        load_scenario("thesis_slow_sign").with_overrides(overrides)
    for w in words:
        assert w in str(info.value), str(info.value)


def test_simulate_equals_the_engine_on_the_same_inputs():
    sc = load_scenario("thesis_slow_sign").with_overrides(
        {"sim.t_final": 0.5, "sim.transient": 0.25}
    )
    res = sc.simulate()
    assert res.info["scenario"] == "thesis_slow_sign"
    direct = simulate(
        TwoLinkArm(), make_controller("smc", K=(17, 15), switch="sign"), THESIS_SLOW,
        config=SimConfig(t_final=0.5, transient=0.25),
    )  # fmt: skip
    np.testing.assert_array_equal(res.q, direct.q)
    np.testing.assert_array_equal(res.tau, direct.tau)


def test_random_disturbance_reproducible_from_seed():
    sc = load_scenario("thesis_dist3").with_overrides({"sim.t_final": 1.2, "sim.transient": 0.5})
    a, b = sc.simulate(), sc.simulate()
    np.testing.assert_array_equal(a.disturbance, b.disturbance)
    c = sc.with_overrides({"seed": sc.seed + 1}).simulate()
    assert not np.array_equal(a.disturbance, c.disturbance)
    assert np.all(np.abs(a.disturbance) <= 10.0)


def test_torque_limit_and_sum_terms_round_trip():
    text = (
        "torque_limit = [30.0, 20.0]\n[disturbance]\n"
        "d1 = { kind = 'sum', terms = [1.5, 'sin(t)',"
        " { kind = 'step', time = 1.0, value = 2.0 }] }\n"
    )
    sc = parse_scenario(text)
    assert sc.to_run().torque_limit == (30.0, 20.0)
    assert parse_scenario(sc.to_toml()) == sc
    with pytest.raises(ScenarioError, match=r"`disturbance.d1.terms\[1\].omega`"):
        parse_scenario(
            "[disturbance]\nd1 = { kind = 'sum', terms = [1, { kind = 'sine', omega = 'a' }] }"
        )
