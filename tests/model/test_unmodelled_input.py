"""Input checks of the unmodelled dynamics (``[actuator]``, ``[sensor]``, Stribeck keys).

* An actuator whose pole the plant's fixed RK4 step cannot integrate is refused before
  any simulation, by the scenario, by ``simulate`` / ``simulate_batch`` and by the CLI;
  the stated limits are checked against RK4 stepped by hand on ``x' = lambda x``.
* Keys of a part that is off (``time_constant`` without ``model``, ...) are refused unless
  the selector is written, in a scenario file and in the Python parts
  (``Actuator(time_constant=...)``); a sweep over the selector still takes them.
* ``sensor.counts_per_rev`` is a whole number.

Nothing here runs the compiled loop: every refusal comes before it.
"""

from __future__ import annotations

import cmath
import math
import tomllib

import numpy as np
import pytest
from typer.testing import CliRunner

from armlab.cli import app
from armlab.control import make_controller
from armlab.errors import ParameterError, ScenarioError
from armlab.model import TwoLinkArm
from armlab.model.unmodelled import Actuator, Friction, Sensor, Unmodelled, step_problem
from armlab.scenarios import load_scenario, validate
from armlab.sim import Run, SimConfig, simulate, simulate_batch
from armlab.sim.stability import RK4_REAL_LIMIT, rk4_factor, rk4_ray_limit
from armlab.trajectory import THESIS_FAST

H = 1e-4
CTRL = make_controller("smc", nominal=TwoLinkArm())


def rk4_growth(lam: complex, h: float, steps: int = 1) -> float:
    """|x_n / x_0| of ``steps`` classical RK4 steps (the four stages, written out) of
    ``x' = lam x`` from ``x_0 = 1``."""
    x = 1.0 + 0j
    for _ in range(steps):
        k1 = lam * x
        k2 = lam * (x + 0.5 * h * k1)
        k3 = lam * (x + 0.5 * h * k2)
        k4 = lam * (x + h * k3)
        x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return abs(x)


# ------------------------------------------------------------------ RK4's region


@pytest.mark.parametrize("angle", [math.pi, 3.0, 2.5, math.acos(-0.7), 1.7, math.pi / 2 + 1e-3])
def test_ray_limit_is_where_stepping_by_hand_starts_to_grow(angle):
    r = rk4_ray_limit(angle)
    w = cmath.exp(1j * angle)
    assert rk4_growth(r * (1 - 1e-4) * w, 1.0, 200) < 1.0
    assert rk4_growth(r * (1 + 1e-4) * w, 1.0, 200) > 1.0
    assert rk4_factor(r * w) == pytest.approx(1.0, abs=1e-9)


def test_real_limit_is_the_textbook_value():
    # Hairer & Wanner II, fig. IV.2.1: the real interval of RK4 is [-2.785, 0]
    assert RK4_REAL_LIMIT == pytest.approx(2.7853, abs=5e-5)
    assert rk4_ray_limit(math.pi) == pytest.approx(RK4_REAL_LIMIT, rel=1e-12)
    # and 2 sqrt 2 on the imaginary axis, the limit as the ray turns up to it
    assert rk4_ray_limit(math.pi / 2 + 1e-6) == pytest.approx(2 * math.sqrt(2), rel=1e-4)


# ------------------------------------------------------------------ actuator vs the step


def stated_bound(problem) -> float:
    """The number in ``allowed`` (``"`time_constant` >= 3.591e-05 s"`` -> 3.591e-05)."""
    return float(problem.allowed.split("=", 1)[1].split()[0])


def test_first_order_4e5_passes_3e5_is_refused_and_the_stated_bound_is_exact():
    assert step_problem(Actuator(model="first_order", time_constant=4e-5), H) is None
    p = step_problem(Actuator(model="first_order", time_constant=[0.01, 3e-5]), H)
    assert (p.field, p.joint, p.value) == ("time_constant", 1, 3e-5)
    assert rk4_growth(-1 / 3e-5, H) == pytest.approx(p.factor, rel=1e-12) and p.factor > 1
    bound = stated_bound(p)
    exact = H / RK4_REAL_LIMIT  # T >= h / 2.7853
    assert exact <= bound < exact * (1 + 1e-3)
    assert step_problem(Actuator(model="first_order", time_constant=bound), H) is None
    assert step_problem(Actuator(model="first_order", time_constant=exact * 0.999), H)
    msg = p.message(H)
    for w in ("joint 2", "3e-05 s", "`sim.dt` = 0.0001 s", "`time_constant` >= 3.591e-05 s",
              "smaller `sim.dt`"):  # fmt: skip
        assert w in msg, (w, msg)


