"""A fair comparison of controllers on scenarios: ``armlab compare``.

:func:`run_comparison` runs every requested controller on every requested scenario, each
controller on the defaults of the one tuning rule (:mod:`armlab.control.tuning_rule`), the
scenario's plant, nominal model, reference, disturbance, initial state, seed, torque limit
and times unchanged (only its controller table is replaced).  It writes, into ``out``:

* ``comparison.csv`` -- one row per (scenario, controller), metrics per joint
  (:data:`COLUMNS`);
* ``comparison.md`` -- the fairness rule, one table per scenario ranked by the RMS error
  after the transient, the holding-still verdicts of the regulation scenarios, the mean
  rank;
* ``<scenario>.png`` -- overlays of the errors (log scale) and torques of all controllers.

``status`` is the run's status text (:mod:`armlab.sim.status`: ``finished``, ``diverged``,
``state_limit``) and ``message`` its one-line message.  Each run's metrics are computed
from its full-rate result, which is then dropped: only a thinned copy
(:data:`OVERLAY_POINTS` samples) is kept for the figure, so memory does not grow with the
number of runs.

Chattering numbers (torque variation, high-frequency share, and the run's chattering
amplitude, frequency and power of :data:`armlab.metrics.CHATTER_METRICS`) are taken after
the transient, so that the start-up torque steps do not hide the steady behaviour.
"""

from __future__ import annotations

import dataclasses
import gc
import re
import sys
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from armlab.compare import metrics_extra as mx
from armlab.control import available, make_controller
from armlab.control.tuning_rule import rule_params
from armlab.errors import ParameterError, SamplingWarning
from armlab.files import atomic_write
from armlab.metrics import CHATTER_METRICS

if TYPE_CHECKING:  # pragma: no cover
    from armlab.control import Controller
    from armlab.model import TwoLinkArm

__all__ = ["COLUMNS", "THESIS_SET", "rule_controller", "run_comparison", "run_one"]

#: The scenarios of ``--scenarios thesis``: the seven thesis cases, then regulation.
THESIS_SET = (
    "thesis_slow_sign", "thesis_slow_sat", "thesis_fast", "thesis_dist1", "thesis_dist2",
    "thesis_dist3", "thesis_parametric", "hold_fixed", "step_setpoint", "p2p_move",
    "payload_05",
)  # fmt: skip

#: Samples per run kept for the overlay figures (the metrics use every sample).
OVERLAY_POINTS = 4000

#: Per-joint metrics of ``comparison.csv`` (columns ``<name>_1``, ``<name>_2``) and units.
COLUMNS: dict[str, str] = {
    "rms_error_after": "rad",
    "max_error_after": "rad",
    "max_error": "rad",
    "peak_torque": "N m",
    "control_energy": "N^2 m^2 s",
    "torque_variation_after": "N m/s",
    "hf_share_after": "1",
    "hold_qd_rms": "rad/s",
    "hold_error_band": "rad",
    # the single run's chattering metrics after the transient (armlab.metrics.chattering)
    "s_chatter_pp": "rad/s",
    "q_chatter_pp": "rad",
    "chatter_frequency": "Hz",
    "chatter_power": "rad^2/s^2",
}


def rule_controller(name: str, nominal: TwoLinkArm | None = None) -> Controller:
    """Controller ``name`` on the tuning rule, with the ``nominal`` arm."""
    return make_controller(name, nominal, **rule_params(name, nominal))


def _expand(value: Sequence[Any] | str, keyword: str, everything: Sequence[str]) -> list[Any]:
    """A list from ``"a,b"``, ``keyword`` or a sequence; ``keyword`` entries expand."""
    items = value.split(",") if isinstance(value, str) else list(value)
    out: list[Any] = []
    for x in items:
        x = x.strip() if isinstance(x, str) else x
        if isinstance(x, str) and not x:
            continue
        out.extend(everything if x == keyword else [x])
    if not out:
        raise ParameterError(f"expected a list of names or `{keyword}`, got {value!r}")
    return list(dict.fromkeys(out)) if all(isinstance(x, str) for x in out) else out


