"""The parts of the pages that need no browser: decimation, tables, text, units."""

from __future__ import annotations

import numpy as np
import pytest

from armlab.html.common import Decimated, envelope, envelope_note, json_script, table
from armlab.html.compare import front_mask
from armlab.html.from_matplotlib import plain_text, to_plotly
from armlab.html.tune import objective_unit


def test_decimation_keeps_ends_and_says_so():
    d = Decimated(10_001, 4000)
    assert d.step == 3 and d.index[0] == 0 and d.index[-1] == 10_000
    assert d.index.size <= 4001 and np.all(np.diff(d.index) <= d.step)
    assert "one in 3 of 10001" in d.note() and "timeseries.csv" in d.note("timeseries.csv")
    assert Decimated(50, 4000).note().startswith("All 50")
    with pytest.raises(ValueError, match="max_points"):
        Decimated(10, 1)


def test_envelope_keeps_the_band_of_a_chattering_signal():
    t = np.linspace(0.0, 1.0, 100_001)
    y = np.where(np.arange(t.size) % 2 == 0, 1.0, -1.0) * 5.0 + t  # +-5 N m band on a ramp
    tt, yy = envelope(t, y, 4000)
    assert tt.size <= 4001 and np.all(np.diff(tt) >= 0)
    assert yy.max() == pytest.approx(y.max()) and yy.min() == pytest.approx(y.min())
    assert "min/max envelope of 4000 points" in envelope_note(t.size, 4000)
    assert "all 10 recorded" in envelope_note(10, 4000)


def test_table_escapes_and_sorts_by_value():
    html = table([{"a": "<b>", "v": 0.5}, {"a": "x", "v": float("nan")}], ["a", "v"], sortable=True)
    assert "&lt;b&gt;" in html and "<b>" not in html
    assert 'class="sortable"' in html and 'data-value="0.5"' in html and ">-<" in html


def test_json_script_cannot_close_the_script():
    assert "</script>" not in json_script("X", {"s": "</script><script>alert(1)"})
    with pytest.raises(ValueError, match="JavaScript name"):
        json_script("x; alert(1)", {})


def test_front_of_two_minimised_values():
    x = np.array([1.0, 2.0, 3.0, 2.5, np.nan])
    y = np.array([3.0, 1.0, 0.5, 2.0, 0.1])
    assert front_mask(x, y).tolist() == [True, True, True, False, False]


def test_plain_text_of_mathtext():
    assert plain_text(r"$\theta_1$ (deg)") == "θ1 (deg)"
    assert plain_text(r"$\dot{s}_2$ (rad/s)") == "s\u03072 (rad/s)"
    assert plain_text(r"$|s| \leq \phi$ = 0.1") == "|s| ≤ φ = 0.1"
    assert plain_text("plain (N m)") == "plain (N m)"


def test_objective_unit():
    assert objective_unit({"rms_error_after": 1.0}) == "rad"
    assert objective_unit({"rms_error_after": 1.0, "max_error": 2.0}) == "rad"
    assert objective_unit({"rms_error_after": 1.0, "torque_variation": 1e-5}) == (
        "weighted sum of metrics"
    )


def test_matplotlib_figure_redrawn_with_its_data_and_labels():
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6, 6))
    ax = fig.subplots(2, 1)
    x = np.linspace(0, 1, 50)
    ax[0].plot(x, x**2, "k--", label=r"$\tau_1$")
    ax[0].axhspan(-0.1, 0.1, color="0.9")
    ax[1].semilogy(x, np.exp(x), label="_hidden")
    ax[1].scatter([0.5], [2.0], label="point")
    ax[0].set_ylabel(r"$\tau_1$ (N m)")
    ax[1].set_xlabel("time $t$ (s)")
    p = to_plotly(fig)
    assert len(p.data) == 3
    np.testing.assert_allclose(p.data[0].y, x**2)
    assert p.data[0].line.dash == "dash" and p.data[0].name == "τ1" and p.data[0].showlegend
    assert not p.data[1].showlegend and p.data[1].yaxis == "y2"
    assert p.layout.yaxis.title.text == "τ1 (N m)" and p.layout.xaxis2.title.text == "time t (s)"
    assert p.layout.yaxis2.type == "log"
    (band,) = p.layout.shapes
    assert (band.y0, band.y1) == pytest.approx((-0.1, 0.1))
    # the upper axes sit above the lower ones, as in the figure
    assert p.layout.yaxis.domain[0] > p.layout.yaxis2.domain[1]


def test_short_repr_of_each_kind():
    from armlab.control import make_controller
    from armlab.html.notebook import short_repr
    from armlab.scenarios import load_scenario

    c = make_controller("smc")
    assert repr(c).startswith("SlidingModeController(K=(") and "nominal" not in repr(c)
    sc = load_scenario("thesis_fast")
    assert repr(sc) == (
        "Scenario(name='thesis_fast', controller='smc', t_final=20 s, control_rate=10000 Hz)"
    )
    assert c == make_controller("smc") and sc == load_scenario("thesis_fast")  # == kept
    with pytest.raises(ValueError, match="kind"):
        short_repr(c, "nope")


@pytest.mark.parametrize(("switch", "bands"), [("sign", 0), ("sat", 2)])
def test_boundary_layer_drawn_only_where_the_switch_has_one(switch, bands):
    import armlab
    from armlab.html.simulate import simulate_figures

    sc = armlab.load_scenario("thesis_slow_sat").with_overrides(
        {"sim.t_final": 0.2, "sim.transient": 0.1, "controller.switch": switch}
    )
    fig = simulate_figures(sc.simulate())["sliding"]
    names = [t.name for t in fig.data]
    assert sum("boundary layer" in n for n in names) == bands, names
    assert ("boundary layer" in fig.layout.title.text) == (bands > 0)


def test_simulate_page_says_the_series_are_thinned():
    import armlab
    from armlab.html.simulate import simulate_page

    sc = armlab.load_scenario("thesis_slow_sat").with_overrides(
        {"sim.t_final": 0.2, "sim.transient": 0.1}
    )
    assert "one control sample in" not in simulate_page(sc.simulate())
    page = simulate_page(sc.simulate(record_every=4), data_file="timeseries.csv")
    assert "hold one control sample in 4 of the run" in page


def test_scenario_summary_gives_the_gains_units():
    import armlab
    from armlab.control import controller_class
    from armlab.html.notebook import scenario_html

    html = scenario_html(armlab.load_scenario("thesis_dist2"))
    for name in ("K", "lam", "phi"):
        assert f"{controller_class('smc').params[name].unit}," in html.split(f"{name} = ")[1]
