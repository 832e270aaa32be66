"""Summary of a finished sweep: how runs ended, pass rate, figures, worst runs.

Two things are counted apart: ``status`` says how a run ended (``finished``, ``diverged``,
``state_limit``, or ``invalid`` for inputs the scenario rejects) and ``passed`` whether it
met the study's success criterion (finished, and every ``[success]`` metric below its
bound).  :func:`write_summary` writes into the sweep folder

* ``summary.json`` and ``summary.md``: runs per status, the pass rate with a Wilson 95 %
  confidence interval, statistics of the key metrics, the worst runs and the command that
  replays each one, the throughput;
* ``robustness_map.png``: the ranking metric over two varied inputs (a heatmap of the
  ``summary.aggregate`` over the other inputs when both are grid axes, else a scatter);
* ``success_rate.png``: the pass rate per value (or bin) of each varied input, with
  Wilson intervals;
* ``histograms.png``: histograms of the key metrics;
* ``worst/run_NNNNN.toml``: the realised scenario of each worst run, which
  ``armlab simulate worst/run_NNNNN.toml --out ...`` (from the sweep folder) replays alone.

The figures are drawn by :mod:`armlab.plots.sweep` (matplotlib's object API, no pyplot,
no display needed); this module only prepares their data.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from armlab.batch.sweep import STATUSES
from armlab.sim.status import FINISHED

__all__ = ["headline", "metric_values", "wilson_interval", "write_summary"]

FIGURES = ("robustness_map.png", "success_rate.png", "histograms.png")


def wilson_interval(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion ``k / n``.

    ``(p + z^2/2n -+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n)`` with ``z`` the normal
    quantile of ``(1 + confidence) / 2`` (1.96 for 95 %); ``(0, 1)`` when ``n = 0``.
    """
    if n <= 0:
        return 0.0, 1.0
    if not 0 <= k <= n:
        raise ValueError(f"need 0 <= k <= n, got k={k}, n={n}")
    from scipy.stats import norm

    z = float(norm.ppf(0.5 + confidence / 2))
    p = k / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, centre - half), min(1.0, centre + half)


def metric_values(df, name: str) -> np.ndarray:
    """Per-run values of metric ``name``: max over joints, or one joint with ``_1`` / ``_2``."""
    if name.endswith(("_1", "_2")):
        return df[name].to_numpy(dtype=float)
    a = df[f"{name}_1"].to_numpy(dtype=float)
    b = df[f"{name}_2"].to_numpy(dtype=float)
    return np.maximum(a, b)


def _criterion(study) -> str:
    parts = ["finished"]
    for m, bound in study.success.items():
        joint = f"joint {m[-1]}" if m.endswith(("_1", "_2")) else "both joints"
        parts.append(f"{m} < {bound:g} ({joint})")
    return " and ".join(parts)


def _rank_metric(study) -> str:
    if study.summary.metric:
        return study.summary.metric
    if study.success:
        return next(iter(study.success))
    return "max_error_after"


def _stats(v: np.ndarray) -> dict[str, float | int]:
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {"n": 0}
    return {
        "n": int(v.size),
        "min": float(v.min()),
        "median": float(np.median(v)),
        "mean": float(v.mean()),
        "p95": float(np.quantile(v, 0.95)),
        "max": float(v.max()),
    }


def _inputs(plan) -> list[tuple[str, bool]]:
    """Numeric scalar entry columns ``(name, is_grid)`` in study order (not derived paths)."""
    kinds = {col.name: col.kind for col, _ in plan.columns}
    out = []
    for where, entry in plan.study.entries():
        if kinds.get(entry.column) in ("int", "float"):
            out.append((entry.column, where.startswith("grid")))
    return out


