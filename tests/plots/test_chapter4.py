"""Thesis chapter 4 illustrations: the numbers they show, and that they draw headless."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from armlab.plots import chapter4 as c4


def test_ellipse_invariant_is_conserved():
    spread = c4.ellipse_invariant_spread(periods=2.0)
    assert spread.shape == (len(c4.DEFAULT_ELLIPSE_STARTS),)
    assert np.all(spread < 1e-6)
    # the orbits close: back at the start after one period
    for tr in c4.ellipse_trajectories(periods=1.0):
        assert abs(tr.x[-1] - tr.x[0]) < 1e-7 and abs(tr.xdot[-1] - tr.xdot[0]) < 1e-7


def test_spiral_radius_strictly_decreases():
    traj = c4.switching_spiral()
    _, _, r = c4.x_axis_crossings(traj)
    assert r.size == 6
    assert np.all(np.diff(r) < 0)
    ratios = c4.spiral_radius_ratios(traj)
    np.testing.assert_allclose(ratios, np.sqrt(c4.DEFAULT_K1 / c4.DEFAULT_K2), rtol=1e-6)
    # V = x^2 + xdot^2 decreases along the whole trajectory (thesis eq. 4.6)
    assert np.all(np.diff(traj.radius) < 0)
    # closed form of the first crossing: x = -sqrt(k1/k2) x0
    _, xc, _ = c4.x_axis_crossings(traj)
    assert xc[0] == pytest.approx(-0.5, rel=1e-8)


def test_spiral_rejects_bad_gains():
    with pytest.raises(ValueError, match="k1"):
        c4.switching_spiral(k1=1.5, k2=2.0)


def test_sliding_phase_is_exponential():
    trajs = c4.sliding_trajectories()
    assert c4.sliding_reach_time_error(trajs) < 1e-8
    assert c4.sliding_decay_deviation(trajs) < 1e-7
    for tr in trajs:
        s = tr.edot + tr.lam * tr.e
        after = tr.t >= tr.t_reach
        assert np.max(np.abs(s[after])) < 1e-7
        assert np.all(np.abs(s[~after]) > 0)


def test_sign_chatters_sat_does_not():
    runs = c4.chattering_runs()
    tv_sign = c4.total_variation(runs["sign"].tau)
    tv_sat = c4.total_variation(runs["sat"].tau)
    assert tv_sign > 100 * tv_sat
    # sign: flips of 2 K at most samples once on the surface
    assert tv_sign > 0.5 * 2 * 5.0 * runs["sign"].t.size
    # sat: inside the layer the torque follows the equivalent torque -d
    late = runs["sat"].t > 1.0
    # (first-order lag J phi / K = 0.02 s: error about 2 pi f_d D J phi / K = 0.13 N m)
    assert np.max(np.abs(runs["sat"].tau[late] + runs["sat"].d[late])) < 0.2
    assert np.max(np.abs(runs["sat"].s[late])) < runs["sat"].phi


def test_checks_dict():
    checks = c4.chapter4_checks()
    assert checks["ellipse_invariant_spread"] < 1e-6
    assert checks["spiral_radius_ratio_max"] < 1.0
    assert checks["spiral_radius_ratio_max_error"] < 1e-6
    assert checks["sliding_decay_deviation"] < 1e-7
    assert checks["tv_ratio"] > 100
    assert all(isinstance(v, float) for v in checks.values())


def test_figures_save_headless(tmp_path):
    figs = c4.chapter4_figures()
    assert list(figs) == [f"fig4_{i}" for i in range(1, 7)]
    for key, fig in figs.items():
        num = key.replace("fig4_", "4.")
        assert f"Thesis fig. {num}" in fig.get_suptitle()
        labelled = [ax for ax in fig.axes if ax.get_ylabel()]
        assert labelled
        for ax in labelled:  # units in the labels
            assert "(" in ax.get_ylabel()
            assert "(" in ax.get_xlabel() or not ax.get_xlabel()
        assert "(" in labelled[-1].get_xlabel()
        path = tmp_path / f"{key}.png"
        fig.savefig(path, dpi=60)
        assert path.stat().st_size > 1000


def test_import_does_not_load_matplotlib():
    code = (
        "import sys, armlab, armlab.plots, armlab.plots.chapter4, armlab.metrics;"
        "assert 'matplotlib' not in sys.modules, 'matplotlib imported'"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
