"""Results of a tune study: best gains, Pareto front, held-out validation, figures.

Written into the output folder when the budget is met (``docs/tuning.md``):

* ``trials.csv`` -- every trial: number, state, objective values, parameters, constraint
  values, ``feasible``, ``retry_of`` / ``interrupted``;
* ``best.toml`` -- the best feasible trial's gains in the first group's base scenario,
  ready for ``armlab simulate``; ``best/member_NNNN.toml`` -- each training member with
  those gains, ``best/members.csv`` -- their metrics and objective values, ``best.json``;
* several objectives: ``pareto.csv``, ``pareto.png`` and ``pareto/trial_NNNN.toml``;
* ``convergence.png``, ``importances.csv`` / ``importances.png`` (PED-ANOVA);
* ``validation.csv`` -- the best trial (or the front) on the held-out ensemble beside its
  training values; ``report.md`` -- all of it in words.
"""

from __future__ import annotations

import csv
import io
import json
import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from armlab.files import atomic_text, atomic_write

__all__ = ["pareto_mask", "write_report"]

#: At most this many front trials are re-run on the held-out ensemble.
MAX_VALIDATED = 64


def pareto_mask(values: np.ndarray) -> np.ndarray:
    """(n,) bool: the rows of ``values`` (n, m), minimised, that no other row dominates."""
    v = np.asarray(values, dtype=float)
    n = v.shape[0]
    keep = np.ones(n, dtype=bool)
    for i in range(n):
        if not np.all(np.isfinite(v[i])):
            keep[i] = False
            continue
        dom = np.all(v <= v[i], axis=1) & np.any(v < v[i], axis=1)
        keep[i] = not dom.any()
    # equal rows: keep the first only
    seen: set[tuple] = set()
    for i in np.flatnonzero(keep):
        key = tuple(v[i])
        if key in seen:
            keep[i] = False
        seen.add(key)
    return keep


def _fmt(x: Any) -> str:
    if isinstance(x, float):
        return "inf" if math.isinf(x) else f"{x:.6g}"
    return str(x)


def _csv(rows: list[dict[str, Any]], columns: list[str]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in r.items()})
    return buf.getvalue()


def _save(fig, path: Path) -> Path:
    return atomic_write(path, lambda p: fig.savefig(p, dpi=110, format="png"))


def _evaluate(prep, ensemble, points: list[dict[str, Any]]):
    """Simulate ``points`` on ``ensemble`` (one batch) and evaluate each trial."""
    from armlab.sim import simulate_batch
    from armlab.tune.objective import evaluate

    runs, configs = ensemble.trial_runs(points)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = simulate_batch(runs, configs, warn=False)
    n = len(ensemble)
    out = []
    for i in range(len(points)):
        sl = slice(i * n, (i + 1) * n)
        m = {k: v[sl] for k, v in res.metrics.items()}
        ev = evaluate(prep.study, m, res.success[sl], ensemble.group, ensemble.group_names)
        ev["metrics"] = m
        ev["finished"] = res.success[sl]
        out.append(ev)
    return out


