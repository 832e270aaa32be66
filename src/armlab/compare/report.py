"""The text of a comparison: ``comparison.md`` (its figures are :mod:`armlab.plots.compare`)."""

from __future__ import annotations

import math
from typing import Any

from armlab.compare import metrics_extra as mx
from armlab.control import tuning_rule as R
from armlab.sim.status import FINISHED

FAIRNESS = f"""\
Every controller runs on the defaults of **one tuning rule**
(`armlab.control.tuning_rule`): with an exact nominal model, no disturbance and its
switching term inside its boundary layer, each controller has the thesis SMC's error
dynamics (table 6.2).

1. Surface `s = edot + lambda e`, `lambda = {R.LAMBDA[0]:g}` 1/s (`e = q_ref - q`);
   integral surfaces use the double pole `edot + 2 lambda e + lambda^2 int e`.
2. Stiffness on `s`: `K_s = K / phi = ({R.K_S[0]:g}, {R.K_S[1]:g})` N m s/rad, the linear gain of
   the thesis SMC's `sat` inside its layer, so `Mhat sdot = -K_s s`.  In acceleration units
   (computed torque, TDC) `kappa = K_s / diag Mhat(0) = ({R.KAPPA[0]:.1f}, {R.KAPPA[1]:.1f})` 1/s.
3. Robust terms: the thesis's `K = ({R.K_SWITCH[0]:g}, {R.K_SWITCH[1]:g})` N m and
   `phi = {R.PHI[0]:g}` rad/s; super-twisting gains from the disturbance-rate bound
   `L = {R.L_RATE:g}` N m/s.
4. Estimators and observers (UDE, NDOB) converge at `omega_e = {R.OMEGA_E:g}` rad/s; the
   one-sample estimators (SMC-PE, TDC) are raw, as in their papers.
5. Adaptation gains (Slotine-Li, robust bound) as stated in their modules.

Only the controller table of each scenario is replaced; plant, nominal model, reference,
disturbance, initial state, seed, torque limit and times are the scenario's.  The existing
`computed_torque` and `pd_gravity` are put on the rule with
`rule_params` (`Kp = lambda kappa, Kd = lambda + kappa` and `Kp = lambda K_s, Kd = K_s`).
"""

METRICS_TEXT = f"""\
* **RMS e after**, **max e after**: joint error after the scenario's transient (rad).
* **max e**: largest error over the whole run (rad), initial error included.
* **peak tau** (N m) and **energy** `int tau^2 dt` (N^2 m^2 s) over the whole run.
* **TV after**: total variation of the torque per second after the transient (N m/s),
  the chattering measure; **hf after**: share of the torque power above 10 Hz after it.
* **holding** (only where the reference stands still after the transient): RMS joint
  rate (rad/s) and peak-to-peak error (rad) in that window; a controller *holds still*
  when the RMS rate stays below {mx.HOLD_QD_RMS:g} rad/s and **TV after** below
  {mx.HOLD_TORQUE_VARIATION:g} N m/s on both joints.
* **rank**: by the mean over the joints of the RMS error after the transient (diverged last).
"""


def _fmt(x: Any) -> str:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return str(x)
    if math.isnan(v):
        return "-"
    return f"{v:.3g}"


def _pair(row, key: str) -> str:
    return f"{_fmt(row[f'{key}_1'])} / {_fmt(row[f'{key}_2'])}"


def _params_table(names: list[str]) -> list[str]:
    from armlab.compare import rule_controller

    lines = ["| controller | parameters (thesis arm) |", "|---|---|"]
    for n in names:
        d = rule_controller(n).to_dict()
        d.pop("type")
        txt = ", ".join(f"{k} = {_short(v)}" for k, v in d.items())
        lines.append(f"| `{n}` | {txt} |")
    return lines


