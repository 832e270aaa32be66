"""The page of ``armlab tune``: a finished tune folder, interactive (``report.html``).

Read from the folder that :func:`armlab.tune.report.write_report` wrote (``trials.csv``,
``best.json``, ``validation.csv``, ``pareto.csv``, ``importances.csv``) and the study file:

* ``convergence`` -- each complete trial's first objective and the best so far (feasible
  trials filled, infeasible hollow); the held-out value of the best as a line;
* ``pareto`` (several objectives) -- every complete trial in the first two objectives
  with the front joined; hovering a point gives its gains;
* ``importances`` -- PED-ANOVA importance of each searched parameter per objective;
* ``validation`` -- training against held-out value of each validated point, per objective.

Objective units: an objective is a weighted sum of metrics; when its terms share one
unit (weights taken as dimensionless) that unit is on the axis, else "weighted sum".
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from armlab.html.common import esc, figure_div, new_figure, page, table, write_page

__all__ = ["objective_unit", "tune_figures", "tune_page", "write_tune_page"]


def objective_unit(terms: dict[str, float]) -> str:
    """The unit of ``sum_k w_k metric_k`` when the metrics share one, else ``"weighted sum"``."""
    from armlab.metrics import METRIC_UNITS

    units = {METRIC_UNITS.get(m[:-2] if m.endswith(("_1", "_2")) else m, "?") for m in terms}
    return units.pop() if len(units) == 1 else "weighted sum of metrics"


def _read(out: Path, name: str):
    import pandas as pd

    path = out / name
    return pd.read_csv(path) if path.is_file() else None


def tune_figures(out: Path, labels: list[str], units: list[str]) -> dict[str, Any]:
    """The page's figures by div id, from the tune folder ``out``."""
    import plotly.graph_objects as go

    out = Path(out)
    trials = _read(out, "trials.csv")
    best = json.loads((out / "best.json").read_text(encoding="utf-8"))
    figs: dict[str, Any] = {}
    done = trials[trials["state"] == "complete"].copy()
    feas = done["feasible"].astype(str).str.lower() == "true"
    dims = [
        c
        for c in trials.columns
        if c not in ("number", "state", "feasible", "retry_of", "interrupted")
        and not c.startswith(("objective_", "constraint_"))
    ]

    def hover(d) -> list[str]:
        return [
            f"trial {int(r['number'])}<br>"
            + "<br>".join(
                f"{esc(k)} = {r[k]:.4g}" if isinstance(r[k], float) else f"{esc(k)} = {esc(r[k])}"
                for k in dims
            )
            for _, r in d.iterrows()
        ]

    y = done["objective_0"].astype(float).to_numpy()
    num = done["number"].to_numpy()
    f = new_figure(f"Convergence: {labels[0]}", height=440)
    f.add_trace(
        go.Scatter(
            x=num[feas],
            y=y[feas],
            mode="markers",
            name="feasible trial",
            text=hover(done[feas]),
            hovertemplate="%{text}<br>value %{y:.4g}<extra></extra>",
        )
    )
    f.add_trace(
        go.Scatter(
            x=num[~feas],
            y=y[~feas],
            mode="markers",
            name="infeasible trial",
            marker={"symbol": "circle-open", "color": "gray"},
            text=hover(done[~feas]),
            hovertemplate="%{text}<extra></extra>",
        )
    )
    run = np.minimum.accumulate(np.where(feas, y, np.inf)) if y.size else y
    ok = np.isfinite(run)
    f.add_trace(
        go.Scatter(
            x=num[ok],
            y=run[ok],
            mode="lines",
            name="best so far (feasible)",
            line={"shape": "hv", "color": "#d62728"},
        )
    )
    held = best.get("validation_values")
    if held and num.size:
        f.add_trace(
            go.Scatter(
                x=[num.min(), num.max()],
                y=[held[0], held[0]],
                mode="lines",
                name="best on the held-out ensemble",
                line={"dash": "dash", "color": "black"},
            )
        )
    f.update_xaxes(title_text="trial number (1)")
    f.update_yaxes(title_text=f"{labels[0]} ({units[0]})")
    figs["convergence"] = f

    if len(labels) > 1:
        pareto = _read(out, "pareto.csv")
        y1 = done["objective_1"].astype(float).to_numpy()
        f = new_figure(f"Pareto front: {labels[0]} against {labels[1]}", height=480)
        f.add_trace(
            go.Scatter(
                x=y,
                y=y1,
                mode="markers",
                name="complete trials",
                marker={"color": np.where(feas, "#1f77b4", "#bbbbbb")},
                text=hover(done),
                hovertemplate="%{text}<extra></extra>",
            )
        )
        if pareto is not None and len(pareto):
            p = pareto.sort_values("objective_0")
            f.add_trace(
                go.Scatter(
                    x=p["objective_0"],
                    y=p["objective_1"],
                    mode="lines+markers",
                    name="front (feasible, non-dominated)",
                    line={"color": "#d62728"},
                    marker={"size": 11},
                    text=hover(p),
                    hovertemplate="%{text}<extra></extra>",
                )
            )
        f.update_xaxes(title_text=f"{labels[0]} ({units[0]})")
        f.update_yaxes(title_text=f"{labels[1]} ({units[1]})")
        figs["pareto"] = f

    imp = _read(out, "importances.csv")
    if imp is not None and len(imp):
        f = new_figure("Parameter importances (PED-ANOVA)", height=380, barmode="group")
        for k, lab in enumerate(labels):
            if f"objective_{k}" in imp:
                f.add_trace(go.Bar(x=imp["parameter"], y=imp[f"objective_{k}"], name=lab))
        f.update_xaxes(title_text="searched parameter")
        f.update_yaxes(title_text="importance (1, sums to 1)")
        figs["importances"] = f

    val = _read(out, "validation.csv")
    if val is not None and len(val):
        # one panel per objective: the objectives have units of their own
        f = new_figure(
            "Validation: training against held-out ensemble",
            subplots={"rows": 1, "cols": len(labels), "subplot_titles": labels},
            height=420,
            barmode="group",
        )
        x = [f"trial {int(n)}" for n in val["number"]]
        for k, lab in enumerate(labels):
            f.add_trace(go.Bar(x=x, y=val[f"train_objective_{k}"], name=f"{lab}, training"),
                        row=1, col=k + 1)  # fmt: skip
            h = val[f"heldout_objective_{k}"]
            if h.notna().any() and (h.astype(str) != "").any():
                f.add_trace(go.Bar(x=x, y=h, name=f"{lab}, held-out"), row=1, col=k + 1)
            f.update_xaxes(title_text="validated point", row=1, col=k + 1)
            f.update_yaxes(title_text=f"{lab} ({units[k]})", row=1, col=k + 1)
        figs["validation"] = f
    return figs