def _scenario(item: Any):
    if isinstance(item, str):
        from armlab.scenarios import load_scenario

        return load_scenario(item)
    if hasattr(item, "to_run") and hasattr(item, "sim_config"):
        return item
    raise ParameterError(f"a scenario must be a name or a Scenario, got {item!r}")


def figure_stem(name: str) -> str:
    """The file name stem of scenario ``name``'s overlay figure: characters other than
    letters, digits, ``.``, ``_`` and ``-`` become ``_`` (a ``/`` would name a folder)."""
    return re.sub(r"[^A-Za-z0-9._-]", "_", name).strip(".") or "scenario"


def check_scenario_names(scenarios: list, sources: list[str] | None = None) -> None:
    """Refuse two scenarios of one comparison with the same ``name``, or with names that
    give the same figure file: the rows, ranks, figures and page sections are keyed on it.

    ``sources`` (what the user gave for each, e.g. the file) name them in the error.
    """
    src = sources if sources is not None else [s.name for s in scenarios]
    seen: dict[str, str] = {}
    for sc, given in zip(scenarios, src, strict=True):
        for key in (sc.name, "file:" + figure_stem(sc.name)):
            if key in seen:
                raise ParameterError(
                    f"scenario name `{sc.name}` of {given} is that of {seen[key]} too"
                    + ("" if key == sc.name else " once made a file name")
                    + ": compare keys rows, ranks and figures on `name`; give each scenario "
                    "a name of its own"
                )
            seen[key] = given


def run_one(scenario, controller: str) -> tuple[dict[str, Any], Any]:
    """Run ``controller`` (rule defaults) on ``scenario``; returns (row, result).

    ``row["status"]`` and ``row["message"]`` are the run's status text
    (:mod:`armlab.sim.status`) and message; the metrics are NaN unless it finished.  The
    result holds every sample (the windowed metrics need them); a caller that keeps many
    should keep :meth:`~armlab.sim.SimulationResult.thinned` copies.
    """
    from armlab.sim import simulate

    base = scenario.to_run()
    config = scenario.sim_config()
    run = dataclasses.replace(base, controller=rule_controller(controller, base.controller.nominal))
    row: dict[str, Any] = {"scenario": scenario.name, "controller": controller}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", SamplingWarning)
        res = simulate(
            run.plant, run.controller, run.reference, run.disturbance, q0=run.q0,
            qd0=run.qd0, seed=run.seed, torque_limit=run.torque_limit, config=config,
            info={"scenario": scenario.name},
        )  # fmt: skip
    row["warning"] = "; ".join(str(w.message) for w in caught if w.category is SamplingWarning)
    row["status"] = res.status
    row["message"] = res.message
    values = _metrics(res, config.transient) if res.success else {}
    for key in COLUMNS:
        v = values.get(key, np.full(2, np.nan))
        row[f"{key}_1"], row[f"{key}_2"] = float(v[0]), float(v[1])
    row["stationary_hold"] = bool(values.get("stationary", False))
    row["holds_still"] = bool(values.get("holds_still", False))
    return row, res


def _metrics(res, transient: float) -> dict[str, Any]:
    m = res.metrics
    t0 = min(transient, float(res.t[-2]))
    out: dict[str, Any] = {
        "rms_error_after": m["rms_error_after"],
        "max_error_after": m["max_error_after"],
        "max_error": m["max_error"],
        "peak_torque": m["peak_torque"],
        "control_energy": m["control_energy"],
        **{k: m[k] for k in CHATTER_METRICS},
    }
    ch = mx.windowed_chattering(res.t, res.tau, t0)
    out["torque_variation_after"] = ch["torque_variation"]
    out["hf_share_after"] = ch["hf_share"]
    stationary = mx.is_stationary(res.t, res.qd_ref, res.qdd_ref, t0)
    out["stationary"] = stationary
    if stationary:
        hj = mx.holding_jitter(res.t, res.qd, res.tau, res.error, t0)
        out["hold_qd_rms"] = hj["qd_rms"]
        out["hold_error_band"] = hj["error_band"]
        out["holds_still"] = hj["holds_still"]
    return out


