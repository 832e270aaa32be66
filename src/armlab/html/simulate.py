"""The page of ``armlab simulate``: one run, interactive (``simulate.html``).

Figures, each a Plotly graph with units on its axes:

* ``angles`` -- joint angles against the reference (deg), one panel per joint;
* ``error`` -- the tracking errors ``e = q_ref - q`` (deg);
* ``torque`` -- the applied torque and its switching / robust part (N m);
* ``sliding`` -- the sliding variables with the boundary layer ``|s| <= phi`` drawn (rad/s;
  no layer for the ideal ``sign`` switch);
* ``disturbance`` -- the applied disturbance and the controller's estimate (N m);
* ``phase`` -- the phase portrait ``s`` against ``sdot`` (rad/s, rad/s^2);
* ``arm`` -- the arm drawn from the plant's link lengths (m), animated with a time
  slider (Plotly frames), over the reference and actual tip paths.

Time plots go through a min/max envelope when the run has more samples than
:data:`armlab.html.common.MAX_POINTS`; the page says so and links the full time series.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from armlab.html.common import (
    MAX_POINTS,
    decimate,
    envelope,
    envelope_note,
    esc,
    figure_div,
    new_figure,
    page,
    table,
    write_page,
)

if TYPE_CHECKING:  # pragma: no cover
    import plotly.graph_objects as go

    from armlab.sim.result import SimulationResult

__all__ = ["FIGURES", "ARM_FRAMES", "simulate_figures", "simulate_page", "write_simulate_page"]

#: Frames of the arm animation at most (the slider's steps).
ARM_FRAMES = 120

#: The figures of the page, by div id: what they draw.
FIGURES = {
    "angles": "joint angles and reference",
    "error": "tracking error",
    "torque": "torque and its switching part",
    "sliding": "sliding variable and boundary layer",
    "disturbance": "disturbance and estimate",
    "phase": "phase portrait s vs sdot",
    "arm": "the arm, animated",
}

_JOINT_COLOURS = ("#1f77b4", "#d62728")


def _two_panels(title: str, ylabels: tuple[str, str], height: int = 520):
    from plotly.subplots import make_subplots

    fig = make_subplots(
        rows=2,
        cols=1,
        shared_xaxes=True,
        vertical_spacing=0.08,
        subplot_titles=("joint 1", "joint 2"),
    )
    fig.update_layout(
        title={"text": title},
        template="plotly_white",
        height=height,
        margin={"l": 70, "r": 30, "t": 70, "b": 55},
        hovermode="x unified",
        legend={"orientation": "h", "y": -0.14},
    )
    fig.update_yaxes(title_text=ylabels[0], row=1, col=1)
    fig.update_yaxes(title_text=ylabels[1], row=2, col=1)
    fig.update_xaxes(title_text="time t (s)", row=2, col=1)
    return fig


def _line(fig, t, y, name: str, row: int, **kw: Any) -> None:
    import plotly.graph_objects as go

    tt, yy = envelope(t, y)
    fig.add_trace(go.Scatter(x=tt, y=yy, name=name, mode="lines", **kw), row=row, col=1)


def _has(a: np.ndarray) -> bool:
    return bool(a.size) and not bool(np.all(np.isnan(a)))


def simulate_figures(result: SimulationResult) -> dict[str, Any]:
    """The page's Plotly figures by div id (those the run has data for)."""
    import plotly.graph_objects as go

    t = result.t
    figs: dict[str, Any] = {}
    deg = np.degrees
    f = _two_panels("Joint angles against the reference", ("q1 (deg)", "q2 (deg)"))
    for j in range(2):
        c = _JOINT_COLOURS[j]
        _line(
            f,
            t,
            deg(result.q_ref[:, j]),
            f"q{j + 1} reference",
            j + 1,
            line={"dash": "dash", "color": "black", "width": 1},
        )
        _line(f, t, deg(result.q[:, j]), f"q{j + 1}", j + 1, line={"color": c})
    figs["angles"] = f

    f = _two_panels("Tracking error e = q_ref - q", ("e1 (deg)", "e2 (deg)"), height=440)
    for j in range(2):
        _line(f, t, deg(result.error[:, j]), f"e{j + 1}", j + 1, line={"color": _JOINT_COLOURS[j]})
    figs["error"] = f

    f = _two_panels("Torque and its switching part", ("tau1 (N m)", "tau2 (N m)"))
    for j in range(2):
        _line(
            f,
            t,
            result.tau[:, j],
            f"tau{j + 1} applied",
            j + 1,
            line={"color": _JOINT_COLOURS[j], "width": 1},
        )
        _line(
            f,
            t,
            result.tau_switching[:, j],
            f"tau_sw{j + 1} switching part",
            j + 1,
            line={"color": "#ff7f0e", "width": 1},
        )
    figs["torque"] = f

    phi = np.asarray(result.info.get("boundary", [np.nan, np.nan]), dtype=float)
    if result.info.get("controller", {}).get("switch") == "sign":
        phi = np.full(2, np.nan)  # the ideal switch has no boundary layer (phi: a metric's)
    if _has(result.s):
        layer = " and the boundary layer" if np.isfinite(phi).any() else ""
        f = _two_panels(f"Sliding variable s{layer}", ("s1 (rad/s)", "s2 (rad/s)"))
        t0, t1 = (float(t[0]), float(t[-1])) if t.size else (0.0, 1.0)
        for j in range(2):
            if np.isfinite(phi[j]):
                f.add_trace(
                    go.Scatter(
                        x=[t0, t1, t1, t0, t0],
                        y=[-phi[j], -phi[j], phi[j], phi[j], -phi[j]],
                        fill="toself",
                        mode="lines",
                        line={"width": 0},
                        hoverinfo="skip",
                        fillcolor="rgba(120,120,120,0.18)",
                        name=f"boundary layer |s{j + 1}| <= phi = {phi[j]:g} rad/s",
                    ),
                    row=j + 1,
                    col=1,
                )
            _line(
                f,
                t,
                result.s[:, j],
                f"s{j + 1}",
                j + 1,
                line={"color": _JOINT_COLOURS[j], "width": 1},
            )
        figs["sliding"] = f

    if _has(result.disturbance) or _has(result.estimate):
        f = _two_panels(
            "Disturbance and the controller's estimate", ("d1 (N m)", "d2 (N m)"), height=460
        )
        for j in range(2):
            _line(
                f, t, result.disturbance[:, j], f"d{j + 1} applied", j + 1, line={"color": "gray"}
            )
            if _has(result.estimate[:, j]):
                _line(
                    f,
                    t,
                    result.estimate[:, j],
                    f"dhat{j + 1} estimate",
                    j + 1,
                    line={"color": _JOINT_COLOURS[j], "dash": "dot"},
                )
        figs["disturbance"] = f

    if _has(result.s) and t.size > 2:
        f = new_figure("Phase portrait of the sliding variable", height=460)
        d = decimate(t.size)
        for j in range(2):
            s = result.s[:, j]
            sdot = np.gradient(s, t)
            f.add_trace(
                go.Scatter(
                    x=d(s),
                    y=d(sdot),
                    mode="lines",
                    name=f"joint {j + 1}",
                    line={"color": _JOINT_COLOURS[j], "width": 1},
                )
            )
        f.update_xaxes(title_text="s (rad/s)")
        f.update_yaxes(title_text="sdot (rad/s^2)")
        figs["phase"] = f

    figs["arm"] = arm_figure(result)
    return figs


