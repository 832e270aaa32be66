"""Summary of a finished sweep: success rate, figures, worst runs.

:func:`write_summary` writes into the sweep folder

* ``summary.json`` and ``summary.md``: runs, success rate against the study's ``[success]``
  bounds with a Wilson 95 % confidence interval, runs per status, statistics of the key
  metrics, the worst runs and the command that replays each one, the throughput;
* ``robustness_map.png``: the ranking metric over two varied inputs (a heatmap of the
  ``summary.aggregate`` over the other inputs when both are grid axes, else a scatter);
* ``success_rate.png``: the success rate per value (or bin) of each varied input, with
  Wilson intervals;
* ``histograms.png``: histograms of the key metrics;
* ``worst/run_NNNNN.toml``: the realised scenario of each worst run, which
  ``armlab simulate worst/run_NNNNN.toml --out ...`` replays alone.

Figures use matplotlib's object API (no pyplot, no display needed).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["metric_values", "wilson_interval", "write_summary"]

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
    parts = ["finished (status 0)"]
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


def _norm(v: np.ndarray):
    """A log colour scale when positive values span more than two decades, else linear."""
    from matplotlib.colors import LogNorm

    f = v[np.isfinite(v)]
    if f.size and f.min() > 0 and f.max() / f.min() > 100:
        return LogNorm(f.min(), f.max())
    return None


def write_summary(plan, table, out: Path, *, throughput: dict[str, Any] | None = None) -> dict:
    """Write summary.json, summary.md, the figures and ``worst/``; return the summary."""
    out = Path(out)
    df = table.to_pandas()
    study = plan.study
    n = len(df)
    k = int(df["success"].sum())
    lo, hi = wilson_interval(k, n)
    status = df["status"].to_numpy()
    from armlab.batch.sweep import STATUS_TEXT

    by_status = {
        STATUS_TEXT.get(int(s), str(s)): int((status == s).sum()) for s in np.unique(status)
    }
    rank = _rank_metric(study)
    rank_v = metric_values(df, rank)
    metrics = {}
    for m in dict.fromkeys([rank, *study.success, *study.summary.histograms]):
        metrics[m] = _stats(metric_values(df, m)[status == 0])

    worst = _worst(plan, df, rank, rank_v, out)
    figures = _figures(plan, df, rank, rank_v, out)
    summary = {
        "study": study.name or Path(plan.study_path).stem,
        "study_file": plan.study_path,
        "study_hash": plan.digest,
        "armlab_version": plan.version,
        "base": study.base,
        "n_runs": n,
        "success": {
            "criterion": _criterion(study),
            "bounds": dict(study.success),
            "n_success": k,
            "rate": k / n if n else float("nan"),
            "ci95": [lo, hi],
            "ci_method": "Wilson score interval, 95 %",
        },
        "status": by_status,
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
    status = df["status"].to_numpy()
    key = np.where(status != 0, np.inf, np.nan_to_num(rank_v, nan=np.inf))
    order = np.lexsort((df["index"].to_numpy(), -key))[:n_worst]
    input_cols = [c for col, _ in plan.columns for c in col.names()] + ["seed"]
    rows = []
    for i in order:
        row = df.iloc[int(i)]
        index = int(row["index"])
        entry: dict[str, Any] = {
            "index": index,
            "status": int(row["status"]),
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
            entry["scenario"] = str(path)
            entry["replay"] = f"armlab simulate {path} --out {folder / name}"
        rows.append(entry)
    return rows


# --------------------------------------------------------------------------- figures


def _figures(plan, df, rank: str, rank_v: np.ndarray, out: Path) -> list[str]:
    from matplotlib.figure import Figure

    made = []
    inputs = _inputs(plan)
    status = df["status"].to_numpy()
    if _robustness_map(plan, df, rank, rank_v, inputs, status, out / FIGURES[0], Figure):
        made.append(FIGURES[0])
    if _success_figure(plan, df, inputs, out / FIGURES[1], Figure):
        made.append(FIGURES[1])
    if _histograms(plan, df, status, out / FIGURES[2], Figure):
        made.append(FIGURES[2])
    return made


def _robustness_map(plan, df, rank, rank_v, inputs, status, path, Figure) -> bool:
    study = plan.study
    names = [c for c, _ in inputs]
    if study.summary.map:
        axes = list(study.summary.map)
        for a in axes:
            if a not in df.columns:
                axes = names[:2]
                break
    else:
        axes = names[:2]
    if not axes:
        return False
    is_grid = dict(inputs)
    agg = study.summary.aggregate
    v = np.where(status == 0, rank_v, np.nan)
    fig = Figure(figsize=(6.4, 4.8), layout="constrained")
    ax = fig.add_subplot()
    title = f"{rank} ({agg} over the other inputs)"
    if len(axes) == 1:
        x = df[axes[0]].to_numpy(dtype=float)
        ax.plot(x[status == 0], v[status == 0], "o", ms=3, alpha=0.6)
        bad = status != 0
        if bad.any():
            ax.plot(
                x[bad],
                np.full(bad.sum(), np.nanmax(v) if np.isfinite(v).any() else 1),
                "rx",
                label="failed",
            )
            ax.legend()
        ax.set_xlabel(axes[0])
        ax.set_ylabel(rank)
        ax.set_title(rank)
    elif all(is_grid.get(a, False) for a in axes) and all(df[a].nunique() <= 60 for a in axes):
        import pandas as pd

        d = pd.DataFrame({"x": df[axes[0]], "y": df[axes[1]], "v": v, "bad": status != 0})
        g = d.groupby(["y", "x"])
        cell = g["v"].agg(agg).unstack("x")
        bad = g["bad"].sum().unstack("x")
        xs, ys = cell.columns.to_numpy(), cell.index.to_numpy()
        vals = cell.to_numpy(dtype=float)
        im = ax.imshow(vals, origin="lower", aspect="auto", cmap="viridis", norm=_norm(vals))
        fig.colorbar(im, ax=ax, label=rank)
        ax.set_xticks(range(len(xs)), [f"{x:g}" for x in xs])
        ax.set_yticks(range(len(ys)), [f"{y:g}" for y in ys])
        if len(xs) * len(ys) <= 150:
            for iy in range(len(ys)):
                for ix in range(len(xs)):
                    nb = int(bad.to_numpy()[iy, ix])
                    txt = "" if not np.isfinite(vals[iy, ix]) else f"{vals[iy, ix]:.3g}"
                    if nb:
                        txt += f"\n{nb} failed"
                    light = np.isfinite(vals[iy, ix]) and im.norm(vals[iy, ix]) > 0.6
                    ax.text(
                        ix,
                        iy,
                        txt,
                        ha="center",
                        va="center",
                        fontsize=7,
                        color="k" if light else "w",
                    )
        ax.set_xlabel(axes[0])
        ax.set_ylabel(axes[1])
        ax.set_title(title)
    else:
        x = df[axes[0]].to_numpy(dtype=float)
        y = df[axes[1]].to_numpy(dtype=float)
        ok = status == 0
        sc = ax.scatter(x[ok], y[ok], c=v[ok], s=12, cmap="viridis", norm=_norm(v[ok]))
        fig.colorbar(sc, ax=ax, label=rank)
        if (~ok).any():
            ax.scatter(x[~ok], y[~ok], marker="x", c="r", s=20, label="failed")
            ax.legend()
        ax.set_xlabel(axes[0])
        ax.set_ylabel(axes[1])
        ax.set_title(rank)
    fig.savefig(path, dpi=110)
    return True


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


def _success_figure(plan, df, inputs, path, Figure) -> bool:
    n = len(df)
    if n == 0:
        return False
    ok = df["success"].to_numpy()
    k = int(ok.sum())
    lo, hi = wilson_interval(k, n)
    shown = inputs[:4]
    ncol = max(1, len(shown))
    fig = Figure(figsize=(4.0 * ncol, 3.6), layout="constrained")
    axs = fig.subplots(1, ncol, squeeze=False)[0]
    crit = _criterion(plan.study)
    if not shown:
        ax = axs[0]
        ax.bar([0], [k / n], yerr=[[max(0.0, k / n - lo)], [max(0.0, hi - k / n)]], capsize=6)
        ax.set_xticks([0], ["all runs"])
    for ax, (name, grid) in zip(axs, shown, strict=False):
        xs, masks = _groups_of(df, name, grid)
        rate, elo, ehi = [], [], []
        for m in masks:
            nn, kk = int(m.sum()), int(ok[m].sum())
            r = kk / nn if nn else np.nan
            a, b = wilson_interval(kk, nn)
            rate.append(r)
            elo.append(max(0.0, r - a) if nn else 0.0)
            ehi.append(max(0.0, b - r) if nn else 0.0)
        ax.errorbar(xs, rate, yerr=[elo, ehi], fmt="o-", capsize=4)
        ax.axhspan(lo, hi, color="0.85", zorder=0, label=f"all: {k}/{n}")
        ax.set_xlabel(name)
        ax.legend(fontsize=8)
    for ax in axs:
        ax.set_ylim(-0.03, 1.03)
        ax.set_ylabel("success rate (Wilson 95 % CI)")
    fig.suptitle(f"success: {crit}", fontsize=9)
    fig.savefig(path, dpi=110)
    return True


def _histograms(plan, df, status, path, Figure) -> bool:
    names = list(plan.study.summary.histograms)
    if not names or len(df) == 0:
        return False
    ncol = min(2, len(names))
    nrow = -(-len(names) // ncol)
    fig = Figure(figsize=(4.6 * ncol, 3.2 * nrow), layout="constrained")
    axs = fig.subplots(nrow, ncol, squeeze=False).ravel()
    for ax, m in zip(axs, names, strict=False):
        v = metric_values(df, m)[status == 0]
        v = v[np.isfinite(v)]
        if v.size:
            nb = min(40, max(5, int(np.sqrt(v.size)) + 1))
            if v.min() > 0 and v.max() / v.min() > 1e3:  # wide spread: log bins
                ax.hist(v, bins=np.geomspace(v.min(), v.max(), nb + 1))
                ax.set_xscale("log")
            else:
                ax.hist(v, bins=nb)
        bound = plan.study.success.get(m)
        if bound is not None:
            ax.axvline(bound, color="r", ls="--", label=f"bound {bound:g}")
            ax.legend(fontsize=8)
        joint = "" if m.endswith(("_1", "_2")) else " (max over joints)"
        ax.set_xlabel(m + joint)
        ax.set_ylabel("runs")
    for ax in axs[len(names) :]:
        ax.set_visible(False)
    fig.savefig(path, dpi=110)
    return True


# --------------------------------------------------------------------------- markdown


def _fmt(x: Any) -> str:
    if isinstance(x, float):
        return f"{x:.4g}"
    return str(x)


def _markdown(s: dict[str, Any], plan) -> str:
    su = s["success"]
    lines = [
        f"# Sweep `{s['study']}`",
        "",
        f"Study `{s['study_file']}` (hash `{s['study_hash'][:12]}`), base scenario "
        f"`{s['base']}`, armlab {s['armlab_version']}.",
        "",
        f"* runs: **{s['n_runs']}**",
        f"* success criterion: {su['criterion']}",
        f"* success: **{su['n_success']} / {s['n_runs']} = {100 * su['rate']:.1f} %**, "
        f"Wilson 95 % interval [{100 * su['ci95'][0]:.1f} %, {100 * su['ci95'][1]:.1f} %]",
        "* runs per status: " + ", ".join(f"{k}: {v}" for k, v in s["status"].items()),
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
        lines += ["| run | status | value | inputs | replay |", "|---|---|---|---|---|"]
        for w in s["worst"]:
            val = w.get(s["rank_metric"])
            inputs = ", ".join(f"{k}={_fmt(v)}" for k, v in w["inputs"].items())
            lines.append(
                f"| {w['index']} | {w['status']} | {_fmt(val)} | {inputs} | `{w['replay']}` |"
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
