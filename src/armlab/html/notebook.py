"""How armlab's objects show themselves in a Jupyter notebook.

IPython displays an object through its ``_repr_html_`` / ``_repr_png_`` methods; the
classes of the core call the functions here (imported on first display):

* :func:`result_html` -- a :class:`~armlab.sim.SimulationResult`: status, key metrics
  with units, controller parameters and run settings, and its overview figure;
* :func:`batch_html` -- a :class:`~armlab.sim.engine.BatchResult`: runs per status,
  statistics of the metrics with units and histograms of the error after the transient;
* :func:`scenario_html`, :func:`controller_html` -- a scenario's or a controller's
  parameters with units;
* :class:`FolderView` (:func:`armlab.html.view`) -- the output folder of ``compare``,
  ``compare --tuned``, ``sweep``, ``tune``, ``reproduce`` or ``simulate``: its summary
  and its figures;
* :func:`inline` -- a matplotlib figure made without pyplot (as :meth:`SimulationResult.plot`
  makes them) gets a ``_repr_png_``, so that it shows inline in a fresh kernel whether
  or not ``matplotlib.pyplot`` was imported (IPython's inline backend displays only the
  figures pyplot manages, and registers its PNG printer only once pyplot is imported;
  where it has, its printer is used and the figure still shows once).

The ``short_repr`` functions give the one-line ``repr`` of these objects.
"""

from __future__ import annotations

import base64
import io
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from armlab.html.common import esc

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

    from armlab.control.base import Controller
    from armlab.scenarios.schema import Scenario
    from armlab.sim.engine import BatchResult
    from armlab.sim.result import SimulationResult

__all__ = [
    "FolderView",
    "batch_html",
    "controller_html",
    "inline",
    "png_of",
    "result_html",
    "scenario_html",
    "short_repr",
]

#: Metrics in the summary of a result, in this order.
KEY_METRICS = (
    "rms_error_after",
    "max_error_after",
    "peak_torque",
    "torque_variation",
    "hf_share",
    "reaching_time",
    "s_chatter_pp",
    "q_chatter_pp",
    "chatter_frequency",
)

_STYLE = (
    "<style>.armlab-nb table{border-collapse:collapse;font-size:12px}"
    ".armlab-nb td,.armlab-nb th{border:1px solid #ccc;padding:1px 6px;text-align:right}"
    ".armlab-nb td:first-child,.armlab-nb th:first-child{text-align:left}"
    ".armlab-nb .ok{color:#070;font-weight:bold}.armlab-nb .bad{color:#b00;font-weight:bold}"
    "</style>"
)