#: Milliseconds per frame of the arm's animation.
ARM_FRAME_MS = 40

#: Play / pause of the arm, outside the figure: plotly's own buttons leave the promise of
#: an interrupted animation unhandled (an "Uncaught (in promise)" page error on pause).
ARM_BUTTONS = (
    '<p class="controls"><button type="button" id="arm-play">play</button> '
    '<button type="button" id="arm-pause">pause</button></p>'
)
ARM_JS = """
(function () {
  function go(frames, opts) {  // an interrupted animation rejects its promise: expected
    Plotly.animate('arm', frames, opts).catch(function () {});
  }
  document.getElementById('arm-play').addEventListener('click', function () {
    go(null, {frame: {duration: %(frame_ms)d, redraw: false}, transition: {duration: 0},
              mode: 'immediate', fromcurrent: true});
  });
  document.getElementById('arm-pause').addEventListener('click', function () {
    go([null], {frame: {duration: 0, redraw: false}, mode: 'immediate'});
  });
})();
"""


def arm_figure(result: SimulationResult, frames: int = ARM_FRAMES) -> go.Figure:
    """The arm at ``frames`` instants with a time slider (the page adds play / pause).

    Trace 0 is the arm (base, elbow, tip) whose coordinates each frame replaces; traces 1
    and 2 are the reference and actual tip paths.  Link lengths from ``info["plant"]``.
    """
    import plotly.graph_objects as go

    plant = result.info.get("plant", {})
    l1, l2 = float(plant.get("l1", 1.0)), float(plant.get("l2", 1.0))

    def chain(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x1, y1 = l1 * np.cos(q[..., 0]), l1 * np.sin(q[..., 0])
        x2 = x1 + l2 * np.cos(q[..., 0] + q[..., 1])
        y2 = y1 + l2 * np.sin(q[..., 0] + q[..., 1])
        return np.stack([np.zeros_like(x1), x1, x2], -1), np.stack([np.zeros_like(y1), y1, y2], -1)

    t = result.t
    n = t.size
    q = result.q if n else np.zeros((1, 2))
    q_ref = result.q_ref if n else np.zeros((1, 2))
    idx = np.unique(np.linspace(0, max(n - 1, 0), min(frames, max(n, 1))).round().astype(int))
    ax, ay = chain(q[idx])
    path = decimate(len(q), 2000)
    rx, ry = chain(q_ref[path.index])
    px, py = chain(q[path.index])
    fig = new_figure("The arm (link lengths of the plant), with the time slider", height=560)
    fig.add_trace(
        go.Scatter(
            x=ax[0].tolist(),  # plain lists: the page (and its tests) read them back
            y=ay[0].tolist(),
            mode="lines+markers",
            name="arm",
            line={"width": 6, "color": "#333"},
            marker={"size": 10, "color": ["black", "#1f77b4", "#d62728"]},
        )
    )
    fig.add_trace(
        go.Scatter(
            x=rx[:, 2],
            y=ry[:, 2],
            mode="lines",
            name="reference tip path",
            line={"dash": "dash", "color": "gray"},
        )
    )
    fig.add_trace(
        go.Scatter(
            x=px[:, 2],
            y=py[:, 2],
            mode="lines",
            name="tip path",
            line={"color": "#d62728", "width": 1},
        )
    )
    frames_ = (
        [
            go.Frame(
                name=f"{t[i]:.3f}",
                data=[go.Scatter(x=ax[k].tolist(), y=ay[k].tolist())],
                traces=[0],
            )
            for k, i in enumerate(idx)
        ]
        if n
        else []
    )
    fig.frames = frames_
    reach = 1.08 * (l1 + l2)
    fig.update_xaxes(title_text="x (m)", range=[-reach, reach], zeroline=True)
    fig.update_yaxes(title_text="y (m)", range=[-reach, reach], scaleanchor="x", scaleratio=1)
    # a slider step jumps to its frame (no transition)
    jump = {"frame": {"duration": 0, "redraw": False}, "transition": {"duration": 0},
            "mode": "immediate"}  # fmt: skip
    fig.update_layout(
        sliders=[
            {
                "active": 0,
                "x": 0.0,
                "len": 1.0,
                "y": -0.08,
                "yanchor": "top",
                "currentvalue": {"prefix": "t = ", "suffix": " s"},
                "steps": [
                    {
                        "label": fr.name,
                        "method": "animate",
                        "args": [[fr.name], jump],
                    }
                    for fr in frames_
                ],
            }
        ],
        legend={"orientation": "v", "y": 1.0, "x": 1.02},
    )
    return fig


def _thinning_note(info: dict[str, Any], data_file: str) -> str:
    """The sentence saying that the recorded series (and ``data_file``) hold every k-th
    control sample of the run, when they do (``record_every`` > 1); else ``""``."""
    k = int(info.get("record_every", 1) or 1)
    if k <= 1:
        return ""
    return (
        f"The recorded series (drawn here, and in {data_file}) hold one control sample in "
        f"{k} of the run (--every / sim.record_every; --every 1 records all of them); the "
        "metrics use every sample. "
    )


def _metric_rows(result: SimulationResult) -> list[dict[str, Any]]:
    from armlab.metrics import METRIC_UNITS

    rows = []
    for k, v in result.metrics.items():
        v = np.asarray(v, dtype=float)
        rows.append(
            {
                "metric": k,
                "joint 1": float(v[0]),
                "joint 2": float(v[1]),
                "unit": METRIC_UNITS.get(k, ""),
            }
        )
    return rows


def params_list(params: dict[str, Any]) -> str:
    """A ``<dl>`` of parameter names and values."""
    items = []
    for k, v in params.items():
        if isinstance(v, list | tuple):
            v = ", ".join(f"{x:.4g}" if isinstance(x, float) else str(x) for x in v)
        elif isinstance(v, float):
            v = f"{v:.4g}"
        items.append(f"<dt>{esc(k)}</dt><dd>{esc(v)}</dd>")
    return '<dl class="params">' + "".join(items) + "</dl>"


def simulate_page(
    result: SimulationResult, *, data_file: str = "timeseries.csv", files: tuple[str, ...] = ()
) -> str:
    """The HTML text of the page of ``result``; ``data_file`` is the full time series
    beside it, ``files`` the other files it links."""
    info = result.info
    name = info.get("scenario") or "run"
    status = "pass" if result.success else "fail"
    ctrl = dict(info.get("controller", {}))
    kind = ctrl.pop("type", "?")
    figs = simulate_figures(result)
    links = " &middot; ".join(f'<a href="{esc(f)}">{esc(f)}</a>' for f in (data_file, *files))
    settings = {
        k: info[k]
        for k in ("t_final", "dt", "control_rate", "transient", "seed", "record_every")
        if k in info
    }
    units = {"t_final": "s", "dt": "s", "control_rate": "Hz", "transient": "s"}
    settings = {f"{k} ({units[k]})" if k in units else k: v for k, v in settings.items()}
    body = [
        f"<h1>armlab simulate: {esc(name)}</h1>",
        f'<p>Status: <span class="{status}">{esc(result.status)}</span> '
        f"&mdash; {esc(result.message)}</p>",
        f"<p>Controller <code>{esc(kind)}</code>; files: {links}</p>",
        f'<p class="note">{_thinning_note(info, data_file)}'
        f"{envelope_note(result.t.size, MAX_POINTS, data_file)} The phase "
        "portrait draws every k-th sample of the same series; the arm has "
        f"{min(ARM_FRAMES, result.t.size)} frames.</p>",
        "<h2>Metrics</h2>",
        '<p class="note">From every control sample (metrics.json): accumulated in the loop, '
        "the chattering metrics (s_chatter_pp ... chatter_power) computed after the run."
        "</p>",
        table(
            _metric_rows(result),
            ["metric", "joint 1", "joint 2", "unit"],
            sortable=True,
            table_id="metrics",
        ),
    ]
    params = [
        '<h2 id="parameters">Parameters</h2>',
        "<h3>controller</h3>",
        params_list(ctrl),
        "<h3>run</h3>",
        params_list(settings),
        "<h3>plant (m, kg, kg m^2)</h3>",
        params_list(info.get("plant", {})),
    ]
    toc = (
        " &middot; ".join(f'<a href="#h-{d}">{esc(FIGURES[d])}</a>' for d in figs)
        + ' &middot; <a href="#parameters">parameters</a>'
    )
    body.insert(4, f'<nav class="toc">{toc}</nav>')
    for div, fig in figs.items():
        body += [f'<h2 id="h-{div}">{esc(FIGURES[div])}</h2>', figure_div(fig, div)]
        if div == "arm":
            body.append(ARM_BUTTONS)
    missing = [FIGURES[k] for k in FIGURES if k not in figs]
    if missing:
        body.append(
            f'<p class="note">Not drawn (no data in this run): {esc(", ".join(missing))}.</p>'
        )
    scripts = [ARM_JS % {"frame_ms": ARM_FRAME_MS}] if "arm" in figs else []
    return page(f"armlab simulate {name}", "\n".join(body + params), scripts=scripts)


def write_simulate_page(
    result: SimulationResult,
    out: Path,
    *,
    data_file: str = "timeseries.csv",
    files: tuple[str, ...] = (),
    name: str = "simulate.html",
) -> Path:
    """Write :func:`simulate_page` of ``result`` to ``out / name``; returns the path."""
    return write_page(Path(out) / name, simulate_page(result, data_file=data_file, files=files))
