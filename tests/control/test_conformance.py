"""Conformance of every registered controller (as Gymnasium's ``env_checker``).

For each name in :func:`armlab.control.available`: the interface contract of
:class:`armlab.control.Controller`, finite torques on the seven thesis cases (2 s runs),
bit-identical results for equal seeds, no mutation of the controller or of the law's
parameter matrix, state reset between runs, a batch of two equal to two single runs, and
use by name in scenario files.
"""

from __future__ import annotations

import dataclasses
import math
import re
import sys

import numpy as np
import pytest

from armlab.control import available, make_controller
from armlab.scenarios import THESIS_CASES, load_scenario, parse_scenario
from armlab.sim import SimConfig, simulate, simulate_batch

NAMES = available()
SHORT = SimConfig(t_final=2.0, transient=1.0)


def _runs(name: str, cases=THESIS_CASES) -> list:
    out = []
    for case in cases:
        run = load_scenario(case).to_run()
        ctrl = make_controller(name, run.controller.nominal)
        out.append(dataclasses.replace(run, controller=ctrl))
    return out


def _single(run, config=SHORT):
    return simulate(run.plant, run.controller, run.reference, run.disturbance, q0=run.q0,
                    qd0=run.qd0, seed=run.seed, torque_limit=run.torque_limit, config=config,
                    warn=False)  # fmt: skip


def test_registry_has_the_thesis_and_related_work_controllers():
    expected = {"smc", "computed_torque", "pd_gravity", "pid", "integral_smc", "pid_smc",
                "super_twisting", "terminal_smc", "slotine_li", "robust_bound", "smc_pe",
                "tdc", "ude", "ndob_ct"}  # fmt: skip
    assert expected <= set(NAMES)


@pytest.mark.parametrize("name", NAMES)
def test_interface_contract(name):
    c = make_controller(name)
    row = c.param_row()
    assert row.ndim == 1 and row.dtype == np.float64 and not np.isnan(row).any()
    np.testing.assert_array_equal(row[:9], c.nominal_row())
    ref0 = np.array([0.5, 0.2, 0.0, -0.4, -0.3, 0.0])
    x0 = np.asarray(c.initial_state(np.zeros(2), np.zeros(2), ref0), dtype=float)
    assert x0.shape == (len(c.state_names),) and np.all(np.isfinite(x0))
    assert len(set(c.state_names)) == len(c.state_names)
    assert np.asarray(c.boundary(), dtype=float).shape == (2,)
    rate = c.loop_rate()
    assert rate is None or (math.isfinite(rate) and rate > 0)
    assert c.sampling_warning(1e-4) is None  # the thesis rate suits every default
    hash(c)  # frozen and hashable (the engine keys on controllers)
    doc = sys.modules[type(c).__module__].__doc__ or ""
    assert re.search(r"(19|20)\d\d|[Tt]hesis", doc), "the module must cite its source"
    assert (type(c).__doc__ or "").strip()


@pytest.mark.parametrize("name", NAMES)
def test_round_trip_through_scenario_files(name):
    c = make_controller(name)
    again = make_controller(name, **{k: v for k, v in c.to_dict().items() if k != "type"})
    assert again == c
    sc = load_scenario("thesis_dist2").with_overrides({"controller.type": name})
    assert sc.to_run().controller == c
    assert parse_scenario(sc.to_toml()).to_run().controller == c


@pytest.mark.parametrize("name", NAMES)
def test_finite_torque_on_the_thesis_cases(name):
    runs = _runs(name)
    out = simulate_batch(runs, SHORT, record_stride=20, warn=False)
    assert np.all(out.status == 0), [out.message(i) for i in range(out.n)]
    tau = out.trajectories[6:8]
    assert np.all(np.isfinite(tau)) and np.all(np.isfinite(out.trajectories[0:4]))
    for key in ("rms_error", "peak_torque", "control_energy", "torque_variation"):
        assert np.all(np.isfinite(out.metrics[key])), key
    assert np.all(np.isfinite(out.final_controller_state))


@pytest.mark.parametrize("name", NAMES)
def test_determinism_no_mutation_and_state_reset(name):
    (run,) = _runs(name, ("thesis_dist3",))  # random disturbance: the seed matters
    ctrl = run.controller
    before = (ctrl.to_dict(), ctrl.param_row().copy())
    a = _single(run)
    b = _single(run)  # consecutive runs: the state starts afresh each time
    for f in ("q", "qd", "tau", "s", "estimate", "disturbance"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)
    for k in a.metrics:
        np.testing.assert_array_equal(a.metrics[k], b.metrics[k], err_msg=k)
    assert ctrl.to_dict() == before[0]
    np.testing.assert_array_equal(ctrl.param_row(), before[1])
    c = _single(dataclasses.replace(run, seed=run.seed + 1))
    assert not np.array_equal(a.disturbance, c.disturbance)


@pytest.mark.parametrize("name", NAMES)
def test_batch_of_two_equals_single_runs(name):
    runs = _runs(name, ("thesis_dist2", "thesis_parametric"))
    out = simulate_batch(runs, SHORT, warn=False)
    for i, run in enumerate(runs):
        single = simulate_batch([run], SHORT, warn=False)
        for k, v in out.metrics.items():
            np.testing.assert_array_equal(v[i], single.metrics[k][0], err_msg=k)
        np.testing.assert_array_equal(out.final_state[i], single.final_state[0])
        np.testing.assert_array_equal(out.final_controller_state[:, i],
                                      single.final_controller_state[:, 0])  # fmt: skip


@pytest.mark.parametrize("name", NAMES)
def test_law_touches_only_its_column_and_never_its_parameters(name):
    c = make_controller(name)
    P = np.ascontiguousarray(np.stack([c.param_row()] * 2, axis=1))
    n_state = max(1, len(c.state_names))
    x0 = np.asarray(c.initial_state(np.zeros(2), np.zeros(2), np.zeros(6)), dtype=float)
    X = np.zeros((n_state, 2))
    if c.state_names:
        X[:, 0] = X[:, 1] = x0
    P0, X0 = P.copy(), X.copy()
    q1, q2, qd1, qd2 = 0.1, -0.2, 0.3, -0.1
    args = (q1, q2, qd1, qd2, math.sin(q1), math.cos(q1), math.sin(q2), math.cos(q2),
            math.sin(q1 + q2), math.cos(q1 + q2), 0.2, 0.1, 0.0, 0.5, -0.3, 0.2)  # fmt: skip
    for k in range(5):
        out = type(c).law(P, X, 0, k * 1e-4, 1e-4, *args)
        assert len(out) == 8 and all(np.isfinite(out[:4]))
    np.testing.assert_array_equal(P, P0)
    np.testing.assert_array_equal(X[:, 1], X0[:, 1])