def png_of(fig: Figure, dpi: int = 80) -> bytes:
    """The PNG bytes of a matplotlib figure."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def inline(fig: Figure) -> Figure:
    """``fig`` with a ``_repr_png_`` method, so that IPython shows it inline without pyplot.

    Returns the same figure object (an instance attribute is added; nothing global).
    """
    fig._repr_png_ = lambda: png_of(fig, dpi=90)
    return fig


def _img(png: bytes, alt: str) -> str:
    data = base64.b64encode(png).decode("ascii")
    return f'<img alt="{esc(alt)}" src="data:image/png;base64,{data}" style="max-width:100%">'


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float | np.floating):
        return f"{float(v):.4g}"
    if isinstance(v, list | tuple | np.ndarray):
        return "(" + ", ".join(_fmt(x) for x in v) + ")"
    return str(v)


def _rows(rows: list[list[Any]], head: list[str]) -> str:
    out = ["<table><tr>" + "".join(f"<th>{esc(h)}</th>" for h in head) + "</tr>"]
    for r in rows:
        out.append("<tr>" + "".join(f"<td>{esc(_fmt(c))}</td>" for c in r) + "</tr>")
    return "".join(out) + "</table>"


def _box(title: str, *parts: str) -> str:
    return f'{_STYLE}<div class="armlab-nb"><b>{title}</b>' + "".join(parts) + "</div>"


def _status(ok: bool, text: str) -> str:
    return f'<span class="{"ok" if ok else "bad"}">{esc(text)}</span>'


def short_repr(obj: Any, kind: str) -> str:
    """One line naming what ``obj`` is; ``kind`` says which of armlab's objects it is
    (``"result"``, ``"batch"``, ``"scenario"`` or ``"controller"``; the classes pass it,
    so that a ``repr`` imports nothing)."""
    if kind == "result":
        span = f"t = {obj.t[0]:g}..{obj.t[-1]:g} s" if obj.t.size else "no sample"
        name = obj.info.get("scenario", "")
        ctrl = obj.info.get("controller", {}).get("type", "")
        return (
            f"SimulationResult(scenario={name!r}, controller={ctrl!r}, "
            f"status={obj.status!r}, {obj.t.size} samples, {span})"
        )
    if kind == "batch":
        n_ok = int(np.count_nonzero(obj.success))
        return f"BatchResult({obj.n} runs, {n_ok} finished, metrics: {', '.join(obj.metrics)})"
    if kind == "scenario":
        return (
            f"Scenario(name={obj.name!r}, controller={obj.controller.type!r}, "
            f"t_final={obj.sim.t_final:g} s, control_rate={obj.sim.control_rate:g} Hz)"
        )
    if kind == "controller":
        d = obj.to_dict()
        d.pop("type", None)
        params = ", ".join(f"{k}={_fmt(v)}" for k, v in d.items())
        return f"{type(obj).__name__}({params})"
    raise ValueError(f"`kind` must be result, batch, scenario or controller, got {kind!r}")


def result_html(res: SimulationResult, *, figure: bool = True) -> str:
    """The notebook summary of a :class:`~armlab.sim.SimulationResult`."""
    from armlab.metrics import METRIC_UNITS

    info = res.info
    ctrl = dict(info.get("controller", {}))
    kind = ctrl.pop("type", "?")
    rows = [
        [k, float(res.metrics[k][0]), float(res.metrics[k][1]), METRIC_UNITS.get(k, "")]
        for k in KEY_METRICS
        if k in res.metrics
    ]
    units = {"t_final": "s", "dt": "s", "control_rate": "Hz", "transient": "s"}
    settings = [
        [k, info[k], units.get(k, "")]
        for k in ("t_final", "dt", "control_rate", "transient", "seed")
        if k in info
    ]
    parts = [
        f"<p>{_status(res.success, res.status)}: {esc(res.message)}; controller "
        f"<code>{esc(kind)}</code>; {res.t.size} samples.</p>",
        _rows(rows, ["metric", "joint 1", "joint 2", "unit"]),
        "<p>controller parameters</p>",
        _rows([[k, v] for k, v in ctrl.items()], ["name", "value"]),
        "<p>run</p>",
        _rows(settings, ["setting", "value", "unit"]),
    ]
    if figure and res.t.size > 1:
        parts.append(_img(png_of(res.thinned(2000).plot(), dpi=60), "overview of the run"))
    return _box(f"SimulationResult: {esc(info.get('scenario', 'run'))}", *parts)


def batch_html(batch: BatchResult) -> str:
    """The notebook summary of a :class:`~armlab.sim.engine.BatchResult`."""
    from armlab.metrics import METRIC_UNITS

    texts = batch.status_text
    counts = {s: int(np.count_nonzero(texts == s)) for s in dict.fromkeys(texts)}
    ok = batch.success
    rows = []
    for k, v in batch.metrics.items():
        a = np.asarray(v, dtype=float)[ok]
        a = a[np.isfinite(a).all(axis=1)] if a.ndim == 2 else a
        if a.size == 0:
            continue
        rows.append(
            [
                k,
                float(np.median(a[:, 0])),
                float(np.max(a[:, 0])),
                float(np.median(a[:, 1])),
                float(np.max(a[:, 1])),
                METRIC_UNITS.get(k, ""),
            ]
        )
    timing = ", ".join(f"{k} {v:.3g} s" for k, v in batch.timings.items())
    parts = [
        f"<p>{batch.n} runs: "
        + ", ".join(f"{esc(k)} {v}" for k, v in counts.items())
        + (f"; timings: {esc(timing)}" if timing else "")
        + "</p>",
        _rows(
            rows,
            [
                "metric (finished runs)",
                "joint 1 median",
                "joint 1 max",
                "joint 2 median",
                "joint 2 max",
                "unit",
            ],
        ),
    ]
    key = "max_error_after"
    if key in batch.metrics and ok.any():
        from armlab.plots.sweep import new_figure, plot_histogram

        fig, ax = new_figure(1, 2, (8.0, 2.8))
        for j in range(2):
            plot_histogram(
                np.asarray(batch.metrics[key], float)[ok, j],
                xlabel=f"{key} joint {j + 1} (rad)",
                ax=ax[0, j],
            )
        parts.append(_img(png_of(fig, dpi=70), f"histograms of {key}"))
    return _box("BatchResult", *parts)


def controller_html(ctrl: Controller) -> str:
    """The notebook summary of a controller: its parameters with units and ranges."""
    rows = []
    for name, spec in type(ctrl).params.items():
        rows.append([name, getattr(ctrl, name), spec.unit or "1", spec.doc or ""])
    doc = (type(ctrl).__doc__ or "").strip().splitlines()
    parts = [
        f"<p>{esc(doc[0])}</p>" if doc else "",
        _rows(rows, ["parameter", "value", "unit", "meaning"]),
    ]
    return _box(f"controller <code>{esc(ctrl.name)}</code> ({esc(type(ctrl).__name__)})", *parts)


def _unit_of(controller: str, param: str) -> str:
    """`` unit`` of a controller's parameter as it follows its value (``""`` if none)."""
    from armlab.control import controller_class

    try:
        spec = controller_class(controller).params.get(param)
    except Exception:  # noqa: BLE001 - an unregistered type: its page names it anyway
        return ""
    unit = getattr(spec, "unit", "") or ""
    return f" {esc(unit)}" if unit and unit != "1" else ""


