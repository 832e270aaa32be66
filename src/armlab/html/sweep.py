"""The page of ``armlab sweep``: a finished sweep folder, interactive (``summary.html``).

Read from the folder (``runs.parquet``, ``summary.json``, the study in ``manifest.json``):

* the robustness map (div ``map``): the ranking metric over the two mapped inputs, a
  heatmap of ``summary.aggregate`` per cell when both are grid axes (else a scatter of
  the runs); hovering a cell lists its runs and the command that replays its worst run
  (a scenario file written to ``replay/``); a click copies that text under the map;
* the pass rate per value (or bin) of each varied input with its Wilson 95 % interval
  (divs ``rate-K``), as ``summary.json`` counts them;
* histograms of the key metrics of the finished runs (divs ``hist-K``), with the success
  bound drawn;
* the worst runs with their replay commands, and the status counts.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from armlab.html.common import esc, figure_div, json_script, new_figure, page, table, write_page

if TYPE_CHECKING:  # pragma: no cover
    from armlab.batch.sweep import Plan

__all__ = ["MAX_REPLAY_CELLS", "input_unit", "sweep_figures", "sweep_page", "write_sweep_page"]

#: Cells of the map whose worst run gets a replay file in ``replay/`` at most (beyond
#: that only the summary's worst runs have one).
MAX_REPLAY_CELLS = 400

#: Runs drawn as points of a scatter map at most (beyond: every k-th finished run, every
#: failed run and the worst runs; the map's title says so).
MAX_SCATTER = 20_000

#: Runs listed in a cell's hover text at most.
HOVER_RUNS = 6


def input_unit(plan: Plan, column: str) -> str:
    """The unit of a varied input ``column`` (from the scenario schema or the controller's
    declaration); ``"1"`` for seeds, ``"as in the study"`` when unknown."""
    from armlab.scenarios.schema import PlantSpec, SimSpec

    entry = next((e for _, e in plan.study.entries() if e.column == column), None)
    paths = (
        ([entry.path] if isinstance(entry.path, str) else list(entry.path)) if entry else [column]
    )
    path = paths[0]
    head, _, key = path.partition(".")
    if path == "seed":
        return "1"
    spec = {"plant": PlantSpec, "nominal": PlantSpec, "sim": SimSpec}.get(head)
    if spec is not None and key in spec.model_fields:
        m = re.search(r" in ([^,;(]+)", spec.model_fields[key].description or "")
        if m:
            return m.group(1).strip()
    if head == "controller":
        from armlab.control import controller_class

        try:
            p = controller_class(plan.scenario(0).controller.type).params.get(key.split("[")[0])
        except Exception:  # noqa: BLE001 - no declaration to read: say so
            p = None
        if p is not None and p.unit:
            return p.unit
    if head == "disturbance":
        return "N m"
    return "as in the study"


def _metric_unit(name: str) -> str:
    from armlab.metrics import METRIC_UNITS

    base = name[:-2] if name.endswith(("_1", "_2")) else name
    return METRIC_UNITS.get(base, "") or "1"


def _label(plan, column: str) -> str:
    return f"{column} ({input_unit(plan, column)})"


def _replay(plan, out: Path, index: int, worst: dict[int, str]) -> str:
    if index in worst:
        return worst[index]
    folder = out / "replay"
    folder.mkdir(exist_ok=True)
    path = folder / f"run_{index:05d}.toml"
    if not path.is_file():
        try:
            sc = plan.scenario(index)
        except Exception as e:  # noqa: BLE001 - an invalid run has no scenario to replay
            return f"(no scenario: {e})"
        sc = sc.model_copy(
            update={
                "name": f"{sc.name}_run_{index:05d}",
                "description": f"Run {index} of sweep {plan.study_path}",
            }
        )
        from armlab.files import atomic_text

        atomic_text(path, sc.to_toml())
    name = f"run_{index:05d}"  # paths from the sweep folder (a copied folder replays)
    return f"armlab simulate replay/{name}.toml --out replay/{name}"


def _map(plan, df, summary: dict[str, Any], out: Path):
    import plotly.graph_objects as go

    from armlab.batch.summary import _inputs, metric_values

    study = plan.study
    inputs = _inputs(plan)
    names = [c for c, _ in inputs]
    axes = [a for a in (study.summary.map or names[:2]) if a in df.columns] or names[:2]
    if not axes:
        return None
    rank = summary["rank_metric"]
    failed = df["status"].to_numpy().astype(str) != "finished"
    v = np.where(failed, np.nan, metric_values(df, rank))
    key = np.where(failed, np.inf, np.nan_to_num(v, nan=np.inf))
    worst = {int(w["index"]): w["replay"] for w in summary.get("worst", []) if "replay" in w}
    index = df["index"].to_numpy()
    agg = study.summary.aggregate
    unit = _metric_unit(rank)
    grid = dict(inputs)
    fig = new_figure(f"Robustness map: {rank} ({unit}), {agg} over the other inputs", height=560)
    if (
        len(axes) == 2
        and all(grid.get(a) for a in axes)
        and all(df[a].nunique() <= 60 for a in axes)
    ):
        xs, ys = np.unique(df[axes[0]].to_numpy(float)), np.unique(df[axes[1]].to_numpy(float))
        z = np.full((ys.size, xs.size), np.nan)
        text = np.full((ys.size, xs.size), "", dtype=object)
        detail = np.full((ys.size, xs.size), "", dtype=object)
        xi = np.searchsorted(xs, df[axes[0]].to_numpy(float))
        yi = np.searchsorted(ys, df[axes[1]].to_numpy(float))
        cell = yi * xs.size + xi  # the runs of each cell, by one sort
        order = np.argsort(cell, kind="stable")
        starts = np.searchsorted(cell[order], np.arange(xs.size * ys.size + 1))
        replay_ok = xs.size * ys.size <= MAX_REPLAY_CELLS
        for c in range(xs.size * ys.size):
            b, a = divmod(c, xs.size)
            m = order[starts[c] : starts[c + 1]]
            if m.size == 0:
                continue
            vals = v[m]
            fin = np.isfinite(vals)
            z[b, a] = float(getattr(np, f"nan{agg}")(vals)) if fin.any() else np.nan
            w = m[np.lexsort((index[m], -key[m]))[0]]
            n_bad = int(failed[m].sum())
            runs = [
                f"run {int(index[i])}: "
                + (f"{v[i]:.4g}" if np.isfinite(v[i]) else str(df["status"].iloc[i]))
                for i in m[:HOVER_RUNS]
            ]
            more = f" (+{m.size - HOVER_RUNS} more)" if m.size > HOVER_RUNS else ""
            cmd = (
                _replay(plan, out, int(index[w]), worst)
                if replay_ok or int(index[w]) in worst
                else f"(replay files for at most {MAX_REPLAY_CELLS} cells)"
            )
            lines = [
                f"{axes[0]} = {xs[a]:.4g}, {axes[1]} = {ys[b]:.4g}",
                f"{agg} {rank} = {z[b, a]:.4g} {unit}; {m.size} runs, {n_bad} not finished",
                "runs: " + "; ".join(runs) + more,
                f"worst: run {int(index[w])}",
                f"replay (from the sweep folder): {cmd}",
            ]
            text[b, a] = "<br>".join(esc(x) for x in lines)
            detail[b, a] = "\n".join(lines)
        fig.add_trace(
            go.Heatmap(
                x=[f"{u:.4g}" for u in xs],
                y=[f"{u:.4g}" for u in ys],
                z=z,
                text=text,
                customdata=detail,
                hovertemplate="%{text}<extra></extra>",
                colorscale="Viridis",
                colorbar={"title": {"text": f"{rank} ({unit})"}},
            )
        )
        fig.update_xaxes(title_text=_label(plan, axes[0]))
        fig.update_yaxes(title_text=_label(plan, axes[1]))
        return fig
    # a scatter draws each run: nothing is aggregated
    fig.update_layout(title={"text": f"Robustness map: {rank} ({unit}) of each run"})
    x = df[axes[0]].to_numpy(float)
    y = df[axes[1]].to_numpy(float) if len(axes) > 1 else np.nan_to_num(v, nan=np.nan)
    step = max(1, -(-int((~failed).sum()) // MAX_SCATTER))
    if step > 1:  # every step-th finished run, every failed run and the worst runs
        keep = failed | np.isin(index, list(worst))
        keep[np.flatnonzero(~failed)[::step]] = True
        x, y, v, index, failed = x[keep], y[keep], v[keep], index[keep], failed[keep]
        status = df["status"].to_numpy()[keep]
        fig.update_layout(
            title={
                "text": f"{fig.layout.title.text}; decimated for display: "
                f"one in {step} finished runs, all failed and worst runs "
                f"({keep.sum()} of {keep.size}; all in runs.parquet)"
            }
        )
    else:
        status = df["status"].to_numpy()
    lines = [
        f"run {int(i)}: {rank} = {val:.4g} {unit}, {s}"
        + (f"<br>replay (from the sweep folder): {esc(worst[int(i)])}" if int(i) in worst
           else "")
        for i, val, s in zip(index, v, status, strict=True)
    ]
    fig.add_trace(
        go.Scatter(
            x=x[~failed],
            y=y[~failed],
            mode="markers",
            name="finished",
            text=np.asarray(lines, dtype=object)[~failed],
            customdata=np.asarray(lines, dtype=object)[~failed],
            hovertemplate="%{text}<extra></extra>",
            marker={
                "color": v[~failed],
                "colorscale": "Viridis",
                "showscale": True,
                "colorbar": {"title": {"text": f"{rank} ({unit})"}},
            },
        )
    )
    fig.add_trace(
        go.Scatter(
            x=x[failed],
            y=y[failed],
            mode="markers",
            name="not finished",
            text=np.asarray(lines, dtype=object)[failed],
            customdata=np.asarray(lines, dtype=object)[failed],
            hovertemplate="%{text}<extra></extra>",
            marker={"symbol": "x", "color": "red", "size": 9},
        )
    )
    fig.update_xaxes(title_text=_label(plan, axes[0]))
    fig.update_yaxes(title_text=_label(plan, axes[1]) if len(axes) > 1 else f"{rank} ({unit})")
    return fig


def _rates(plan, df) -> list:
    import plotly.graph_objects as go

    from armlab.batch.summary import _groups_of, _inputs, wilson_interval

    n = len(df)
    ok = df["passed"].to_numpy()
    k = int(ok.sum())
    lo, hi = wilson_interval(k, n)
    figs = []
    for name, grid in _inputs(plan)[:4]:
        xs, masks = _groups_of(df, name, grid)
        rate, elo, ehi, counts = [], [], [], []
        for m in masks:
            nn, kk = int(m.sum()), int(ok[m].sum())
            a, b = wilson_interval(kk, nn)
            r = kk / nn if nn else np.nan
            rate.append(r)
            elo.append(r - a)
            ehi.append(b - r)
            counts.append(f"{kk} of {nn} passed, 95 % interval {a:.3f} - {b:.3f}")
        fig = new_figure(f"Pass rate against {name} (Wilson 95 % intervals)", height=400)
        fig.add_trace(
            go.Scatter(
                x=[min(xs), max(xs)],
                y=[lo, lo],
                mode="lines",
                showlegend=False,
                line={"width": 0},
                hoverinfo="skip",
            )
        )
        fig.add_trace(
            go.Scatter(
                x=[min(xs), max(xs)],
                y=[hi, hi],
                mode="lines",
                fill="tonexty",
                fillcolor="rgba(100,100,100,0.15)",
                line={"width": 0},
                name=f"all runs: {k}/{n}, interval",
                hoverinfo="skip",
            )
        )
        fig.add_trace(
            go.Scatter(
                x=xs,
                y=rate,
                mode="markers+lines",
                name="pass rate",
                text=counts,
                hovertemplate="%{x:.4g}: %{text}<extra></extra>",
                error_y={"type": "data", "symmetric": False, "array": ehi, "arrayminus": elo},
            )
        )
        fig.update_xaxes(title_text=_label(plan, name))
        fig.update_yaxes(title_text="pass rate (1)", range=[-0.03, 1.03])
        figs.append(fig)
    return figs


def _histograms(plan, df) -> list:
    import plotly.graph_objects as go

    from armlab.batch.summary import metric_values

    failed = df["status"].to_numpy().astype(str) != "finished"
    figs = []
    for m in plan.study.summary.histograms:
        vals = metric_values(df, m)[~failed]
        unit = _metric_unit(m)
        joint = "" if m.endswith(("_1", "_2")) else ", max over joints"
        fig = new_figure(f"{m}{joint}: {vals.size} finished runs", height=380)
        fig.add_trace(go.Histogram(x=vals, name=m, nbinsx=30))
        bound = plan.study.success.get(m)
        if bound is not None:
            fig.add_vline(
                x=bound,
                line={"color": "red", "dash": "dash"},
                annotation_text=f"bound {bound:g} {unit}",
            )
        fig.update_xaxes(title_text=f"{m} ({unit})")
        fig.update_yaxes(title_text="runs (count)")
        figs.append(fig)
    return figs


def sweep_figures(out: Path) -> dict[str, Any]:
    """The page's figures by div id, from the sweep folder ``out``."""
    import pyarrow.parquet as pq

    from armlab.batch.sweep import load_plan

    out = Path(out)
    plan = load_plan(out)
    df = pq.read_table(out / "runs.parquet").to_pandas()
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    figs: dict[str, Any] = {}
    m = _map(plan, df, summary, out)
    if m is not None:
        figs["map"] = m
    for k, f in enumerate(_rates(plan, df)):
        figs[f"rate-{k}"] = f
    for k, f in enumerate(_histograms(plan, df)):
        figs[f"hist-{k}"] = f
    return figs


