"""The overlay figure of ``armlab compare`` (``armlab.plots.compare``)."""

from __future__ import annotations

import numpy as np
import pytest

from armlab.plots.compare import overlay_figure, plot_overlay
from armlab.scenarios import load_scenario

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def results():
    sc = load_scenario("thesis_dist1").with_overrides(
        {"sim.t_final": 2.0, "sim.transient": 1.0, "sim.control_rate": 5000.0}
    )
    soft = sc.with_overrides({"controller.K": [12.0, 10.0]})
    return {"K 24/19": sc.simulate(), "K 12/10": soft.simulate()}


def test_overlay_draws_every_result_on_four_axes(results):
    import matplotlib

    backend = matplotlib.get_backend()
    fig = overlay_figure(results, "thesis_dist1", max_points=100)
    assert matplotlib.get_backend() == backend  # library code leaves the backend alone
    axes = fig.axes
    assert len(axes) == 4
    for ax in axes:
        assert [ln.get_label() for ln in ax.get_lines()] == list(results)
        assert all(len(ln.get_xdata()) <= 2 * 100 + 1 for ln in ax.get_lines())
    top, bottom = axes[:2], axes[2:]
    assert all(ax.get_yscale() == "log" for ax in top)
    pooled = np.concatenate([r.tau[r.t >= 0.5] for r in results.values()])
    for j, ax in enumerate(bottom):
        lo, hi = ax.get_ylim()
        p_lo, p_hi = np.percentile(pooled[:, j], [0.5, 99.5])
        assert lo < p_lo and hi > p_hi  # the clipped range is inside the axis


def test_plot_overlay_writes_a_png(tmp_path, results):
    path = plot_overlay(results, "thesis_dist1", tmp_path / "o.png")
    assert path == tmp_path / "o.png"
    assert path.read_bytes()[:8] == PNG