def tune_page(out: Path, study: Path | None = None) -> str:
    """The HTML text of the page of the tune folder ``out`` (``study``: its study file,
    for the objectives' units)."""
    out = Path(out)
    best = json.loads((out / "best.json").read_text(encoding="utf-8"))
    labels = list(best.get("objectives") or ["objective 0"])
    units = ["as stated by the study"] * len(labels)
    name = "study"
    if study is not None:
        from armlab.tune.study import load_tune_study

        st, _ = load_tune_study(study)
        name = st.name or Path(study).stem
        units = [objective_unit(o.terms) for o in st.objective_list]
    body = [f"<h1>armlab tune: {esc(name)}</h1>"]
    if "number" not in best:
        body.append(f'<p class="fail">{esc(best.get("note", "no feasible trial"))}</p>')
        return page(f"armlab tune {name}", "\n".join(body))
    figs = tune_figures(out, labels, units)
    links = [
        f
        for f in (
            "best.toml",
            "best.json",
            "trials.csv",
            "validation.csv",
            "pareto.csv",
            "importances.csv",
            "report.md",
        )
        if (out / f).is_file()
    ]
    vals = [
        {
            "objective": lab,
            "unit": u,
            "training": best["values"][k],
            "replayed": best["replayed_values"][k],
            "held-out": (best.get("validation_values") or [float("nan")] * len(labels))[k],
        }
        for k, (lab, u) in enumerate(zip(labels, units, strict=True))
    ]
    params = [{"parameter": k, "value": v} for k, v in best["params"].items()]
    body += [
        f"<p>{best['trials']} trials complete, {best['feasible_trials']} feasible; best trial "
        f"{best['number']}. Files: "
        + " &middot; ".join(f'<a href="{esc(f)}">{esc(f)}</a>' for f in links)
        + ". Every "
        "trial is drawn (no decimation).</p>",
        '<h2 id="best">Best trial</h2>',
        table(vals, ["objective", "unit", "training", "replayed", "held-out"], sortable=True),
        table(params, ["parameter", "value"], sortable=True),
    ]
    titles = {
        "convergence": "Convergence",
        "pareto": "Pareto front",
        "importances": "Importances",
        "validation": "Validation",
    }
    for div, fig in figs.items():
        body += [f'<h2 id="h-{div}">{titles[div]}</h2>', figure_div(fig, div)]
    return page(f"armlab tune {name}", "\n".join(body))


def write_tune_page(out: Path, study: Path | None = None) -> Path:
    """Write ``out / report.html`` for the tune folder ``out``; returns the path."""
    return write_page(Path(out) / "report.html", tune_page(out, study))
