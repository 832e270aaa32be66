"""Risk measures and per-member values against hand calculations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from armlab.tune.objective import cvar, member_values, risk


def test_cvar_by_hand():
    # worst half of (1, 2, 3, 4): (3 + 4) / 2
    assert cvar([1.0, 2.0, 3.0, 4.0], 0.5) == pytest.approx(3.5, abs=1e-15)
    # tail mass 0.4: 4 with mass 0.25, 3 with mass 0.15 -> (4 * 0.25 + 3 * 0.15) / 0.4
    assert cvar([4.0, 1.0, 3.0, 2.0], 0.6) == pytest.approx(3.625, abs=1e-15)
    # tail mass 0.1 < 1/4: only the worst member
    assert cvar([1.0, 2.0, 3.0, 4.0], 0.9) == pytest.approx(4.0, abs=1e-15)


def test_cvar_is_the_rockafellar_uryasev_minimum():
    # CVaR = min over c of c + E[(x - c)+] / (1 - alpha); the minimum is at the VaR
    rng = np.random.default_rng(3)
    x = rng.lognormal(size=37)
    for alpha in (0.1, 0.5, 0.75, 0.95):
        grid = np.concatenate([x, np.linspace(x.min(), x.max(), 2001)])
        ru = min(c + np.mean(np.maximum(x - c, 0.0)) / (1 - alpha) for c in grid)
        assert cvar(x, alpha) == pytest.approx(ru, rel=1e-12)


def test_risk_measures_bound_each_other():
    x = np.array([0.3, 2.0, 0.7, 1.1, 5.0])
    assert risk(x, "mean") <= risk(x, "cvar", 0.5) <= risk(x, "max")
    assert risk(x, "mean") == pytest.approx(x.mean())
    assert risk([1.0, math.inf], "cvar", 0.5) == math.inf
    with pytest.raises(ValueError, match="alpha"):
        cvar(x, 1.0)


def test_member_values_weigh_joints_and_mark_failed_runs():
    m = {"rms_error": np.array([[1.0, 3.0], [2.0, 0.5], [np.nan, np.nan]]),
         "peak_torque": np.array([[10.0, 20.0], [30.0, 5.0], [np.nan, np.nan]])}  # fmt: skip
    done = np.array([True, True, False])
    v = member_values(m, {"rms_error": 2.0, "peak_torque_2": 0.1}, "max", done)
    assert v[0] == pytest.approx(2 * 3.0 + 0.1 * 20.0)
    assert v[1] == pytest.approx(2 * 2.0 + 0.1 * 5.0)
    assert v[2] == math.inf
    s = member_values(m, {"rms_error": 1.0}, "sum", done)
    assert s[:2] == pytest.approx([4.0, 2.5])
