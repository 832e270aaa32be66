"""The page of ``armlab compare``: every controller on every scenario (``comparison.html``).

* a ranking table of every (scenario, controller) row of ``comparison.csv``, sortable by
  any column (a click on its header), and the mean rank per controller;
* the trade-off view: RMS error after the transient against the torque variation after
  it (chattering), one point per controller (mean over the scenarios), with the
  controllers no other beats in both (the Pareto front of the comparison) joined; with a
  tune study's ``pareto.csv`` (``pareto=``), its front too;
* per scenario, overlays of every controller: ``|e|`` on a log scale and the torque, one
  panel per joint.

The overlays draw the thinned copies :func:`armlab.compare.run_comparison` keeps
(:data:`armlab.compare.OVERLAY_POINTS` samples per run); the page says so and links the
CSV with every metric.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from armlab.html.common import esc, figure_div, new_figure, page, table, write_page

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

__all__ = ["Overlays", "compare_figures", "compare_page", "front_mask", "write_compare_page"]

#: Samples per run that :class:`Overlays` keeps for the page.
PAGE_POINTS = 1500

_PALETTE = (
    "#1f77b4",
    "#ff7f0e",
    "#2ca02c",
    "#d62728",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#7f7f7f",
    "#bcbd22",
    "#17becf",
)


class _Trace:
    """What an overlay draws of one run: ``t`` (s), ``error`` (rad), ``tau`` (N m)."""

    __slots__ = ("error", "t", "tau")

    def __init__(self, res: Any, points: int) -> None:
        step = max(1, -(-res.t.size // points))
        self.t = np.asarray(res.t[::step], dtype=np.float32)
        self.error = np.asarray(res.error[::step], dtype=np.float32)
        self.tau = np.asarray(res.tau[::step], dtype=np.float32)


class Overlays:
    """The ``on_results`` of :func:`armlab.compare.run_comparison`: keeps, per scenario,
    what the page's overlays draw of each controller's run (every k-th of at most
    ``points`` samples, float32), so memory stays small however many runs there are."""

    def __init__(self, points: int = PAGE_POINTS) -> None:
        if points < 2:
            raise ValueError(f"`points` must be >= 2, got {points!r}")
        self.points = int(points)
        self.results: dict[str, dict[str, _Trace]] = {}

    def __call__(self, scenario: str, results: Mapping[str, Any]) -> None:
        self.results[scenario] = {n: _Trace(r, self.points) for n, r in results.items()}


def front_mask(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(n,) bool: the points (both minimised) that no other point dominates
    (:func:`armlab.tune.report.pareto_mask` of the pairs)."""
    from armlab.tune.report import pareto_mask

    return pareto_mask(np.column_stack([np.asarray(x, float), np.asarray(y, float)]))


def _mean_pair(df, key: str) -> np.ndarray:
    return df[[f"{key}_1", f"{key}_2"]].to_numpy(dtype=float).mean(axis=1)


def _overlay(sc: str, results: Mapping[str, Any], what: str):
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    fig = make_subplots(
        rows=2,
        cols=1,
        shared_xaxes=True,
        vertical_spacing=0.08,
        subplot_titles=("joint 1", "joint 2"),
    )
    unit = "rad" if what == "error" else "N m"
    label = "|e{j}| (rad)" if what == "error" else "tau{j} (N m)"
    for k, (name, res) in enumerate(results.items()):
        c = _PALETTE[k % len(_PALETTE)]
        for j in range(2):
            y = np.abs(res.error[:, j]) if what == "error" else res.tau[:, j]
            if what == "error":
                y = np.maximum(y, 1e-12)  # log axis
            fig.add_trace(
                go.Scatter(
                    x=res.t,
                    y=y,
                    mode="lines",
                    name=name,
                    legendgroup=name,
                    showlegend=j == 0,
                    line={"color": c, "width": 1},
                ),
                row=j + 1,
                col=1,
            )
    for j in range(2):
        fig.update_yaxes(
            title_text=label.format(j=j + 1),
            row=j + 1,
            col=1,
            type="log" if what == "error" else "linear",
        )
    fig.update_xaxes(title_text="time t (s)", row=2, col=1)
    title = "absolute error" if what == "error" else "torque"
    fig.update_layout(
        title={"text": f"{sc}: {title} ({unit}) of every controller"},
        template="plotly_white",
        height=520,
        hovermode="x unified",
        legend={"orientation": "h", "y": -0.14},
    )
    return fig