def _short(v: Any) -> str:
    if isinstance(v, list | tuple):
        return "(" + ", ".join(_short(x) for x in v) + ")"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def write_markdown(df, names: list[str], scenarios: list, figures: dict[str, str]) -> str:
    """The text of ``comparison.md`` from the table ``df`` of :func:`run_comparison`."""
    out = [
        "# Controller comparison",
        "",
        f"{len(names)} controllers x {len(scenarios)} scenarios "
        "(`armlab.compare.run_comparison`); numbers are joint 1 / joint 2.",
        "",
        "## Fairness rule",
        "",
        FAIRNESS,
        *_params_table(names),
        "",
        "## Metrics",
        "",
        METRICS_TEXT,
    ]
    for sc in scenarios:
        sub = df[df["scenario"] == sc.name].sort_values(["rank", "controller"])
        hold = bool(sub["stationary_hold"].any())
        out += ["", f"## `{sc.name}`", ""]
        if getattr(sc, "description", ""):
            out += [sc.description, ""]
        if sc.name in figures:
            out += [f"![{sc.name}]({figures[sc.name]})", ""]
        head = ["rank", "controller", "RMS e after (rad)", "max e after (rad)", "max e (rad)",
                "peak tau (N m)", "energy", "TV after (N m/s)", "hf after",
                "s p-p after (rad/s)", "chatter f (Hz)"]  # fmt: skip
        if hold:
            head += ["hold qd RMS (rad/s)", "hold e band (rad)", "holds still"]
        out += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for _, r in sub.iterrows():
            cells = [str(r["rank"]), f"`{r['controller']}`"]
            if r["status"] != FINISHED:
                cells += [str(r["status"])] + ["-"] * (len(head) - 3)
            else:
                cells += [_pair(r, k) for k in ("rms_error_after", "max_error_after",
                          "max_error", "peak_torque", "control_energy",
                          "torque_variation_after", "hf_share_after", "s_chatter_pp",
                          "chatter_frequency")]  # fmt: skip
                if hold:
                    cells += [_pair(r, "hold_qd_rms"), _pair(r, "hold_error_band"),
                              "yes" if r["holds_still"] else "**no**"]  # fmt: skip
            out.append("| " + " | ".join(cells) + " |")
        warn = sorted({w for w in sub["warning"] if isinstance(w, str) and w})
        for w in warn:
            out += ["", f"> warning: {w}"]
    out += _holding_summary(df, names)
    out += _rank_summary(df, names)
    out += _notes(scenarios)
    return "\n".join(out) + "\n"


def _holding_summary(df, names: list[str]) -> list[str]:
    scen = list(dict.fromkeys(df[df["stationary_hold"]]["scenario"]))
    held = df[df["scenario"].isin(scen)]
    if not scen:
        return []
    out = ["", "## Holding still (regulation)", "",
           "RMS joint rate (rad/s, larger joint) after the transient; **no** where the "
           "controller does not hold still.", "",
           "| controller | " + " | ".join(f"`{s}`" for s in scen) + " |",
           "|---|" + "---|" * len(scen)]  # fmt: skip
    for n in names:
        cells = []
        for s in scen:
            r = held[(held["scenario"] == s) & (held["controller"] == n)]
            if r.empty or r.iloc[0]["status"] != FINISHED:
                cells.append(str(r.iloc[0]["status"]) if not r.empty else "-")
                continue
            r = r.iloc[0]
            v = max(r["hold_qd_rms_1"], r["hold_qd_rms_2"])
            cells.append(f"{_fmt(v)}" + ("" if r["holds_still"] else " **no**"))
        out.append(f"| `{n}` | " + " | ".join(cells) + " |")
    return out


def _rank_summary(df, names: list[str]) -> list[str]:
    out = [
        "",
        "## Mean rank over the scenarios",
        "",
        "| controller | mean rank | scenarios run | not finished |",
        "|---|---|---|---|",
    ]
    rows = []
    for n in names:
        sub = df[df["controller"] == n]
        rows.append((float(sub["rank"].mean()), n, len(sub),
                     int((sub["status"] != FINISHED).sum())))  # fmt: skip
    for mean, n, k, bad in sorted(rows):
        out.append(f"| `{n}` | {mean:.2f} | {k} | {bad} |")
    return out


def _notes(scenarios: list) -> list[str]:
    names = {s.name for s in scenarios}
    notes: list[str] = []
    if {"thesis_slow_sign", "thesis_slow_sat"} <= names:
        notes.append(
            "* `thesis_slow_sign` and `thesis_slow_sat` differ only in their controller table "
            "(ideal `sign` with K = 17, 15 against `sat`), which the comparison replaces by "
            "the rule: their rows coincide."
        )
    if any(n.startswith("thesis_") for n in names):
        notes.append(
            "* The rule matches the controllers **inside** the boundary layer.  Outside it "
            "the SMCs saturate at `K` while linear feedback on `s` grows with `s`: the "
            "thesis cases start with `s(0) = (2, 0.4)` rad/s, so the controllers with a "
            "`K_s s` term start near `K_s s(0) = 480` N m (**peak tau**) where the SMCs "
            "stay near `K + |G|`."
        )
    return ["", "## Notes", "", *notes] if notes else []