def scenario_html(sc: Scenario) -> str:
    """The notebook summary of a :class:`~armlab.scenarios.Scenario`."""
    plant = sc.plant.model_dump()
    sim = sc.sim.model_dump()
    units = {"t_final": "s", "dt": "s", "control_rate": "Hz", "transient": "s", "hf_cutoff": "Hz"}
    ref = ", ".join(f"{k} = {v}" for k, v in sc.reference.items())
    dist = ", ".join(f"{k} = {v}" for k, v in sc.disturbance.model_dump().items() if v)
    parts = [
        f"<p>{esc(sc.description)}</p>" if sc.description else "",
        f"<p>controller <code>{esc(sc.controller.type)}</code> "
        + ", ".join(f"{esc(k)} = {esc(_fmt(v))}{_unit_of(sc.controller.type, k)}"
                    for k, v in sc.controller.params.items())  # fmt: skip
        + f"; seed {sc.seed}</p>",
        f"<p>reference: {esc(ref)}</p>",
        f"<p>disturbance: {esc(dist or 'none')}</p>",
        _rows(
            [[k, v, units.get(k, "")] for k, v in sim.items() if v is not None],
            ["sim", "value", "unit"],
        ),
        _rows(
            [[k, v] for k, v in plant.items() if v is not None], ["plant (kg, m, kg m^2)", "value"]
        ),
    ]
    return _box(f"Scenario <code>{esc(sc.name)}</code>", *parts)


