"""Predicted (DF, LPRS) against simulated chattering of the full arm held at a set-point.

    python -m armlab.analysis.table                       # the table of docs/chattering.md
    python -m armlab.analysis.table --q0 0.5 -0.3 --delay-ms 0.7 1.3 --joint 2

Each case is the built-in scenario ``hold_fixed`` moved to the operating point ``q0``
(reference and initial angles), with the thesis SMC switched to ``sign`` at the thesis
gains (table 6.2: ``K = (24, 19)`` N m, ``lambda = 4``), one actuator / delay setting
(the scenario's ``[actuator]`` and ``[delay]`` tables) and the other joint's gain lowered
to :data:`K_OTHER` so that one joint's loop is measured alone (``--coupled`` keeps both at
the thesis gains, and predicts with the two loops locked in step).  The full nonlinear
arm is simulated by armlab's compiled loop at 10 kHz, its chattering measured by
:func:`armlab.metrics.chattering` after :data:`TRANSIENT`, and set beside
:func:`~armlab.analysis.describing_function` and :func:`~armlab.analysis.lprs_oscillation`
of :meth:`JointLoop.from_arm` at ``q0``.  Amplitudes are half the peak-to-peak,
frequencies in Hz.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from armlab.analysis.plant import JointLoop
from armlab.analysis.relay import describing_function, lprs_oscillation
from armlab.errors import ArmlabError, ParameterError
from armlab.model.unmodelled import MAX_DELAY

__all__ = [
    "CASES",
    "Case",
    "compare_case",
    "comparison_table",
    "cycle_amplitude",
    "main",
    "markdown",
]

#: Thesis gains (table 6.2).
K_THESIS = (24.0, 19.0)
LAM_THESIS = 4.0
#: Switching gain of the joint not under test, N m (small: its switching barely reaches
#: the measured joint through ``M^-1``).
K_OTHER = 0.01
#: Simulated time and start of the measuring window, s.
T_FINAL = 3.0
TRANSIENT = 1.0
#: Control period of the base scenario, s.
PERIOD = 1e-4


@dataclass(frozen=True)
class Case:
    """One actuator / delay setting.

    Attributes
    ----------
    name : str
        Short label.
    actuator : dict
        The scenario's ``[actuator]`` table (``model``, ``time_constant`` s,
        ``natural_frequency`` rad/s, ``damping``); ``{}``: none.
    delay_periods : int
        ``[delay] command_periods``: the command applied this many control periods late.
    """

    name: str
    actuator: dict[str, Any] = field(default_factory=dict)
    delay_periods: int = 0

    def loop(self, arm, q0, joint: int, period: float = PERIOD, coupled_gains=None) -> JointLoop:
        """The :class:`JointLoop` of this case (``joint`` 0 or 1)."""
        a = self.actuator
        model = a.get("model", "none")
        kw: dict[str, Any] = {"actuator": model}
        if model == "first_order":
            kw["time_constant"] = float(a["time_constant"])
        elif model == "second_order":
            kw["natural_frequency"] = float(a["natural_frequency"])
            kw["damping"] = float(a.get("damping", 0.7))
        elif model != "none":
            raise ParameterError(
                f"`actuator.model` {model!r} has no linear model here; use none, "
                "first_order or second_order"
            )
        return JointLoop.from_arm(
            arm, q0, joint, lam=LAM_THESIS, delay=self.delay_periods * period,
            period=period, coupled_gains=coupled_gains, **kw,
        )  # fmt: skip

    def overrides(self) -> dict[str, Any]:
        """Scenario key paths of this case."""
        out: dict[str, Any] = {}
        if self.delay_periods:
            out["delay.command_periods"] = int(self.delay_periods)
        for k, v in self.actuator.items():
            out[f"actuator.{k}"] = v
        return out


#: The cases of docs/chattering.md: a pure transport delay (3 values), a second-order
#: actuator (3 bandwidths) and a first-order actuator with delay.
CASES = (
    Case("delay 0.5 ms", {}, 5),
    Case("delay 1 ms", {}, 10),
    Case("delay 2 ms", {}, 20),
    Case("2nd order 200 rad/s", {"model": "second_order", "natural_frequency": 200.0,
                                 "damping": 0.7}),
    Case("2nd order 500 rad/s", {"model": "second_order", "natural_frequency": 500.0,
                                 "damping": 0.7}),
    Case("2nd order 1000 rad/s", {"model": "second_order", "natural_frequency": 1000.0,
                                  "damping": 0.7}),
    Case("1st order 2 ms + delay 0.5 ms", {"model": "first_order", "time_constant": 0.002}, 5),
)  # fmt: skip


def _scenario(case: Case, q0, joint: int, coupled: bool):
    from armlab.scenarios import load_scenario

    k = list(K_THESIS) if coupled else [K_OTHER, K_OTHER]
    k[joint] = K_THESIS[joint]
    over = {
        "controller.switch": "sign",
        "controller.K": k,
        "controller.lam": [LAM_THESIS, LAM_THESIS],
        "reference.q1": float(q0[0]),
        "reference.q2": float(q0[1]),
        "initial.q": [float(q0[0]), float(q0[1])],
        "sim.t_final": T_FINAL,
        "sim.transient": TRANSIENT,
        **case.overrides(),
    }
    return load_scenario("hold_fixed").with_overrides(over)


def cycle_amplitude(y: np.ndarray, ref: np.ndarray) -> float:
    """Mean over whole cycles of half the peak-to-peak of ``y``; the cycles run from one
    upward zero crossing of ``ref`` to the next (NaN if fewer than two crossings).

    The sampled relay switches up to one control period after ``s`` crosses 0, a delay
    that changes from cycle to cycle, so single cycles scatter by about ``c K T / 2``
    around the periodic orbit; the mean is what the (continuous) prediction describes,
    the metric's peak-to-peak over the window (``max_s``, ``max_q``) its envelope.
    """
    up = np.flatnonzero((ref[:-1] < 0) & (ref[1:] >= 0)) + 1
    if up.size < 2:
        return math.nan
    return float(np.mean([np.ptp(y[a:b]) for a, b in zip(up[:-1], up[1:], strict=True)]) / 2)


def compare_case(
    case: Case, q0: Sequence[float] = (0.2, 0.2), joint: int = 0, *, coupled: bool = False
) -> dict[str, Any]:
    """Predicted and simulated chattering of one case.

    Parameters
    ----------
    case : Case
        Actuator and delay.
    q0 : (float, float)
        Operating point, rad.
    joint : int
        0 (joint 1) or 1 (joint 2).
    coupled : bool
        Keep the other joint at its thesis gain; the prediction then uses the locked
        loops' gain of :meth:`JointLoop.from_arm` (``coupled_gains``).

    Returns
    -------
    dict
        ``case``, ``joint`` (1 or 2), ``df`` and ``lprs`` (:class:`Oscillation`), ``sim``
        (``frequency`` Hz, ``amplitude_s`` rad/s, ``amplitude_q`` rad, ``status``).
    """
    from armlab import metrics

    if joint not in (0, 1):
        raise ParameterError(f"`joint` must be 0 or 1, got {joint!r}")
    sc = _scenario(case, q0, joint, coupled)
    loop = case.loop(sc.plant.arm(), q0, joint, period=1.0 / sc.sim.control_rate,
                     coupled_gains=K_THESIS if coupled else None)  # fmt: skip
    K = K_THESIS[joint]
    res = sc.simulate(warn=False)
    ch = metrics.chattering(res.t, res.q, res.s, TRANSIENT)
    ys = metrics.oscillation(res.t, res.s, TRANSIENT)[:, joint]
    yq = metrics.oscillation(res.t, res.q, TRANSIENT)[:, joint]
    sim = {
        "frequency": float(ch["chatter_frequency"][joint]),
        "amplitude_s": cycle_amplitude(ys, ys),
        "amplitude_q": cycle_amplitude(yq, ys),
        "max_s": 0.5 * float(ch["s_chatter_pp"][joint]),
        "max_q": 0.5 * float(ch["q_chatter_pp"][joint]),
        "status": res.status,
    }
    return {"case": case.name, "joint": joint + 1, "df": describing_function(loop, K),
            "lprs": lprs_oscillation(loop, K), "sim": sim}  # fmt: skip


def comparison_table(
    cases: Sequence[Case] = CASES,
    q0: Sequence[float] = (0.2, 0.2),
    joints: Sequence[int] = (0, 1),
    *,
    coupled: bool = False,
) -> list[dict[str, Any]]:
    """:func:`compare_case` of every case and joint."""
    return [compare_case(c, q0, j, coupled=coupled) for j in joints for c in cases]


def _rel(a: float, b: float) -> str:
    return f"{100.0 * (a / b - 1.0):+.1f} %" if b and math.isfinite(a) else "-"


def markdown(rows: Sequence[dict[str, Any]], q0: Sequence[float] = (0.2, 0.2)) -> str:
    """The rows of :func:`comparison_table` as a markdown table; a run that did not finish
    shows its status (``state_limit`` ...) in the simulated columns instead of numbers."""
    head = (
        f"Operating point q0 = ({q0[0]:g}, {q0[1]:g}) rad; sign switch, K = (24, 19) N m, "
        "lambda = 4 1/s, 10 kHz; amplitudes are half the peak-to-peak, the simulated ones "
        "the mean over the cycles, with the envelope over the window (the metric's "
        "peak-to-peak / 2) in brackets.\n\n"
        "| case | joint | f DF (Hz) | f LPRS (Hz) | f sim (Hz) | sim vs LPRS "
        "| s amp. DF (rad/s) | s amp. LPRS | s amp. sim | sim vs LPRS "
        "| q amp. DF (rad) | q amp. LPRS | q amp. sim | sim vs LPRS |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n"
    )
    lines = []
    for r in rows:
        d, p, s = r["df"], r["lprs"], r["sim"]
        status = s.get("status", "finished")
        if status != "finished":  # the simulated columns say why they are empty
            word = f"*{status}*"
            lines.append(
                f"| {r['case']} | {r['joint']} | {d.frequency:.1f} | {p.frequency:.1f} | "
                f"{word} | - | {d.amplitude_s:.3g} | {p.amplitude_s:.3g} | {word} | - | "
                f"{d.amplitude_q:.3g} | {p.amplitude_q:.3g} | {word} | - |"
            )
            continue
        lines.append(
            f"| {r['case']} | {r['joint']} | {d.frequency:.1f} | {p.frequency:.1f} | "
            f"{s['frequency']:.1f} | {_rel(s['frequency'], p.frequency)} | "
            f"{d.amplitude_s:.3g} | {p.amplitude_s:.3g} | {s['amplitude_s']:.3g} "
            f"({s['max_s']:.3g}) | {_rel(s['amplitude_s'], p.amplitude_s)} | "
            f"{d.amplitude_q:.3g} | {p.amplitude_q:.3g} | {s['amplitude_q']:.3g} "
            f"({s['max_q']:.3g}) | "
            f"{_rel(s['amplitude_q'], p.amplitude_q)} |"
        )
    return head + "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """Print the comparison table (markdown) for an operating point and delays."""
    ap = argparse.ArgumentParser(prog="python -m armlab.analysis.table", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    ap.add_argument("--q0", nargs=2, type=float, default=(0.2, 0.2), metavar=("Q1", "Q2"),
                    help="operating point, rad (default 0.2 0.2)")  # fmt: skip
    ap.add_argument("--joint", type=int, choices=(1, 2), action="append",
                    help="joint(s) to measure (default both)")  # fmt: skip
    ap.add_argument("--delay-ms", type=float, nargs="+", metavar="MS",
                    help="pure transport delays instead of the built-in cases, ms "
                    "(rounded to whole control periods of 0.1 ms)")  # fmt: skip
    ap.add_argument("--first-order-ms", type=float, nargs="+", metavar="TAU",
                    help="first-order actuators of these time constants, ms (with each "
                    "--delay-ms, or none)")  # fmt: skip
    ap.add_argument("--second-order", type=float, nargs="+", metavar="WN",
                    help="second-order actuators of these natural frequencies, rad/s "
                    "(damping 0.7; with each --delay-ms, or none)")  # fmt: skip
    ap.add_argument("--coupled", action="store_true",
                    help="keep the other joint at its thesis gain")  # fmt: skip
    args = ap.parse_args(argv)
    cases: Sequence[Case] = CASES
    if args.delay_ms or args.first_order_ms or args.second_order:
        delays = []
        most = MAX_DELAY * PERIOD * 1e3
        for ms in args.delay_ms or []:
            n = round(ms * 1e-3 / PERIOD) if math.isfinite(ms) else 0
            if not (ms > 0 and 1 <= n <= MAX_DELAY):
                print(f"error: --delay-ms {ms:g}: must be at least {PERIOD * 1e3:g} ms and at "
                      f"most {most:g} ms ({MAX_DELAY} control periods of {PERIOD * 1e3:g} ms)",
                      file=sys.stderr)  # fmt: skip
                return 2
            delays.append(n)
        actuators: list[tuple[str, dict[str, Any]]] = []
        for ms in args.first_order_ms or []:
            if not ms > 0:
                print(f"error: --first-order-ms {ms!r}: must be > 0", file=sys.stderr)
                return 2
            actuators.append((f"1st order {ms:g} ms", {"model": "first_order",
                                                       "time_constant": ms * 1e-3}))  # fmt: skip
        for wn in args.second_order or []:
            if not wn > 0:
                print(f"error: --second-order {wn!r}: must be > 0", file=sys.stderr)
                return 2
            actuators.append((f"2nd order {wn:g} rad/s", {"model": "second_order",
                                                          "natural_frequency": wn,
                                                          "damping": 0.7}))  # fmt: skip
        cases = []
        for label, act in actuators or [("", {})]:
            for n in delays or [0]:
                name = " + ".join(
                    x for x in (label, f"delay {n * PERIOD * 1e3:g} ms" if n else "") if x
                )
                cases.append(Case(name or "no delay", act, n))
    joints = [j - 1 for j in (args.joint or (1, 2))]
    try:
        rows = comparison_table(cases, args.q0, joints, coupled=args.coupled)
    except ArmlabError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(markdown(rows, args.q0), end="")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
