"""How a run ended: the status texts shared by simulate, batches, comparisons and sweeps.

Defined once here (as SciPy's ``solve_ivp`` defines its ``status`` codes once) and used by
every layer that reports a run.  ``status`` says how the run ended; whether it met a
study's success criterion is a separate thing (a sweep's ``passed`` column).

=====  ==============  ==================================================================
code   text            meaning
=====  ==============  ==================================================================
0      ``finished``    ran to ``t_final``
1      ``diverged``    the state became non-finite (NaN or inf)
2      ``state_limit`` the state left ``sim.q_limit`` (rad) or ``sim.qd_limit`` (rad/s)
=====  ==============  ==================================================================

A run that did not finish keeps its trajectory up to the failure (:func:`armlab.sim.simulate`
cuts the recording there) and its metrics are NaN.
"""

from __future__ import annotations

from collections.abc import Sequence

FINISHED = "finished"
DIVERGED = "diverged"
STATE_LIMIT = "state_limit"

#: Loop status code -> status text (codes are those of :mod:`armlab.sim.loop`).
STATUS_TEXT: dict[int, str] = {0: FINISHED, 1: DIVERGED, 2: STATE_LIMIT}

#: Status text -> loop status code.
STATUS_CODE: dict[str, int] = {v: k for k, v in STATUS_TEXT.items()}

#: Status text -> one-line meaning (for messages, docs and listings).
STATUS_MEANING: dict[str, str] = {
    FINISHED: "ran to t_final",
    DIVERGED: "the state became non-finite (NaN or inf)",
    STATE_LIMIT: "the state left sim.q_limit / sim.qd_limit",
}


def status_text(code: int) -> str:
    """The status text of loop status ``code`` (0, 1 or 2)."""
    return STATUS_TEXT[int(code)]


def status_message(
    code: int, t_final: float, fail_time: float = float("nan"),
    fail_state: Sequence[float] = (float("nan"),) * 4,
) -> str:  # fmt: skip
    """One line saying how a run ended, e.g. ``"diverged at t = 0.012 s (...): q = [...]"``.

    Parameters
    ----------
    code : int
        Loop status code (0, 1 or 2).
    t_final : float
        Duration of the run (s).
    fail_time : float
        Time (s) at which the state was found bad (ignored when ``code`` is 0).
    fail_state : (4,) float
        q1, q2 (rad), qd1, qd2 (rad/s) at ``fail_time``.
    """
    text = status_text(code)
    if text == FINISHED:
        return f"{FINISHED}: ran to t_final = {t_final:g} s"
    q = [float(x) for x in fail_state]
    return (
        f"{text} at t = {float(fail_time):.6g} s ({STATUS_MEANING[text]}): q = [{q[0]:.6g}, "
        f"{q[1]:.6g}] rad, qd = [{q[2]:.6g}, {q[3]:.6g}] rad/s"
    )