_CLICK_JS = r"""
(function () {
  var gd = document.getElementById('map'), box = document.getElementById('map-details');
  if (!gd || !box || !gd.on) { return; }
  var link = document.getElementById('map-link');
  gd.on('plotly_click', function (ev) {
    var p = ev.points[0];
    var text = (p.customdata !== undefined ? p.customdata : p.text) || '';
    box.textContent = text;
    // the scenario file of the worst run, a link beside the command that replays it
    var m = /(?:replay|worst)\/run_\d+\.toml/.exec(text);
    link.textContent = '';
    if (m) {
      var a = document.createElement('a');
      a.href = m[0];
      a.textContent = m[0];
      link.append('worst run of the cell: ', a);
    }
  });
})();
"""


def sweep_page(out: Path) -> str:
    """The HTML text of the page of the sweep folder ``out``."""
    from armlab.batch.summary import headline

    out = Path(out)
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    figs = sweep_figures(out)
    p = summary["passed"]
    status = ", ".join(f"{k}: {v}" for k, v in summary["status"].items())
    worst = [
        {
            "run": w["index"],
            "status": w["status"],
            "passed": w["passed"],
            summary["rank_metric"]: w.get(summary["rank_metric"]),
            "replay": (f'<a href="{esc(w["scenario"])}">{esc(w["scenario"])}</a>: '
                       if w.get("scenario") else "") + f"<code>{esc(w.get('replay', ''))}</code>",
        }
        for w in summary.get("worst", [])
    ]
    stats = [{"metric": f"{k} ({_metric_unit(k)})", **v} for k, v in summary["metrics"].items()]
    body = [
        f"<h1>armlab sweep: {esc(summary['study'])}</h1>",
        f"<p>Study <code>{esc(summary['study_file'])}</code>, base scenario "
        f"<code>{esc(summary['base'])}</code>; {summary['n_runs']} runs ({esc(status)}).</p>",
        f"<p><b>{esc(headline(summary))}</b>; criterion: {esc(p['criterion'])}.</p>",
        '<p>Files: <a href="runs.parquet">runs.parquet</a> (every run: inputs, status, '
        'metrics) &middot; <a href="summary.json">summary.json</a> &middot; '
        '<a href="summary.md">summary.md</a>. Every run is counted in every figure; a '
        f"scatter map of more than {MAX_SCATTER} runs draws a subset and says so in its "
        "title.</p>",
    ]
    if "map" in figs:
        body += [
            '<h2 id="map-h">Robustness map</h2>',
            figure_div(
                figs["map"],
                "map",
                "Hover a cell for its runs and the command that "
                "replays its worst run; click to copy that text below.",
            ),
            '<pre id="map-details">(click a cell)</pre>',
            '<p id="map-link" class="note"></p>',
        ]
    rates = [k for k in figs if k.startswith("rate-")]
    if rates:
        body.append('<h2 id="rates">Pass rate per input</h2>')
        body += [figure_div(figs[k], k) for k in rates]
    hists = [k for k in figs if k.startswith("hist-")]
    if hists:
        body.append('<h2 id="histograms">Histograms of the finished runs</h2>')
        body += [figure_div(figs[k], k) for k in hists]
    body += [
        '<h2 id="metrics">Metrics of the finished runs</h2>',
        table(stats, ["metric", "n", "min", "median", "mean", "p95", "max"], sortable=True),
        f'<h2 id="worst">Worst runs (by {esc(summary["rank_metric"])}; failed first)</h2>',
        '<p class="note">The replay commands run from this folder.</p>' if worst else "",
        table(
            worst,
            ["run", "status", "passed", summary["rank_metric"], "replay"],
            sortable=True,
            raw=("replay",),
        )
        if worst
        else "<p>(none)</p>",
    ]
    return page(
        f"armlab sweep {summary['study']}",
        "\n".join(body),
        scripts=[_CLICK_JS, json_script("ARMLAB_SWEEP", {"n_runs": summary["n_runs"]})],
    )


def write_sweep_page(out: Path) -> Path:
    """Write ``out / summary.html`` for the sweep folder ``out``; returns the path."""
    return write_page(Path(out) / "summary.html", sweep_page(out))
