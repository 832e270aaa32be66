"""What every page of :mod:`armlab.html` shares: the page frame, figures, tables, decimation.

A page is one self-contained HTML file: plotly.js is inlined once in its ``<head>``
(:func:`plotly.offline.get_plotlyjs`), every figure is a ``<div>`` drawn by
``Plotly.newPlot`` from JSON in the page, and the few scripts of the page (table
sorting, click details) are plain JavaScript written here.  Nothing is loaded from the
network, so the file works offline; links point to files beside it (relative paths).
"""

from __future__ import annotations

import html as _html
import json
import math
import re
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    import plotly.graph_objects as go

__all__ = [
    "MAX_POINTS",
    "Decimated",
    "decimate",
    "envelope",
    "envelope_note",
    "esc",
    "figure_div",
    "new_figure",
    "page",
    "table",
    "write_page",
]

#: Samples per line drawn on a page at most; longer series are decimated (:func:`decimate`).
MAX_POINTS = 4000

#: Plotly configuration of every figure: no logo link, no "edit in the cloud" button.
CONFIG = {"displaylogo": False, "responsive": True}

_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 0 auto;
       max-width: 1200px; padding: 0 1.2em 3em; color: #222; line-height: 1.45; }
h1 { font-size: 1.6em; margin-top: 0.8em; } h2 { margin-top: 1.6em; border-bottom: 1px solid #ddd; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.55em; text-align: right; }
th { background: #f3f3f3; } td:first-child, th:first-child { text-align: left; }
table.sortable th { cursor: pointer; user-select: none; }
table.sortable th[aria-sort="ascending"]::after { content: " \\25B2"; }
table.sortable th[aria-sort="descending"]::after { content: " \\25BC"; }
.note { color: #555; font-size: 0.9em; } .pass { color: #070; font-weight: bold; }
.fail { color: #b00; font-weight: bold; } code, pre { background: #f6f6f6; padding: 0 0.2em; }
pre { padding: 0.5em; overflow-x: auto; } .figure { margin: 0.8em 0 1.6em; }
nav.toc { background: #fafafa; border: 1px solid #e3e3e3; padding: 0.3em 1em; }
dl.params { display: grid; grid-template-columns: max-content auto; gap: 0.1em 1em; }
dl.params dt { font-weight: 600; } dl.params dd { margin: 0; }
"""

#: Sorting of ``<table class="sortable">``: a click on a header sorts by that column,
#: numbers as numbers (cells may carry a ``data-value``), a second click reverses.
_SORT_JS = """
document.querySelectorAll('table.sortable').forEach(function (tbl) {
  tbl.querySelectorAll('th').forEach(function (th, col) {
    th.addEventListener('click', function () {
      var asc = th.getAttribute('aria-sort') !== 'ascending';
      tbl.querySelectorAll('th').forEach(function (h) { h.removeAttribute('aria-sort'); });
      th.setAttribute('aria-sort', asc ? 'ascending' : 'descending');
      var body = tbl.tBodies[0], rows = Array.prototype.slice.call(body.rows);
      function key(r) {
        var c = r.cells[col], v = c.getAttribute('data-value');
        var x = parseFloat(v === null ? c.textContent : v);
        return isNaN(x) ? c.textContent.trim().toLowerCase() : x;
      }
      rows.sort(function (a, b) {
        var x = key(a), y = key(b), t = typeof x === typeof y;
        var r = t ? (x < y ? -1 : x > y ? 1 : 0) : (typeof x === 'number' ? -1 : 1);
        return asc ? r : -r;
      });
      rows.forEach(function (r) { body.appendChild(r); });
    });
  });
});
"""


def esc(text: Any) -> str:
    """``text`` as HTML-escaped text."""
    return _html.escape(str(text), quote=True)


def new_figure(title: str = "", subplots: dict | None = None, **layout: Any) -> go.Figure:
    """A :class:`plotly.graph_objects.Figure` with the house layout and ``title``; with
    ``subplots``, the grid of :func:`plotly.subplots.make_subplots` (its arguments)."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    fig = go.Figure() if subplots is None else make_subplots(**subplots)
    fig.update_layout(
        title={"text": title},
        template="plotly_white",
        height=layout.pop("height", 420),
        margin={"l": 70, "r": 30, "t": 60, "b": 55},
        hovermode="closest",
        legend={"orientation": "h", "y": -0.18},
        **layout,
    )
    return fig


def figure_div(fig: go.Figure, div_id: str, caption: str = "") -> str:
    """``fig`` as a ``<div id=div_id>`` and the script that draws it (no plotly.js)."""
    if not re.fullmatch(r"[A-Za-z][\w-]*", div_id):
        raise ValueError(f"`div_id` must be a plain HTML id, got {div_id!r}")
    # auto_play=False: an animated figure (the arm) waits at its first frame for the user
    body = fig.to_html(
        full_html=False,
        include_plotlyjs=False,
        div_id=div_id,
        config=CONFIG,
        include_mathjax=False,
        auto_play=False,
    )
    cap = f'<p class="note">{caption}</p>' if caption else ""
    return f'<div class="figure">{body}{cap}</div>'


class Decimated:
    """Every ``step``-th index of ``n`` samples (for display), and the note saying so."""

    def __init__(self, n: int, max_points: int = MAX_POINTS) -> None:
        if max_points < 2:
            raise ValueError(f"`max_points` must be >= 2, got {max_points!r}")
        self.n = int(n)
        self.step = max(1, -(-self.n // max_points))
        self.index = np.arange(0, self.n, self.step)
        if self.n and self.index[-1] != self.n - 1:
            self.index = np.append(self.index, self.n - 1)

    def __call__(self, a: np.ndarray) -> np.ndarray:
        """The decimated rows of ``a`` (first axis)."""
        return np.asarray(a)[self.index]

    def note(self, full: str = "") -> str:
        """One sentence stating the decimation (and where the full data is)."""
        where = f" The full data: {full}." if full else ""
        if self.step == 1:
            return f"All {self.n} recorded samples are drawn.{where}"
        return (
            f"Decimated for display: one in {self.step} of {self.n} recorded samples "
            f"({self.index.size} drawn); zoom shows no more detail than that.{where}"
        )


def decimate(n: int, max_points: int = MAX_POINTS) -> Decimated:
    """The display decimation of ``n`` samples (at most ``max_points`` drawn)."""
    return Decimated(n, max_points)


def envelope(
    t: np.ndarray, y: np.ndarray, max_points: int = MAX_POINTS
) -> tuple[np.ndarray, np.ndarray]:
    """``(t, y)`` through a min/max envelope of at most ``max_points`` points
    (:func:`armlab.plots.result.envelope`): a chattering band keeps its width."""
    from armlab.plots.result import envelope as _env

    tt, yy = _env(np.asarray(t, float), np.asarray(y, float), buckets=max_points // 2)
    return tt, yy


def envelope_note(n: int, max_points: int = MAX_POINTS, full: str = "") -> str:
    """The sentence stating how time series of ``n`` samples are drawn."""
    where = f" The full data: {full}." if full else ""
    if n <= max_points:
        return f"Time plots draw all {n} recorded samples.{where}"
    return (
        f"Decimated for display: time plots draw each line of {n} recorded samples "
        f"through a min/max envelope of {max_points} points ({max_points // 2} "
        f"buckets of {n // (max_points // 2)} samples: the band a chattering signal "
        f"fills is kept, single samples are not).{where}"
    )


def _cell(v: Any) -> tuple[str, str]:
    """(text, data-value) of a table cell."""
    if isinstance(v, bool | np.bool_):
        return ("yes" if v else "no"), ""
    if isinstance(v, int | np.integer):
        return str(int(v)), str(int(v))
    if isinstance(v, float | np.floating):
        x = float(v)
        if math.isnan(x):
            return "-", ""
        return f"{x:.4g}", repr(x)
    return str(v), ""


def table(
    rows: Iterable[dict[str, Any]],
    columns: Sequence[str],
    *,
    headers: Sequence[str] | None = None,
    sortable: bool = False,
    table_id: str = "",
    raw: Sequence[str] = (),
) -> str:
    """An HTML table of ``rows`` (dicts) in ``columns``; ``raw`` columns hold HTML.

    With ``sortable`` a click on a header sorts the rows (plain JavaScript of the page).
    """
    heads = headers or columns
    cls = ' class="sortable"' if sortable else ""
    tid = f' id="{esc(table_id)}"' if table_id else ""
    out = [f"<table{cls}{tid}><thead><tr>"]
    out += [f"<th>{esc(h)}</th>" for h in heads]
    out.append("</tr></thead><tbody>")
    for r in rows:
        out.append("<tr>")
        for c in columns:
            v = r.get(c, "")
            if c in raw:
                out.append(f"<td>{v}</td>")
                continue
            text, value = _cell(v)
            dv = f' data-value="{esc(value)}"' if value else ""
            out.append(f"<td{dv}>{esc(text)}</td>")
        out.append("</tr>")
    out.append("</tbody></table>")
    return "".join(out)


def page(title: str, body: str, *, scripts: Sequence[str] = ()) -> str:
    """The whole HTML document: plotly.js inlined once, the house style, ``body``."""
    from plotly.offline import get_plotlyjs

    js = "\n".join([_SORT_JS, *scripts])
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f'<meta name="viewport" content="width=device-width, initial-scale=1">'
        f'<meta name="generator" content="armlab"><title>{esc(title)}</title>'
        f"<style>{_CSS}</style>\n<script>{get_plotlyjs()}</script>\n</head>\n<body>\n"
        f"{body}\n<script>{js}</script>\n</body></html>\n"
    )


def write_page(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (a temporary name, then renamed)."""
    from armlab.files import atomic_text

    return atomic_text(Path(path), text)


def json_script(var: str, data: Any) -> str:
    """``var NAME = <data as JSON>;`` with ``</`` escaped (safe inside ``<script>``)."""
    if not re.fullmatch(r"[A-Za-z_]\w*", var):
        raise ValueError(f"`var` must be a JavaScript name, got {var!r}")
    return f"var {var} = " + json.dumps(data).replace("</", "<\\/") + ";"