def _release_freed_memory() -> None:
    """Hand the heap freed by the runs back to the system (glibc's ``malloc_trim``), so
    that what is imported afterwards does not stack on top of it; a no-op elsewhere."""
    import ctypes
    import ctypes.util

    gc.collect()
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        libc.malloc_trim(0)
    except (OSError, AttributeError):  # pragma: no cover - not glibc
        pass


def run_comparison(
    controllers: list[str] | str,
    scenarios: list[str] | str,
    out: Path,
    *,
    progress: bool = True,
    plots: bool = True,
    on_results: Callable[[str, dict[str, Any]], None] | None = None,
) -> Path:
    """Compare controllers on scenarios; write CSV, Markdown and PNG overlays into ``out``.

    Parameters
    ----------
    controllers : list of str or str
        Registered controller names, a comma-separated string, or ``"all"``.
    scenarios : list or str
        Scenario names (built-in or files, :func:`armlab.scenarios.load_scenario`),
        :class:`~armlab.scenarios.Scenario` objects, a comma-separated string, or
        ``"thesis"`` (:data:`THESIS_SET`).
    out : Path
        Output folder (created).
    progress : bool
        Print one line per run to stderr.
    plots : bool
        Write the overlay PNGs.
    on_results : callable, optional
        Called once per scenario with its name and the thinned results of the controllers
        that finished, ``{controller: SimulationResult}`` (:data:`OVERLAY_POINTS` samples;
        ``armlab compare`` draws its HTML page from them).

    Returns
    -------
    Path
        The written ``comparison.md``.
    """
    from armlab.compare.report import write_markdown

    names = _expand(controllers, "all", available())
    unknown = [n for n in names if n not in available()]
    if unknown:
        raise ParameterError(
            f"unknown controller `{unknown[0]}`; available: {', '.join(available())}"
        )
    given = _expand(scenarios, "thesis", THESIS_SET)
    scs = [_scenario(s) for s in given]
    check_scenario_names(scs, [g if isinstance(g, str) else f"scenario {g.name!r}" for g in given])
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, Any]] = []
    figures: dict[str, str] = {}
    n_total = len(names) * len(scs)
    k = 0
    for sc in scs:
        results = {}
        for name in names:
            k += 1
            row, res = run_one(sc, name)
            rows.append(row)
            if res.success:  # keep what the overlay draws, not every sample of every run
                results[name] = res.thinned(OVERLAY_POINTS)
            del res
            gc.collect()
            if progress:
                e = np.array([row["rms_error_after_1"], row["rms_error_after_2"]], float)
                err = (f", RMS error after transient {np.nanmean(e):.3g} rad"
                       if np.isfinite(e).any() else "")  # fmt: skip
                print(f"[{k}/{n_total}] {sc.name} / {name}: {row['status']}{err}",
                      file=sys.stderr)  # fmt: skip
        if plots and results:
            from armlab.plots.compare import plot_overlay

            png = out / f"{figure_stem(sc.name)}.png"
            atomic_write(png, lambda p, r=results, s=sc: plot_overlay(r, s.name, p))
            figures[sc.name] = png.name
        if on_results is not None:
            on_results(sc.name, results)
        del results
        gc.collect()  # a figure is a web of reference cycles: free it before the next runs
    _release_freed_memory()
    import pandas as pd  # only now: its import is a sizeable share of the peak memory

    df = pd.DataFrame(rows)
    score = df[["rms_error_after_1", "rms_error_after_2"]].mean(axis=1)
    df["rank"] = score.groupby(df["scenario"]).rank(method="min", na_option="bottom")
    df["rank"] = df["rank"].astype(int)
    cols = ["scenario", "controller", "status", "rank"]
    cols += [f"{c}_{j}" for c in COLUMNS for j in (1, 2)]
    cols += ["stationary_hold", "holds_still", "warning", "message"]
    df = df[cols]
    atomic_write(out / "comparison.csv", lambda p: df.to_csv(p, index=False, float_format="%.6g"))
    md = out / "comparison.md"
    atomic_write(md, lambda p: p.write_text(write_markdown(df, names, scs, figures)))
    return md