def write_summary(plan, table, out: Path, *, throughput: dict[str, Any] | None = None) -> dict:
    """Write summary.json, summary.md, the figures and ``worst/``; return the summary."""
    out = Path(out)
    df = table.to_pandas()
    study = plan.study
    n = len(df)
    status = df["status"].to_numpy().astype(str)
    finished = status == FINISHED
    k = int(df["passed"].sum())
    lo, hi = wilson_interval(k, n)
    by_status = {s: int((status == s).sum()) for s in STATUSES}
    by_status.update({s: int((status == s).sum()) for s in np.unique(status) if s not in by_status})
    rank = _rank_metric(study)
    rank_v = metric_values(df, rank)
    metrics = {}
    for m in dict.fromkeys([rank, *study.success, *study.summary.histograms]):
        metrics[m] = _stats(metric_values(df, m)[finished])

    worst = _worst(plan, df, rank, rank_v, out)
    figures = _figures(plan, df, rank, rank_v, out)
    summary = {
        "study": study.name or Path(plan.study_path).stem,
        "study_file": plan.study_path,
        "study_hash": plan.digest,
        "armlab_version": plan.version,
        "base": study.base,
        "n_runs": n,
        "status": by_status,
        "n_finished": int(finished.sum()),
        "passed": {
            "criterion": _criterion(study),
            "bounds": dict(study.success),
            "n_passed": k,
            "n_runs": n,
            "rate": k / n if n else float("nan"),
            "ci95": [lo, hi],
            "ci_method": "Wilson score interval, 95 %",
        },
        "rank_metric": rank,
        "metrics": metrics,
        "worst": worst,
        "figures": figures,
        "throughput": throughput or {},
    }
    text = json.dumps(_clean_tree(summary), indent=2, allow_nan=False, default=_json_default)
    (out / "summary.json").write_text(text + "\n", encoding="utf-8")
    (out / "summary.md").write_text(_markdown(summary, plan), encoding="utf-8")
    return json.loads(text)


def headline(summary: dict[str, Any]) -> str:
    """``finished: 288, passed: 192 of 288 (66.7 %, 95 % Wilson interval 61.0 - 72.0 %)``."""
    p = summary["passed"]
    n = p["n_runs"]
    rate = f"{100 * p['rate']:.1f} %" if n else "no runs"
    lo, hi = p["ci95"]
    return (
        f"finished: {summary['n_finished']}, passed: {p['n_passed']} of {n} ({rate}, "
        f"95 % Wilson interval {100 * lo:.1f} - {100 * hi:.1f} %)"
    )


def _json_default(x: Any) -> Any:
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.floating):
        return float(x) if np.isfinite(x) else None
    raise TypeError(repr(x))