def write_report(prep, ostudy, out: Path) -> tuple[list[Path], dict[str, Any]]:
    """Write the result files of the finished study ``ostudy``; returns (files, best)."""
    from optuna.trial import TrialState

    from armlab.plots.tune import plot_convergence, plot_importances, plot_pareto
    from armlab.tune.ensemble import build_ensemble

    st, space, ens = prep.study, prep.space, prep.ensemble
    labels = [o.label for o in st.objective_list]
    cons_labels = [c.label for c in st.constraints] + ["runs not finished"]
    dims = [d.name for d in space.dimensions]
    trials = ostudy.get_trials(deepcopy=False)
    files: list[Path] = []

    rows = []
    for t in trials:
        cons = t.user_attrs.get("constraints")
        feas = bool(cons is not None and all(c <= 0 for c in cons))
        row: dict[str, Any] = {"number": t.number, "state": t.state.name.lower()}
        for k in range(len(labels)):
            row[f"objective_{k}"] = t.values[k] if t.values else ""
        for d in dims:
            row[d] = t.params.get(d, "")
        for k in range(len(cons_labels)):
            row[f"constraint_{k}"] = cons[k] if cons else ""
        row["feasible"] = feas if t.state == TrialState.COMPLETE else ""
        row["retry_of"] = t.user_attrs.get("retry_of", "")
        row["interrupted"] = bool(t.user_attrs.get("interrupted", False))
        rows.append(row)
    columns = list(rows[0]) if rows else ["number"]
    files.append(atomic_text(out / "trials.csv", _csv(rows, columns)))

    done = [t for t in trials if t.state == TrialState.COMPLETE]
    values = np.array([t.values for t in done], dtype=float).reshape(len(done), -1)
    feasible = np.array([all(c <= 0 for c in t.user_attrs.get("constraints", [1.0]))
                         for t in done], dtype=bool)  # fmt: skip
    number = np.array([t.number for t in done], dtype=np.int64)

    if st.multi:
        front = pareto_mask(np.where(feasible[:, None], values, np.inf))
        chosen = list(np.flatnonzero(front)[np.argsort(values[front, 0])][:MAX_VALIDATED])
    else:
        v = np.where(feasible, values[:, 0], np.inf)
        front = np.zeros(len(done), dtype=bool)
        chosen = [int(np.argmin(v))] if np.isfinite(v).any() else []
    best: dict[str, Any] = {"feasible_trials": int(feasible.sum()), "trials": len(done)}
    if not chosen:
        best["note"] = "no feasible trial: every trial broke a constraint"
        text = f"# tune study `{st.name or 'study'}`\n\nNo feasible trial among {len(done)}.\n"
        files.append(atomic_text(out / "report.md", text))
        files.append(atomic_text(out / "best.json", json.dumps(best, indent=2) + "\n"))
        return files, best

    points = [space.controller_params(done[i].params) for i in chosen]
    train = _evaluate(prep, ens, points)  # the stored values, re-run: they must agree
    held = None
    if st.validation.enabled:
        held_ens = build_ensemble(st, prep.study_dir, held_out=True)
        held = _evaluate(prep, held_ens, points)

    # the best trial (single objective) or the front point best in the first objective
    b = chosen[0]
    tb = done[b]
    params = points[0]
    base = ens.plans[0].base.with_overrides(
        {f"controller.{k}": list(v) if isinstance(v, tuple) else v for k, v in params.items()}
    )
    files.append(atomic_text(out / "best.toml", base.to_toml()))
    alone = _alone(st, base)
    bdir = out / "best"
    bdir.mkdir(exist_ok=True)
    mrows = []
    for i in range(len(ens)):
        sc = ens.scenario(i, params)
        name = f"member_{i:04d}.toml"
        files.append(atomic_text(bdir / name, sc.to_toml()))
        group = ens.group_names[ens.group[i]] or int(ens.group[i])
        r: dict[str, Any] = {"member": i, "file": name, "group": group,
                             "finished": bool(train[0]["finished"][i])}  # fmt: skip
        for k in range(len(labels)):
            r[f"objective_{k}_member_value"] = float(train[0]["members"][k][i])
        for mname, arr in train[0]["metrics"].items():
            r[f"{mname}_1"], r[f"{mname}_2"] = float(arr[i, 0]), float(arr[i, 1])
        mrows.append(r)
    files.append(atomic_text(bdir / "members.csv", _csv(mrows, list(mrows[0]))))
    best.update({
        "number": tb.number,
        "params": dict(tb.params),
        "controller": {k: list(v) if isinstance(v, tuple) else v for k, v in params.items()},
        "objectives": labels,
        "values": list(tb.values),
        "replayed_values": [float(x) for x in train[0]["values"]],
        "validation_values": [float(x) for x in held[0]["values"]] if held else None,
        "constraints": dict(zip(cons_labels, tb.user_attrs.get("constraints", []),
                                strict=False)),  # fmt: skip
        "validation_constraints": dict(zip(cons_labels, held[0]["constraints"], strict=False))
        if held else None,
        "scenario": "best.toml",
        "scenario_alone": alone,
        "members": "best/members.csv",
        "replay": "armlab simulate DIR/best/member_NNNN.toml --out RUN; the objective is "
                  "the risk measure over the members of the metrics in RUN/metrics.json",
    })  # fmt: skip
    files.append(atomic_text(out / "best.json", json.dumps(best, indent=2, default=float) + "\n"))

    vrows = []
    for j, i in enumerate(chosen):
        r = {"number": done[i].number}
        for k in range(len(labels)):
            r[f"train_objective_{k}"] = float(values[i, k])
            r[f"heldout_objective_{k}"] = float(held[j]["values"][k]) if held else ""
        r["heldout_feasible"] = bool(all(c <= 0 for c in held[j]["constraints"])) if held else ""
        vrows.append(r)
    files.append(atomic_text(out / "validation.csv", _csv(vrows, list(vrows[0]))))

    if st.multi:
        prow = []
        for j, i in enumerate(chosen):
            t = done[i]
            r = {"number": t.number, **{f"objective_{k}": float(values[i, k])
                                        for k in range(len(labels))}, **dict(t.params)}  # fmt: skip
            prow.append(r)
            pdir = out / "pareto"
            pdir.mkdir(exist_ok=True)
            sc = ens.plans[0].base.with_overrides({
                f"controller.{k}": list(v) if isinstance(v, tuple) else v
                for k, v in points[j].items()})  # fmt: skip
            files.append(atomic_text(pdir / f"trial_{t.number:04d}.toml", sc.to_toml()))
        files.append(atomic_text(out / "pareto.csv", _csv(prow, list(prow[0]))))
        files.append(_save(plot_pareto(values, front, feasible, labels), out / "pareto.png"))

    hv = [float(x) for x in held[0]["values"]] if held else None
    files.append(_save(plot_convergence(number, values, feasible, labels, hv),
                       out / "convergence.png"))  # fmt: skip
    imp = _importances(ostudy, len(labels))
    if imp:
        irows = [{"parameter": p, **{f"objective_{k}": imp[k].get(p, 0.0)
                                     for k in range(len(labels))}} for p in dims]  # fmt: skip
        files.append(atomic_text(out / "importances.csv", _csv(irows, list(irows[0]))))
        files.append(_save(plot_importances(dims, [imp[0].get(p, 0.0) for p in dims],
                                            f"importance for {labels[0]}"),
                           out / "importances.png"))  # fmt: skip
    files.append(atomic_text(out / "report.md", _markdown(prep, best, vrows, labels, imp,
                                                          len(done), int(feasible.sum()),
                                                          trials)))  # fmt: skip
    return files, best


