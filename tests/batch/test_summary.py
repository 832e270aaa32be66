"""Success rate with a Wilson interval, and the summary of studies of every shape."""

from __future__ import annotations

import json

import pytest

from armlab.batch import run_sweep, wilson_interval
from tests.batch.conftest import write_study

FAST = """
base = "thesis_slow_sat"
chunk_size = 4
[overrides]
"sim.t_final" = 0.1
"sim.transient" = 0.05
"sim.dt" = 2e-4
"sim.control_rate" = 5000.0
"""


def test_wilson_interval_values():
    # closed form against scipy's binomtest (Wilson score interval)
    from scipy.stats import binomtest

    for k, n in [(0, 10), (3, 10), (10, 10), (57, 80), (1, 1)]:
        ci = binomtest(k, n).proportion_ci(0.95, method="wilson")
        assert wilson_interval(k, n) == pytest.approx((ci.low, ci.high), abs=1e-12)
    assert wilson_interval(0, 0) == (0.0, 1.0)
    with pytest.raises(ValueError):
        wilson_interval(5, 3)


ALL = ["robustness_map.png", "success_rate.png", "histograms.png"]
RANDOM2 = """
[[random]]
path = "plant.m1"
distribution = "uniform"
low = 0.5
high = 1.0
[[random]]
path = "nominal.m2"
distribution = "normal"
mean = 0.5
std = 0.02
[success]
rms_error_1 = 0.3
[summary]
worst = 0
"""


@pytest.mark.parametrize(
    "top, tables, figures",
    [
        # one run, nothing varied: no map, a success bar
        ("", "", ALL[1:]),
        # one grid axis: the metric against it
        ("", '[[grid]]\npath = "plant.m2"\nvalues = [0.4, 0.6]\n', ALL),
        # two random inputs: a scatter, success in quantile bins
        ("n_samples = 16\n", RANDOM2, ALL),
    ],
)
def test_summary_of_every_shape(tmp_path, top, tables, figures):
    study = write_study(tmp_path, top + FAST + tables)
    run_sweep(study, tmp_path / "out", progress=False)
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert s["figures"] == figures
    for f in figures:
        assert (tmp_path / "out" / f).is_file()
    assert 0 <= s["success"]["ci95"][0] <= s["success"]["rate"] <= s["success"]["ci95"][1] <= 1
    assert "Wilson 95 %" in (tmp_path / "out" / "summary.md").read_text()