@pytest.mark.parametrize("damping", [0.7, 0.2, 1.0, 3.0])
def test_second_order_bound_agrees_with_its_poles_stepped_by_hand(damping):
    p = step_problem(Actuator(model="second_order", natural_frequency=1e5, damping=damping), H)
    assert p.field == "natural_frequency" and f"`damping` = {damping:g}" in p.allowed
    w_max = stated_bound(p)
    for w, grows in ((w_max, False), (w_max * 1.002, True)):
        # the poles of tau'' = w^2 (u - tau) - 2 zeta w tau', independently of the code
        poles = np.roots([1.0, 2 * damping * w, w * w])
        growth = max(rk4_growth(lam, H, 500) for lam in poles)
        assert (growth > 1.0) == grows, (w, growth)
        got = step_problem(Actuator(model="second_order", natural_frequency=w,
                                    damping=damping), H)  # fmt: skip
        assert (got is not None) == grows, (w, got)


def test_dc_motor_names_the_parameter_of_its_fast_pole():
    a = Actuator(model="dc_motor", resistance=2.0, inductance=1e-3, current_loop_bandwidth=500.0)
    # characteristic polynomial (s + wc)(s + R/L) of the state matrix
    assert sorted(a.poles(0).real) == pytest.approx([-2000.0, -500.0])
    slow_l = step_problem(Actuator(model="dc_motor", inductance=1e-7), H)
    assert slow_l.field == "inductance" and slow_l.value == 1e-7
    assert stated_bound(slow_l) == pytest.approx(1.0 * H / RK4_REAL_LIMIT, rel=1e-3)
    fast_loop = step_problem(Actuator(model="dc_motor", current_loop_bandwidth=3e4), H)
    assert fast_loop.field == "current_loop_bandwidth"
    assert stated_bound(fast_loop) == pytest.approx(RK4_REAL_LIMIT / H, rel=1e-3)
    assert step_problem(Actuator(model="dc_motor"), H) is None  # the defaults run


def test_the_api_refuses_before_the_loop_and_names_the_run():
    fast = Unmodelled(actuator=Actuator(model="first_order", time_constant=3e-5))
    ok = Run(plant=TwoLinkArm(), controller=CTRL, reference=THESIS_FAST)
    bad = Run(plant=TwoLinkArm(), controller=CTRL, reference=THESIS_FAST, unmodelled=fast)
    cfg = SimConfig(t_final=0.1, transient=0.0)
    with pytest.raises(ParameterError, match=r"^`runs\[1\].actuator.time_constant`: joint 1:.*"
                       r"`sim.dt` = 0.0001 s.*>= 3.591e-05 s"):  # fmt: skip
        simulate_batch([ok, bad], cfg, warn=False)
    with pytest.raises(ParameterError, match=r"^`actuator.time_constant`"):
        simulate(TwoLinkArm(), CTRL, THESIS_FAST, unmodelled=fast, config=cfg, warn=False)
    # a smaller step integrates it: 1e-5 s gives h / T = 0.33
    small = SimConfig(t_final=0.1, transient=0.0, dt=1e-5)
    assert step_problem(fast.actuator, small.h) is None


def test_scenario_and_cli_refuse_with_one_line_and_no_folder(tmp_path):
    with pytest.raises(ScenarioError, match=r"^c.toml: `actuator.natural_frequency`: value "
                       r"100000.0 is invalid: .*`sim.dt` = 0.0001 s"):  # fmt: skip
        validate({"actuator": {"model": "second_order", "natural_frequency": 1e5}}, "c.toml")
    validate({"actuator": {"model": "second_order", "natural_frequency": 1e5},
              "sim": {"dt": 1e-6}})  # fmt: skip
    out = tmp_path / "out"
    res = CliRunner().invoke(app, ["simulate", "hold_fixed", "--out", str(out), "--no-plot",
                                   "--no-html", "--set",
                                   'actuator={model="dc_motor",inductance=1e-7}'])  # fmt: skip
    assert res.exit_code == 2
    err = res.stderr.strip().splitlines()
    assert len(err) == 1 and "`actuator.inductance`" in err[0] and "sim.dt" in err[0], err
    assert "Traceback" not in res.output and not out.exists()