class FolderView:
    """The output folder of an armlab command, shown in a notebook: what it holds (its
    summary numbers) and its PNG figures, with a link to its HTML page.

    Parameters
    ----------
    folder : path
        A folder written by ``armlab simulate``, ``compare``, ``compare --tuned``,
        ``sweep``, ``tune`` or ``reproduce`` (or their Python functions).
    """

    #: What marks each kind of folder, in the order they are tried (``compare --tuned``
    #: before ``compare``: a folder may hold both comparisons, the tuned one is shown).
    MARKERS = (
        ("tuned", "tuned_comparison.csv"),
        ("compare", "comparison.csv"),
        ("sweep", "summary.json"),
        ("tune", "best.json"),
        ("reproduce", "metrics.csv"),
        ("simulate", "metrics.json"),
    )
    #: The interactive page of each kind.
    PAGES = {
        "tuned": "tuned_comparison.html",
        "compare": "comparison.html",
        "sweep": "summary.html",
        "tune": "report.html",
        "reproduce": "report.html",
        "simulate": "simulate.html",
    }

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        if not self.folder.is_dir():
            raise FileNotFoundError(f"{self.folder}: no such output folder")
        self.kind = self._kind()

    def _kind(self) -> str:
        f = self.folder
        for kind, marker in self.MARKERS:
            if (f / marker).is_file():
                return kind
        names = ", ".join(m for _, m in self.MARKERS)
        raise FileNotFoundError(f"{f}: not an armlab output folder (none of {names})")

    @property
    def page(self) -> Path | None:
        """The folder's interactive HTML page (None if the command wrote none)."""
        p = self.folder / self.PAGES[self.kind]
        return p if p.is_file() else None

    def __repr__(self) -> str:
        return f"FolderView({str(self.folder)!r}, kind={self.kind!r})"

    def studies(self) -> list[Path]:
        """``compare --tuned``: the study folder of each controller (``tuned/<name>/``),
        sorted by name; [] for the other kinds."""
        if self.kind != "tuned" or not (self.folder / "tuned").is_dir():
            return []
        return sorted(p for p in (self.folder / "tuned").iterdir() if p.is_dir())

    def _tuned_summary(self) -> str:
        import pandas as pd

        df = pd.read_csv(self.folder / "tuned_comparison.csv", keep_default_na=False,
                         na_values=[""])  # fmt: skip
        rows = []
        for _, r in df.iterrows():
            obj = r.get("heldout_objective")
            rows.append([r["rank"], r["controller"],
                         "yes" if str(r.get("heldout_feasible")) == "True" else "no",
                         "-" if pd.isna(obj) else float(obj), r.get("pareto", "")])  # fmt: skip
        links = []
        for st in self.studies():
            rep = next((st / n for n in ("report.html", "report.md") if (st / n).is_file()), None)
            name = esc(st.name)
            links.append(
                f'<a href="{esc(rep.as_posix())}" target="_blank">{name}</a>' if rep else name
            )
        head = ["rank", "controller", "held-out feasible", "held-out objective", "Pareto"]
        return _rows(rows, head) + (
            f"<p>studies (tuned/&lt;name&gt;/): {', '.join(links)}</p>" if links else ""
        )

    def summary(self) -> str:
        """The folder's numbers as HTML (a table or a few lines)."""
        import pandas as pd

        f = self.folder
        if self.kind == "tuned":
            return self._tuned_summary()
        if self.kind == "compare":
            df = pd.read_csv(f / "comparison.csv")
            mean = df.groupby("controller")["rank"].mean().sort_values()
            return _rows([[c, float(r)] for c, r in mean.items()], ["controller", "mean rank"])
        if self.kind == "sweep":
            from armlab.batch.summary import headline

            s = json.loads((f / "summary.json").read_text(encoding="utf-8"))
            return f"<p>{esc(s['study'])}: {s['n_runs']} runs; {esc(headline(s))}</p>"
        if self.kind == "tune":
            b = json.loads((f / "best.json").read_text(encoding="utf-8"))
            if "number" not in b:
                return f"<p>{esc(b.get('note', ''))}</p>"
            return (
                f"<p>best trial {b['number']}: "
                + ", ".join(f"{esc(k)} = {esc(_fmt(v))}" for k, v in b["params"].items())
                + "; objectives "
                + esc(_fmt(b["values"]))
                + "</p>"
            )
        if self.kind == "reproduce":
            text = (
                (f / "report.md").read_text(encoding="utf-8") if (f / "report.md").is_file() else ""
            )
            line = next((x for x in text.splitlines() if x.startswith("**Overall")), "")
            return f"<p>{esc(line.replace('**', ''))}</p>"
        doc = json.loads((f / "metrics.json").read_text(encoding="utf-8"))
        rows = [
            [k, *v, doc["units"].get(k, "")] for k, v in doc["metrics"].items() if k in KEY_METRICS
        ]
        return f"<p>{esc(doc.get('scenario'))}: {esc(doc.get('message'))}</p>" + _rows(
            rows, ["metric", "joint 1", "joint 2", "unit"]
        )

    def figures(self) -> list[Path]:
        """The PNG figures of the folder, sorted by name."""
        return sorted(self.folder.glob("*.png"))

    def _repr_html_(self) -> str:
        page = self.page
        link = (
            (
                f'<p>interactive page: <a href="{esc(page.as_posix())}" '
                f'target="_blank">{esc(page.name)}</a></p>'
            )
            if page is not None
            else ""
        )
        imgs = [_img(p.read_bytes(), p.name) for p in self.figures()[:24]]
        return _box(f"armlab {self.kind}: {esc(self.folder)}", self.summary(), link, *imgs)