def _alone(st, scenario) -> dict[str, Any]:
    """``best.toml`` run alone (as ``armlab simulate`` runs it): its metrics and each
    objective's value for it (the risk measure of a one-member ensemble is its value)."""
    from armlab.tune.objective import member_values

    res = scenario.simulate(warn=False, record_every=max(1, scenario.sim_config().n_ctrl))
    m = {k: np.asarray(v, dtype=float)[None, :] for k, v in res.metrics.items()}
    ok = np.array([res.success])
    return {
        "file": "best.toml",
        "status": res.status,
        "values": [float(member_values(m, o.terms, o.joints, ok)[0])
                   for o in st.objective_list],  # fmt: skip
        "metrics": {k: [float(x) for x in v] for k, v in res.metrics.items()},
        "note": "armlab simulate DIR/best.toml gives these metrics; the study's objective is "
                "over the training members (best/member_NNNN.toml), not this one scenario",
    }


def _importances(ostudy, m: int) -> list[dict[str, float]]:
    """PED-ANOVA importances per objective (no extra dependency); [] if too few trials."""
    import optuna

    out = []
    try:
        ev = optuna.importance.PedAnovaImportanceEvaluator()
        for k in range(m):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                out.append(dict(optuna.importance.get_param_importances(
                    ostudy, evaluator=ev, target=lambda t, k=k: t.values[k])))  # fmt: skip
    except (ValueError, RuntimeError, ZeroDivisionError, AttributeError):
        return []
    return out


def _markdown(prep, best, vrows, labels, imp, n_done, n_feasible, trials) -> str:
    st = prep.study
    n_int = sum(1 for t in trials if t.user_attrs.get("interrupted"))
    lines = [
        f"# tune study `{st.name or 'study'}`",
        "",
        st.description,
        "",
        f"controller `{st.controller}`, sampler `{st.chosen_sampler}`, {n_done} trials "
        f"complete ({n_feasible} feasible), {n_int} interrupted and run again; "
        f"{len(prep.ensemble)} training members per trial.",
        "",
        "## Best trial" if not st.multi else "## Front point best in the first objective",
        "",
        f"trial {best['number']}: "
        + ", ".join(f"`{k}` = {_fmt(v)}" for k, v in best["params"].items()),
        "",
        "| objective | training | replayed | held-out |",
        "|---|---|---|---|",
    ]
    for k, lab in enumerate(labels):
        hv = best["validation_values"][k] if best["validation_values"] else float("nan")
        lines.append(f"| {lab} | {_fmt(best['values'][k])} | "
                     f"{_fmt(best['replayed_values'][k])} | {_fmt(hv)} |")  # fmt: skip
    lines += ["", "| constraint (<= 0 is met) | training | held-out |", "|---|---|---|"]
    vc = best["validation_constraints"] or {}
    for lab, v in best["constraints"].items():
        lines.append(f"| {lab} | {_fmt(v)} | {_fmt(vc.get(lab, float('nan')))} |")
    lines += [
        "",
        "The held-out ensemble is the training groups drawn again with "
        f"`validation.root_seed` = {st.validation.root_seed}: a held-out value well above "
        "the training value means the gains fit the training draws.",
        "",
        "Files: `best.toml` (ready scenario), `best/member_NNNN.toml` (the training members "
        "with these gains), `best/members.csv`, `trials.csv`, `validation.csv`, "
        "`convergence.png`" + (", `pareto.csv`, `pareto.png`" if st.multi else "")
        + (", `importances.csv`, `importances.png`" if imp else "") + ".",
    ]
    if imp:
        lines += ["", "## Parameter importances (PED-ANOVA)", "", "| parameter | "
                  + " | ".join(labels) + " |", "|---" * (len(labels) + 1) + "|"]  # fmt: skip
        for p in [d.name for d in prep.space.dimensions]:
            lines.append(f"| `{p}` | " + " | ".join(f"{imp[k].get(p, 0.0):.3f}"
                                                   for k in range(len(labels))) + " |")  # fmt: skip
    return "\n".join(lines) + "\n"