def test_no_shipped_scenario_is_refused():
    from armlab.scenarios import builtin_names

    for name in builtin_names():
        load_scenario(name)  # validation includes the step check


# ------------------------------------------------------------------ keys of a part that is off


@pytest.mark.parametrize(
    ("table", "key", "hint"),
    [
        ({"actuator": {"time_constant": 0.05}}, "actuator.time_constant", '"first_order"'),
        ({"actuator": {"damping": 0.5, "rate_limit": 100.0}}, "actuator.damping",
         '"second_order"'),
        ({"actuator": {"inductance": 1e-3}}, "actuator.inductance", '"dc_motor"'),
        ({"sensor": {"velocity_cutoff": 50.0}}, "sensor.velocity_cutoff", '"difference"'),
        ({"plant": {"vs1": 0.05}}, "plant.vs1", "`plant.fs1`"),
        ({"plant": {"fs1": 2.0, "vs2": 0.05}}, "plant.vs2", "`plant.fs2`"),
        ({"plant": {"coulomb_eps": 0.01}}, "plant.coulomb_eps", "`plant.fc1`"),
        ({"plant": {"fc1": 1.0, "coulomb_eps2": 0.01}}, "plant.coulomb_eps2", "`plant.fc2`"),
    ],
)  # fmt: skip
def test_a_key_of_a_part_that_is_off_is_refused(table, key, hint):
    with pytest.raises(ScenarioError) as info:
        validate(table, "c.toml")
    msg = str(info.value)
    assert msg.startswith(f"c.toml: `{key}`: value ") and "would do nothing" in msg, msg
    assert hint in msg and "\n" not in msg


@pytest.mark.parametrize(
    "table",
    [
        {"actuator": {"model": "none", "time_constant": 0.05}},  # written explicitly
        {"actuator": {"rate_limit": 100.0}},  # any model
        {"sensor": {"velocity": "true", "velocity_cutoff": 50.0}},
        {"plant": {"fs1": 0.0, "vs1": 0.05}},
        {"plant": {"fc2": 1.0, "coulomb_eps": 0.01}},  # regularises joint 2
    ],
)
def test_a_written_selector_accepts_the_keys(table):
    validate(table)


@pytest.mark.parametrize(
    ("make", "key", "hint"),
    [
        (lambda: Actuator(time_constant=0.05), "actuator.time_constant", "model='first_order'"),
        (lambda: Actuator(damping=0.5, rate_limit=100.0), "actuator.damping",
         "model='second_order'"),
        (lambda: Actuator(inductance=2e-3), "actuator.inductance", "model='dc_motor'"),
        (lambda: Sensor(velocity_cutoff=50.0), "sensor.velocity_cutoff",
         "velocity='difference'"),
        (lambda: Friction(vs=[0.01, 0.05]), "plant.vs", "set fs"),
    ],
)  # fmt: skip
def test_a_python_part_refuses_a_key_its_left_out_selector_does_not_read(make, key, hint):
    # the dataclasses apply the scenario files' rule: the value would do nothing
    with pytest.raises(ParameterError) as info:
        make()
    msg = str(info.value)
    assert msg.startswith(f"`{key}` = ") and "would do nothing" in msg and hint in msg, msg


def test_a_python_part_with_its_selector_given_takes_every_key():
    assert Actuator(model="none", time_constant=0.05).model == "none"
    assert Actuator(model="first_order", time_constant=0.05).time_constant == (0.05, 0.05)
    assert Actuator(time_constant=0.005) == Actuator()  # the default value changes nothing
    assert not Actuator().active and Actuator(rate_limit=100.0).active  # any model
    assert Sensor(velocity="true", velocity_cutoff=50.0).velocity == "true"
    assert Friction(fs=0.0, vs=0.05).vs == (0.05, 0.05) and Friction() == Friction(fs=0)
    # what a part writes out reads back (every field given, the selector included)
    um = Unmodelled(actuator=Actuator(model="second_order", damping=0.5),
                    sensor=Sensor(velocity="difference", velocity_cutoff=20.0))  # fmt: skip
    d = um.to_dict()
    assert Actuator(**d["actuator"]) == um.actuator and Sensor(**d["sensor"]) == um.sensor


