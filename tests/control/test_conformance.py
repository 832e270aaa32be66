"""Conformance of every registered controller, through the public checker.

``armlab.control.check_controller`` (Gymnasium's ``env_checker`` made ours) checks the
declaration, the law and the behaviour on the seven thesis cases; every built-in must
pass it with no finding.  Beside it: the round trip through scenario files and a law
touching only its own column of the workspace.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from armlab.control import available, check_controller, make_controller
from armlab.scenarios import load_scenario, parse_scenario
from armlab.sim import loop as L
from armlab.sim.kernels import law_module

NAMES = available()


def test_registry_has_the_thesis_and_related_work_controllers():
    expected = {"smc", "computed_torque", "pd_gravity", "pid", "integral_smc", "pid_smc",
                "super_twisting", "terminal_smc", "slotine_li", "robust_bound", "smc_pe",
                "tdc", "ude", "ndob_ct"}  # fmt: skip
    assert expected <= set(NAMES)


@pytest.mark.parametrize("name", NAMES)
def test_builtin_passes_the_checker(name):
    report = check_controller(name)
    assert report.ok, str(report)
    assert report.checks == ["declaration", "law", "behaviour"]


@pytest.mark.parametrize("name", NAMES)
def test_round_trip_through_scenario_files(name):
    c = make_controller(name)
    again = make_controller(name, **{k: v for k, v in c.to_dict().items() if k != "type"})
    assert again == c
    sc = load_scenario("thesis_dist2").with_overrides({"controller.type": name})
    assert sc.to_run().controller == c
    assert parse_scenario(sc.to_toml()).to_run().controller == c


@pytest.mark.parametrize("name", NAMES)
def test_law_touches_only_its_column_and_never_its_parameters(name):
    c = make_controller(name)
    mod = law_module(c.compiled_law())
    W = np.zeros((L.N_ROWS_ALL, L._RS))
    row = c.param_row()
    x0 = c.initial_state(np.zeros(2), np.zeros(2), np.zeros(6))
    for i in (0, 1):
        W[L._CP:L._CP + row.size, i] = row
        W[L._CS:L._CS + x0.size, i] = x0
    q1, q2, qd1, qd2 = 0.1, -0.2, 0.3, -0.1
    W[L._Q1, 0], W[L._Q2, 0], W[L._W1, 0], W[L._W2, 0] = q1, q2, qd1, qd2
    W[L._S1, 0], W[L._C1, 0], W[L._S2, 0], W[L._C2, 0] = (math.sin(q1), math.cos(q1),
                                                          math.sin(q2), math.cos(q2))  # fmt: skip
    W[L._REF:L._REF + 6, 0] = (0.2, 0.1, 0.0, 0.5, -0.3, 0.2)
    before = W.copy()
    for k in range(5):
        mod.law_fn(W, 0, k * 1e-4, 1e-4)
        assert np.all(np.isfinite(W[L._UC:L._UC + 2, 0]))
    np.testing.assert_array_equal(W[:, 1:], before[:, 1:])  # other arms untouched
    np.testing.assert_array_equal(W[L._CP:, 0][: row.size], before[L._CP:, 0][: row.size])
    np.testing.assert_array_equal(W[: L._OUT, 0], before[: L._OUT, 0])  # measurements