def _tradeoff(df):
    import plotly.graph_objects as go

    fin = df[df["status"] == "finished"]
    per_run = fin.assign(
        _e=_mean_pair(fin, "rms_error_after"), _tv=_mean_pair(fin, "torque_variation_after")
    )
    g = per_run.groupby("controller", sort=False)[["_e", "_tv"]].mean()
    names = list(g.index)
    xv, yv = g["_e"].to_numpy(float), g["_tv"].to_numpy(float)
    front = front_mask(xv, yv) if len(names) else np.zeros(0, bool)
    fig = new_figure(
        "Trade-off: tracking against chattering (mean over the scenarios run)", height=480
    )
    fig.add_trace(
        go.Scatter(
            x=xv,
            y=yv,
            mode="markers+text",
            text=names,
            name="controllers",
            textposition="top center",
            marker={"size": 10, "color": "#1f77b4"},
            hovertemplate="%{text}<br>RMS e after %{x:.4g} rad<br>"
            "TV after %{y:.4g} N m/s<extra></extra>",
        )
    )
    o = np.argsort(xv[front])
    fig.add_trace(
        go.Scatter(
            x=xv[front][o],
            y=yv[front][o],
            mode="lines+markers",
            name="Pareto front (no other controller better in both)",
            line={"color": "#d62728", "dash": "dot"},
            marker={"size": 14, "symbol": "circle-open", "color": "#d62728"},
        )
    )
    fig.update_xaxes(
        title_text="RMS error after the transient, mean of the joints (rad)", type="log"
    )
    fig.update_yaxes(
        title_text="torque variation after the transient, mean of the joints (N m/s)", type="log"
    )
    return fig, dict(zip(names, front, strict=True))


def _tuned_front(pareto_csv: Path):
    import pandas as pd
    import plotly.graph_objects as go

    p = pd.read_csv(pareto_csv)
    cols = [c for c in p.columns if c.startswith("objective_")]
    if len(cols) < 2:
        return None
    fig = new_figure(f"Pareto front of the tune study ({esc(pareto_csv.name)})", height=460)
    params = [c for c in p.columns if c not in cols and c != "number"]
    text = [
        ", ".join(
            f"{k} = {r[k]:.4g}" if isinstance(r[k], float) else f"{k} = {r[k]}" for k in params
        )
        for _, r in p.iterrows()
    ]
    fig.add_trace(
        go.Scatter(
            x=p[cols[0]],
            y=p[cols[1]],
            mode="lines+markers",
            text=text,
            name="tuned front",
            hovertemplate="trial %{customdata}<br>%{text}<extra></extra>",
            customdata=p["number"],
        )
    )
    fig.update_xaxes(title_text=f"{cols[0]} (study units)")
    fig.update_yaxes(title_text=f"{cols[1]} (study units)")
    return fig