def test_overrides_of_a_part_that_is_off_are_refused_and_written_files_read_back():
    with_limit = validate({"actuator": {"rate_limit": 100.0}})
    with pytest.raises(ScenarioError, match=r"`actuator.time_constant`.*would do nothing"):
        with_limit.with_overrides({"actuator.time_constant": 0.05})
    with pytest.raises(ScenarioError, match=r"`plant.coulomb_eps`"):
        load_scenario("hold_fixed").with_overrides({"plant.coulomb_eps": 0.01})
    lag = with_limit.with_overrides({"actuator.model": "first_order",
                                     "actuator.time_constant": 0.05})  # fmt: skip
    assert lag.to_run().unmodelled.actuator.time_constant == (0.05, 0.05)
    # a written file has every key, its selectors included: it reads back
    again = validate(tomllib.loads(with_limit.to_toml()))
    assert again.to_run().unmodelled == with_limit.to_run().unmodelled


SWEEP = """
name = "models"
base = "{base}"
{overrides}
[[grid]]
path = "actuator.model"
values = ["none", "first_order", "second_order"]
"""


@pytest.mark.parametrize("where", ["base", "overrides"])
def test_a_sweep_over_the_model_takes_the_model_keys(tmp_path, where):
    from armlab.batch import load_study, make_plan

    keys = {"time_constant": 0.003, "natural_frequency": 500.0}
    if where == "base":  # the base file writes the model explicitly
        (tmp_path / "base.toml").write_text(
            '[actuator]\nmodel = "none"\ntime_constant = 0.003\nnatural_frequency = 500.0\n'
        )
        text = SWEEP.format(base="base.toml", overrides="")
    else:  # the fixed overrides set the keys, the axis the model
        lines = "\n".join(f'"actuator.{k}" = {v}' for k, v in keys.items())
        text = SWEEP.format(base="hold_fixed", overrides=f"[overrides]\n{lines}\n")
    path = tmp_path / "study.toml"
    path.write_text(text)
    study, text = load_study(path)
    plan = make_plan(study, text, path)
    acts = [plan.scenario(i).to_run().unmodelled.actuator for i in range(plan.n_runs)]
    assert [a.model for a in acts] == ["none", "first_order", "second_order"]
    assert all(a.time_constant == (0.003, 0.003) for a in acts)
    assert acts[2].natural_frequency == (500.0, 500.0)


# ------------------------------------------------------------------ encoder counts


def test_counts_per_rev_is_a_whole_number():
    with pytest.raises(ScenarioError, match=r"`sensor.counts_per_rev`: value 100.5 is invalid: "
                       r"expected a whole number"):  # fmt: skip
        validate({"sensor": {"counts_per_rev": 100.5}}, "c.toml")
    with pytest.raises(ScenarioError, match=r"value -5 is invalid"):
        validate({"sensor": {"counts_per_rev": -5}}, "c.toml")
    with pytest.raises(ParameterError, match=r"`sensor.counts_per_rev`.*whole number"):
        Sensor(counts_per_rev=[4096, 100.5])
    sc = validate({"sensor": {"counts_per_rev": 4096.0}})  # as older files wrote it
    assert sc.to_run().unmodelled.sensor.counts_per_rev == (4096, 4096)
    text = sc.to_toml()
    assert "counts_per_rev = 4096 " in text and "4096.0" not in text
    assert tomllib.loads(text)["sensor"]["counts_per_rev"] == 4096


def test_nominal_unknown_key_lists_only_its_own_keys():
    with pytest.raises(ScenarioError) as info:
        validate({"nominal": {"m3": 1.0}}, "c.toml")
    msg = str(info.value)
    assert "allowed keys: m1" in msg and "fc2" in msg
    assert not any(k in msg for k in ("fs1", "vs1", "coulomb_eps"))
