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
    p = s["passed"]
    assert 0 <= p["ci95"][0] <= p["rate"] <= p["ci95"][1] <= 1
    assert "95 % Wilson interval" in (tmp_path / "out" / "summary.md").read_text()


def test_figure_functions_draw_into_a_given_axes():
    """plots.sweep functions take data and an optional ax and return what they drew."""
    import numpy as np
    from matplotlib.figure import Figure

    from armlab.plots import sweep as ps

    fig = Figure()
    ax = fig.add_subplot()
    x = np.linspace(0, 1, 20)
    v = x**2
    failed = x > 0.9
    assert ps.plot_metric(x, v, failed, xlabel="x", ylabel="v", ax=ax) is ax
    assert len(ax.lines) == 2  # finished dots and failed crosses
    ax2, im = ps.plot_heatmap([1, 2], [3, 4, 5], np.arange(6.0).reshape(3, 2), xlabel="a",
                              ylabel="b", label="v")  # fmt: skip
    assert im.get_array().shape == (3, 2) and ax2.figure is not fig
    ax3 = ps.plot_histogram(v, xlabel="v", bound=0.5)
    assert sum(p.get_height() for p in ax3.patches) == 20
    ax4 = ps.plot_pass_rate([0, 1], [0.5, 1.0], [0.2, 0.7], [0.8, 1.0], xlabel="m")
    assert ax4.get_ylim() == (-0.03, 1.03)


def test_library_code_selects_no_backend():
    """The summary and the sweep figures never call matplotlib.use."""
    from pathlib import Path

    import armlab.batch.summary as summary
    import armlab.plots.sweep as ps

    for mod in (summary, ps):
        assert "matplotlib.use(" not in Path(mod.__file__).read_text()
