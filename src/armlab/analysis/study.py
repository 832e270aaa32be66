"""The chattering study: SMC variants x command delay x actuator lag, with maps and a report.

    python -m armlab.analysis.study --out DIR [--study FILE] [--threads N]

runs a sweep study file (default: the built-in ``armlab/batch/examples/chattering.toml``,
``docs/sweeps.md`` format) with its trajectories recorded, so that besides the loop's
metrics every run gets the chattering metrics of :func:`armlab.metrics.chattering_batch`
after ``sim.transient``.  It writes

* ``DIR/runs.csv`` -- one row per run: the grid values, ``status``, ``stable`` (finished
  and ``max_error_after`` below the study's ``[success]`` bound, default 0.05 rad), the
  loop metrics and the chattering metrics per joint;
* ``DIR/maps.png`` -- per controller variant, the angle's chattering amplitude (peak-to-
  peak, max over the joints) over delay x actuator bandwidth, unstable cells crossed
  (:func:`armlab.plots.chattering.plot_chattering_maps`);
* ``DIR/report.md`` -- the same numbers as tables, the stability boundary per variant, and
  the boundary-layer criterion predicted by :mod:`armlab.analysis` beside them.

``armlab sweep`` runs the same study file without recording (loop metrics only).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from armlab.errors import ArmlabError

__all__ = ["boundary_layer_criterion", "main", "run_study", "variant_label"]

#: Stability bound on ``max_error_after`` (rad) when the study has no ``[success]``.
STABLE_ERROR = 0.05

#: A run chatters when its angle's chattering (peak-to-peak above 10 Hz, max over the
#: joints) exceeds this, rad.  Smooth runs sit at 1e-11 - 2e-9 rad (the filter's floor on
#: the sampled tracking error); the smallest chattering in the built-in study is 4.5e-6.
CHATTER_FLOOR = 1e-7


def variant_label(value: Any) -> str:
    """Short text of a controller table, e.g. ``smc sat phi=0.1``."""
    if isinstance(value, str):
        try:
            value = json.loads(value)
        except ValueError:
            return value
    if not isinstance(value, dict):
        return str(value)
    out = str(value.get("type", "?"))
    if "switch" in value:
        out += f" {value['switch']}"
    if "phi" in value and value.get("switch", "sat") != "sign":
        phi = value["phi"]
        phi = phi[0] if isinstance(phi, list | tuple) and len(set(phi)) == 1 else phi
        out += f" phi={phi:g}" if isinstance(phi, int | float) else f" phi={phi}"
    return out


def actuator_bandwidth(value: Any) -> float:
    """Bandwidth of an ``[actuator]`` table, rad/s: ``1 / time_constant`` (first order),
    ``natural_frequency`` (second order), ``inf`` for none."""
    if isinstance(value, str):
        value = json.loads(value)
    model = value.get("model", "none")
    if model == "first_order":
        tc = value.get("time_constant", 0.005)
        return 1.0 / float(tc[0] if isinstance(tc, list) else tc)
    if model == "second_order":
        wn = value.get("natural_frequency", 300.0)
        return float(wn[0] if isinstance(wn, list) else wn)
    return math.inf


def _plain(v: Any) -> Any:
    if isinstance(v, dict | list):
        return json.dumps(v, sort_keys=True)
    return v


def run_study(
    study: str | Path | None = None,
    out: str | Path = "chattering_study",
    *,
    threads: int | None = None,
    progress: bool = True,
):
    """Run a chattering study with recorded trajectories; write rows, maps and a report.

    Parameters
    ----------
    study : str or Path, optional
        A sweep study file (default: the built-in ``chattering.toml``).
    out : str or Path
        Output folder (created).
    threads : int, optional
        numba threads of the compiled loop.
    progress : bool
        Print one line per chunk.

    Returns
    -------
    pandas.DataFrame
        The rows of ``runs.csv``.
    """
    import warnings

    import pandas as pd

    from armlab.batch import example_path, load_study, make_plan
    from armlab.metrics import CHATTER_METRICS, chattering_batch
    from armlab.sim import simulate_batch
    from armlab.sim.status import status_text

    path = Path(study) if study is not None else example_path("chattering")
    st, text = load_study(path)
    plan = make_plan(st, text, path)
    bound = dict(st.success or {}).get("max_error_after", STABLE_ERROR)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, Any]] = []
    n = st.n_runs
    step = max(1, int(st.chunk_size))
    for start in range(0, n, step):
        idx = list(range(start, min(n, start + step)))
        scs = [plan.scenario(i) for i in idx]
        groups: dict[Any, list[int]] = {}
        for k, sc in enumerate(scs):
            groups.setdefault(sc.sim_config(), []).append(k)
        for config, members in groups.items():
            runs = [scs[k].to_run() for k in members]
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                res = simulate_batch(runs, config, record_stride=1, threads=threads, warn=False)
            ch = chattering_batch(res.t, res.trajectories, config.transient, config.hf_cutoff,
                                  q_ref=res.reference_angles())  # fmt: skip
            for p, k in enumerate(members):
                i = idx[k]
                values, _ = st.realise(i)
                row: dict[str, Any] = {"index": i}
                row.update({c: _plain(v) for c, v in values.items()})
                ok = int(res.status[p]) == 0
                row["status"] = status_text(int(res.status[p]))
                for name in ("max_error_after", "rms_error_after", "torque_variation",
                             "hf_share"):  # fmt: skip
                    for j in (0, 1):
                        row[f"{name}_{j + 1}"] = float(res.metrics[name][p, j])
                for name in CHATTER_METRICS:
                    for j in (0, 1):
                        row[f"{name}_{j + 1}"] = float(ch[name][p, j]) if ok else math.nan
                err = max(row["max_error_after_1"], row["max_error_after_2"])
                row["stable"] = bool(ok and err < bound)
                rows.append(row)
        if progress:
            print(f"runs {min(n, start + step)}/{n}", file=sys.stderr, flush=True)
    df = pd.DataFrame(rows).sort_values("index").reset_index(drop=True)
    # the map's axes; a study that does not vary one has its single value there
    column = next((c for c in ("variant", "controller") if c in df), None)
    if column is None:  # one controller for all runs: the base scenario's
        df["variant_label"] = variant_label(plan.base.to_dict().get("controller", {}))
    else:
        df["variant_label"] = [variant_label(v) for v in df[column]]
    if "actuator" in df:
        df["bandwidth"] = [actuator_bandwidth(v) for v in df["actuator"]]
    else:
        df["bandwidth"] = math.inf
    periods = df["delay.command_periods"] if "delay.command_periods" in df else 0
    df["delay_ms"] = periods * (1e3 / plan.base.sim.control_rate)
    df["q_chatter"] = df[["q_chatter_pp_1", "q_chatter_pp_2"]].max(axis=1)
    df.to_csv(out / "runs.csv", index=False)
    _write_maps(df, out)
    (out / "report.md").write_text(report(df, plan.base), encoding="utf-8")
    return df


def _write_maps(df, out: Path) -> None:
    from armlab.plots.chattering import plot_chattering_maps

    fig = plot_chattering_maps(df)
    fig.savefig(out / "maps.png", dpi=110)


def boundary_layer_criterion(
    K: Sequence[float], delay: float, time_constant: float | None, *, period: float = 1e-4,
    q0: Sequence[float] | np.ndarray = (0.2, 0.2), lam: float = 4.0,
) -> np.ndarray:  # fmt: skip
    """Smallest boundary layer ``phi`` (rad/s) per joint whose loop stays linear.

    Inside the layer ``K sat(s / phi)`` is the linear gain ``K / phi``; the loop
    ``1 + (K / phi) W(s)`` (:class:`JointLoop` at ``q0``) loses stability when that gain
    reaches ``1 / |W(j omega_pi)|`` at the phase crossover ``omega_pi``.  Past it, the
    saturation's describing function (``K / phi`` for amplitudes below ``phi``, falling
    beyond) admits a limit cycle: the layer chatters like the relay.  So the layer is
    quiet iff ``phi > K |W(j omega_pi)| = (pi / 4) a_DF``, ``a_DF`` the describing-function
    amplitude of the sign switch (:func:`describing_function`).

    ``q0`` may be one point (2,) or several (m, 2), e.g. a reference's path: then the
    largest ``phi_crit`` over them (the arm must be quiet all along it).

    Returns
    -------
    ndarray, shape (2,)
        ``phi_crit`` per joint, rad/s; 0 where ``W`` never reaches -180 deg.
    """
    from armlab.analysis.plant import JointLoop
    from armlab.analysis.relay import describing_function
    from armlab.model import TwoLinkArm

    arm = TwoLinkArm()
    points = np.atleast_2d(np.asarray(q0, dtype=float))
    out = np.zeros(2)
    kw: dict[str, Any] = {"lam": lam, "delay": delay, "period": period}
    if time_constant:
        kw.update(actuator="first_order", time_constant=time_constant)
    for j in (0, 1):
        # |W| scales with c = (M^-1)_jj: the point of largest c is the worst
        c = [np.linalg.inv(arm.mass_matrix(p))[j, j] for p in points]
        loop = JointLoop.from_arm(arm, points[int(np.argmax(c))], j, **kw)
        try:
            out[j] = math.pi / 4 * describing_function(loop, K[j]).amplitude_s
        except ArmlabError:
            out[j] = 0.0
    return out


def _bw(bw: float) -> str:
    return "inf" if math.isinf(bw) else f"{bw:.0f}"


def _fmt(x: float) -> str:
    return "-" if not np.isfinite(x) else f"{x:.2g}"


def report(df, base) -> str:
    """The markdown report of a study's rows (``runs.csv``)."""
    delays = sorted(df["delay_ms"].unique())
    bws = sorted(df["bandwidth"].unique(), reverse=True)
    lines = [
        "# Chattering study",
        "",
        f"Base scenario `{base.name}`; {len(df)} runs; {int(df['stable'].sum())} stable "
        f"(finished and max error after the transient below the study's bound).",
        "",
        "Angle chattering: peak-to-peak of q above 10 Hz after the transient, max over the "
        "two joints, rad (`x`: unstable or lost tracking).  Rows: actuator bandwidth "
        "(rad/s); columns: command delay (ms).",
        "",
    ]
    for label in dict.fromkeys(df["variant_label"]):
        sub = df[df["variant_label"] == label]
        lines += [f"## {label}", "", "| bandwidth \\ delay | "
                  + " | ".join(f"{d:g} ms" for d in delays) + " |",
                  "|---|" + "---|" * len(delays)]  # fmt: skip
        for bw in bws:
            cells = []
            for d in delays:
                r = sub[(sub["bandwidth"] == bw) & (sub["delay_ms"] == d)]
                if r.empty:
                    cells.append("")
                    continue
                r = r.iloc[0]
                cells.append(_fmt(r["q_chatter"]) if r["stable"] else f"x ({_fmt(r['q_chatter'])})")
            lines.append(f"| {_bw(bw)} | " + " | ".join(cells) + " |")
        lines.append("")
    path = _path(base)
    lines += _prediction_check(df, base)
    lines += ["## Predicted boundary layer needed (docs/chattering.md section 5)", "",
              "`phi_crit = (pi/4) a_DF(sign)` per joint (joint 1, joint 2), rad/s, at the "
              "worst point of the base reference's path and K = (24, 19) N m: a boundary "
              "layer thinner than this chatters.", "",
              "| bandwidth \\ delay | " + " | ".join(f"{d:g} ms" for d in delays) + " |",
              "|---|" + "---|" * len(delays)]  # fmt: skip
    for bw in bws:
        cells = []
        for d in delays:
            tc = None if math.isinf(bw) else 1.0 / bw
            p = boundary_layer_criterion((24.0, 19.0), d * 1e-3, tc, q0=path)
            cells.append(f"{p[0]:.2g}, {p[1]:.2g}")
        lines.append(f"| {_bw(bw)} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _layer(label: str) -> float | None:
    """``phi`` of an ``smc sat`` / ``smc tanh`` label, else None."""
    parts = label.split()
    if len(parts) == 3 and parts[0] == "smc" and parts[1] in ("sat", "tanh"):
        try:
            return float(parts[2].removeprefix("phi="))
        except ValueError:
            return None
    return None


def _path(base) -> np.ndarray:
    """The base scenario's reference angles over its run, (m, 2) rad (q0 if none)."""
    try:
        t = np.linspace(0.0, float(base.sim.t_final), 201)
        q, _, _ = base.to_reference().evaluate(t)
        return np.asarray(q, dtype=float).reshape(-1, 2)
    except (AttributeError, ArmlabError, ValueError):
        return np.array([[0.2, 0.2]])


def _prediction_check(df, base) -> list[str]:
    """Boundary-layer variants: predicted (``phi < max_j phi_crit``) against observed
    (``q_chatter > CHATTER_FLOOR``) chattering, cell by cell."""
    path = _path(base)
    out = ["## Boundary layer: predicted against observed chattering", "",
           f"A run chatters when `q_chatter` > {CHATTER_FLOOR:g} rad; predicted to chatter "
           "when `phi < max_j phi_crit_j`, the criterion at the worst point of the base "
           "scenario's reference path.", "",
           "| variant | cells agreeing | predicted quiet but chatters | predicted to "
           "chatter but quiet |", "|---|---|---|---|"]  # fmt: skip
    cache: dict[tuple[float, float], np.ndarray] = {}
    for label in dict.fromkeys(df["variant_label"]):
        phi = _layer(label)
        if phi is None:
            continue
        sub = df[(df["variant_label"] == label) & df["stable"]]
        agree, miss, extra = 0, [], []
        for _, r in sub.iterrows():
            key = (float(r["delay_ms"]), float(r["bandwidth"]))
            if key not in cache:
                tc = None if math.isinf(key[1]) else 1.0 / key[1]
                cache[key] = boundary_layer_criterion((24.0, 19.0), key[0] * 1e-3, tc, q0=path)
            predicted = phi < float(cache[key].max())
            observed = float(r["q_chatter"]) > CHATTER_FLOOR
            cell = f"{key[0]:g} ms / {_bw(key[1])}"
            if predicted == observed:
                agree += 1
            elif observed:
                miss.append(cell)
            else:
                extra.append(cell)
        out.append(f"| {label} | {agree} of {len(sub)} | {', '.join(miss) or '-'} | "
                   f"{', '.join(extra) or '-'} |")  # fmt: skip
    return [*out, ""]


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: run the study and print where the files are."""
    ap = argparse.ArgumentParser(prog="python -m armlab.analysis.study",
                                 description=__doc__.split("\n\n")[0])  # fmt: skip
    ap.add_argument("--out", required=True, help="output folder")
    ap.add_argument("--study", default=None, help="study file (default: the built-in one)")
    ap.add_argument("--threads", type=int, default=None, help="numba threads")
    args = ap.parse_args(argv)
    try:
        run_study(args.study, args.out, threads=args.threads)
    except (ArmlabError, FileNotFoundError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {args.out}/runs.csv, maps.png, report.md")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