def compare_figures(df: pd.DataFrame, results: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    """The page's figures by div id: ``tradeoff``, then ``error-N`` / ``torque-N`` per
    scenario ``N`` (its position in ``results``)."""
    figs: dict[str, Any] = {"tradeoff": _tradeoff(df)[0]}
    for k, (sc, res) in enumerate(results.items()):
        if res:
            figs[f"error-{k}"] = _overlay(sc, res, "error")
            figs[f"torque-{k}"] = _overlay(sc, res, "torque")
    return figs


_RANK_COLS = {
    "scenario": "scenario",
    "controller": "controller",
    "rank": "rank",
    "status": "status",
    "rms_error_after": "RMS e after (rad)",
    "max_error_after": "max e after (rad)",
    "max_error": "max e (rad)",
    "peak_torque": "peak tau (N m)",
    "torque_variation_after": "TV after (N m/s)",
    "hf_share_after": "hf after (1)",
    "s_chatter_pp": "s p-p after (rad/s)",
    "chatter_frequency": "chatter f (Hz)",
}


def _ranking_rows(df) -> list[dict[str, Any]]:
    rows = []
    for _, r in df.sort_values(["scenario", "rank"]).iterrows():
        row = {k: r[k] for k in ("scenario", "controller", "rank", "status")}
        for k in list(_RANK_COLS)[4:]:
            for j in (1, 2):
                row[f"{k}_{j}"] = float(r[f"{k}_{j}"])
        rows.append(row)
    return rows


def compare_page(
    df: pd.DataFrame,
    results: Mapping[str, Mapping[str, Any]] | None = None,
    *,
    pareto: Path | None = None,
    overlay_points: int | None = None,
) -> str:
    """The HTML text of the comparison page of ``df`` (the table of ``comparison.csv``)
    and the thinned ``results[scenario][controller]`` (overlays; none drawn if empty)."""
    results = results or {}
    names = list(dict.fromkeys(df["controller"]))
    scens = list(dict.fromkeys(df["scenario"]))
    figs = compare_figures(df, results)
    _, on_front = _tradeoff(df)
    cols, heads = (
        ["scenario", "controller", "rank", "status"],
        ["scenario", "controller", "rank", "status"],
    )
    for k, h in list(_RANK_COLS.items())[4:]:
        for j in (1, 2):
            cols.append(f"{k}_{j}")
            heads.append(f"{h.replace(' (', f' j{j} (')}")
    mean = []
    for n in names:
        sub = df[df["controller"] == n]
        mean.append(
            {
                "controller": n,
                "mean rank": float(sub["rank"].mean()),
                "scenarios": len(sub),
                "not finished": int((sub["status"] != "finished").sum()),
                "on the front": bool(on_front.get(n, False)),
            }
        )
    pts = (
        f"every k-th sample, at most {overlay_points} per run"
        if overlay_points
        else "the thinned copies kept by the comparison"
    )
    body = [
        "<h1>armlab compare</h1>",
        f"<p>{len(names)} controllers &times; {len(scens)} scenarios, each controller on the "
        "defaults of one tuning rule (comparison.md states it). Files: "
        '<a href="comparison.csv">comparison.csv</a> (every metric of every run) &middot; '
        '<a href="comparison.md">comparison.md</a>.</p>',
        '<h2 id="ranking">Ranking</h2>',
        '<p class="note">Ranked per scenario by the mean over the joints of the RMS error '
        "after the transient (runs that did not finish last). Click a header to sort; click "
        "again to reverse.</p>",
        table(_ranking_rows(df), cols, headers=heads, sortable=True, table_id="ranking-table"),
        '<h2 id="mean-rank">Mean rank</h2>',
        table(
            sorted(mean, key=lambda r: r["mean rank"]),
            ["controller", "mean rank", "scenarios", "not finished", "on the front"],
            sortable=True,
            table_id="mean-rank-table",
        ),
        '<h2 id="pareto">Trade-off and Pareto view</h2>',
        figure_div(
            figs["tradeoff"],
            "tradeoff",
            "Mean over the finished runs of each controller; the dotted line joins the "
            "controllers that no other has both a smaller error and less chattering than.",
        ),
    ]
    if pareto is not None and Path(pareto).is_file():
        tf = _tuned_front(Path(pareto))
        if tf is not None:
            body.append(figure_div(tf, "tuned-front", "From the tune study's pareto.csv."))
    body += [
        '<h2 id="overlays">Overlays per scenario</h2>',
        f'<p class="note">Decimated for display: {esc(pts)} (the metrics use every '
        "sample; comparison.csv has them all). Click a legend entry to hide a "
        "controller, double-click to show it alone.</p>",
    ]
    for k, sc in enumerate(results):
        if f"error-{k}" not in figs:
            continue
        body += [
            f'<h3 id="scenario-{k}">{esc(sc)}</h3>',
            figure_div(figs[f"error-{k}"], f"error-{k}"),
            figure_div(figs[f"torque-{k}"], f"torque-{k}"),
        ]
    return page("armlab compare", "\n".join(body))


def write_compare_page(
    out: Path,
    results: Mapping[str, Mapping[str, Any]] | None = None,
    *,
    pareto: Path | None = None,
    overlay_points: int | None = None,
) -> Path:
    """Write ``out / comparison.html`` from ``out / comparison.csv`` and ``results``."""
    import pandas as pd

    out = Path(out)
    df = pd.read_csv(out / "comparison.csv")
    text = compare_page(df, results, pareto=pareto, overlay_points=overlay_points)
    return write_page(out / "comparison.html", text)