def _clean_tree(v: Any) -> Any:
    if isinstance(v, dict):
        return {str(k): _clean_tree(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_clean_tree(x) for x in v]
    return _clean(v)


def _clean(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, np.generic):
        return _clean(v.item())
    return v


def _worst(plan, df, rank: str, rank_v: np.ndarray, out: Path) -> list[dict[str, Any]]:
    """The worst runs (failed first, then by the ranking metric) as replayable scenarios."""
    folder = out / "worst"
    folder.mkdir(exist_ok=True)
    for old in folder.glob("run_*.toml"):
        old.unlink()
    n_worst = plan.study.summary.worst
    if n_worst == 0 or len(df) == 0:
        return []
    finished = df["status"].to_numpy().astype(str) == FINISHED
    key = np.where(~finished, np.inf, np.nan_to_num(rank_v, nan=np.inf))
    order = np.lexsort((df["index"].to_numpy(), -key))[:n_worst]
    input_cols = [c for col, _ in plan.columns for c in col.names()] + ["seed"]
    rows = []
    for i in order:
        row = df.iloc[int(i)]
        index = int(row["index"])
        entry: dict[str, Any] = {
            "index": index,
            "status": str(row["status"]),
            "passed": bool(row["passed"]),
            rank: _clean(float(rank_v[i])),
            "inputs": {c: _clean(row[c]) for c in input_cols if c in df.columns},
        }
        if row["error"]:
            entry["error"] = str(row["error"])
        try:
            sc = plan.scenario(index)
        except Exception as e:  # noqa: BLE001 - an invalid run has no scenario to replay
            entry["replay"] = f"(no scenario: {e})"
        else:
            name = f"run_{index:05d}"
            path = folder / f"{name}.toml"
            desc = (
                f"Run {index} of sweep {plan.study_path} (base {plan.study.base!r}); "
                f"varied: {json.dumps(entry['inputs'], default=str)}"
            )
            sc = sc.model_copy(update={"name": f"{sc.name}_{name}", "description": desc})
            path.write_text(sc.to_toml(), encoding="utf-8")
            # paths from the sweep folder, so that a copied folder still replays
            entry["scenario"] = f"worst/{name}.toml"
            entry["replay"] = f"armlab simulate worst/{name}.toml --out worst/{name}"
        rows.append(entry)
    return rows


# --------------------------------------------------------------------------- figures


def _figures(plan, df, rank: str, rank_v: np.ndarray, out: Path) -> list[str]:
    made = []
    inputs = _inputs(plan)
    failed = df["status"].to_numpy().astype(str) != FINISHED
    for name, draw in zip(FIGURES, (_robustness_map, _pass_rate_figure, _histograms), strict=True):
        fig = draw(plan, df, rank, rank_v, inputs, failed)
        if fig is not None:
            fig.savefig(out / name, dpi=110)
            made.append(name)
    return made


def _robustness_map(plan, df, rank, rank_v, inputs, failed):
    from armlab.plots.sweep import new_figure, plot_heatmap, plot_metric, plot_scatter

    study = plan.study
    names = [c for c, _ in inputs]
    axes = list(study.summary.map or names[:2])
    if any(a not in df.columns for a in axes):
        axes = names[:2]
    if not axes:
        return None
    is_grid = dict(inputs)
    agg = study.summary.aggregate
    v = np.where(failed, np.nan, rank_v)
    fig, ax = new_figure()
    ax = ax[0, 0]
    if len(axes) == 1:
        plot_metric(df[axes[0]].to_numpy(float), v, failed, xlabel=axes[0], ylabel=rank, ax=ax)
    elif all(is_grid.get(a, False) for a in axes) and all(df[a].nunique() <= 60 for a in axes):
        import pandas as pd

        d = pd.DataFrame({"x": df[axes[0]], "y": df[axes[1]], "v": v, "bad": failed})
        g = d.groupby(["y", "x"])
        cell = g["v"].agg(agg).unstack("x")
        bad = g["bad"].sum().unstack("x")
        plot_heatmap(
            cell.columns.to_numpy(), cell.index.to_numpy(), cell.to_numpy(dtype=float),
            bad.to_numpy(), xlabel=axes[0], ylabel=axes[1], label=rank,
            title=f"{rank} ({agg} over the other inputs)", ax=ax,
        )  # fmt: skip
    else:
        plot_scatter(
            df[axes[0]].to_numpy(float), df[axes[1]].to_numpy(float), v, failed,
            xlabel=axes[0], ylabel=axes[1], label=rank, ax=ax,
        )  # fmt: skip
    return fig


def _groups_of(df, name: str, is_grid: bool) -> tuple[list[float], list[np.ndarray]]:
    x = df[name].to_numpy(dtype=float)
    uniq = np.unique(x)
    if is_grid or uniq.size <= 12:
        return list(uniq), [x == u for u in uniq]
    edges = np.unique(np.quantile(x, np.linspace(0, 1, 9)))
    centres, masks = [], []
    for k in range(edges.size - 1):
        last = k == edges.size - 2
        m = (x >= edges[k]) & ((x <= edges[k + 1]) if last else (x < edges[k + 1]))
        centres.append(0.5 * (edges[k] + edges[k + 1]))
        masks.append(m)
    return centres, masks


def _pass_rate_figure(plan, df, rank, rank_v, inputs, failed):
    from armlab.plots.sweep import new_figure, plot_pass_rate

    n = len(df)
    if n == 0:
        return None
    ok = df["passed"].to_numpy()
    k = int(ok.sum())
    lo, hi = wilson_interval(k, n)
    shown = inputs[:4]
    fig, axs = new_figure(1, max(1, len(shown)), (4.0 * max(1, len(shown)), 3.6))
    if not shown:
        plot_pass_rate([], [k / n], [lo], [hi], xlabel="all runs", ax=axs[0, 0])
    for ax, (name, grid) in zip(axs[0], shown, strict=False):
        xs, masks = _groups_of(df, name, grid)
        rate, elo, ehi = [], [], []
        for m in masks:
            nn, kk = int(m.sum()), int(ok[m].sum())
            a, b = wilson_interval(kk, nn)
            rate.append(kk / nn if nn else np.nan)
            elo.append(a)
            ehi.append(b)
        plot_pass_rate(xs, rate, elo, ehi, xlabel=name, overall=(lo, hi, f"all: {k}/{n}"), ax=ax)
    fig.suptitle(f"passed: {_criterion(plan.study)}", fontsize=9)
    return fig


def _histograms(plan, df, rank, rank_v, inputs, failed):
    from armlab.plots.sweep import new_figure, plot_histogram

    names = list(plan.study.summary.histograms)
    if not names or len(df) == 0:
        return None
    ncol = min(2, len(names))
    nrow = -(-len(names) // ncol)
    fig, axs = new_figure(nrow, ncol, (4.6 * ncol, 3.2 * nrow))
    axs = axs.ravel()
    for ax, m in zip(axs, names, strict=False):
        joint = "" if m.endswith(("_1", "_2")) else " (max over joints)"
        plot_histogram(
            metric_values(df, m)[~failed], xlabel=m + joint,
            bound=plan.study.success.get(m), ax=ax,
        )  # fmt: skip
    for ax in axs[len(names) :]:
        ax.set_visible(False)
    return fig


# --------------------------------------------------------------------------- markdown


def _fmt(x: Any) -> str:
    if isinstance(x, float):
        return f"{x:.4g}"
    return str(x)


def _markdown(s: dict[str, Any], plan) -> str:
    su = s["passed"]
    lines = [
        f"# Sweep `{s['study']}`",
        "",
        f"Study `{s['study_file']}` (hash `{s['study_hash'][:12]}`), base scenario "
        f"`{s['base']}`, armlab {s['armlab_version']}.",
        "",
        f"* runs: **{s['n_runs']}**",
        "* runs per status (how each ended): "
        + ", ".join(f"{k}: {v}" for k, v in s["status"].items()),
        f"* success criterion: {su['criterion']}",
        f"* **{headline(s)}**",
        "",
        "## Metrics of the finished runs (max over joints unless _1 / _2)",
        "",
        "| metric | n | min | median | mean | p95 | max |",
        "|---|---|---|---|---|---|---|",
    ]
    for m, st in s["metrics"].items():
        cells = [st.get(k, "") for k in ("n", "min", "median", "mean", "p95", "max")]
        lines.append(f"| {m} | " + " | ".join(_fmt(c) for c in cells) + " |")
    lines += ["", f"## Worst runs (by {s['rank_metric']}; failed runs first)", ""]
    if s["worst"]:
        lines += [
            "| run | status | passed | value | inputs | replay (from this folder) |",
            "|---|---|---|---|---|---|",
        ]
        for w in s["worst"]:
            val = w.get(s["rank_metric"])
            inputs = ", ".join(f"{k}={_fmt(v)}" for k, v in w["inputs"].items())
            lines.append(
                f"| {w['index']} | {w['status']} | {'yes' if w['passed'] else 'no'} | "
                f"{_fmt(val)} | {inputs} | `{w['replay']}` |"
            )
    else:
        lines.append("(none)")
    lines += ["", "## Figures", ""]
    lines += [f"![{f}]({f})" for f in s["figures"]]
    tp = s["throughput"]
    if tp.get("runs_this_session"):
        lines += [
            "",
            "## Throughput",
            "",
            f"{tp['runs_this_session']} runs in {tp['seconds']:.2f} s ({tp['backend']}): "
            f"{tp['runs_per_s']:.1f} runs/s, {tp['arm_steps_per_s']:.3g} arm-steps/s "
            f"({tp['steps_per_run']} RK4 steps per run"
            + (" of the base scenario; the study varies `sim`" if tp.get("varies_sim") else "")
            + ").",
        ]
    return "\n".join(lines) + "\n"
