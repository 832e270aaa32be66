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
"""

from __future__ import annotations

FINISHED = "finished"
DIVERGED = "diverged"
STATE_LIMIT = "state_limit"

#: Loop status code -> status text (codes are those of :mod:`armlab.sim.loop`).
STATUS_TEXT: dict[int, str] = {0: FINISHED, 1: DIVERGED, 2: STATE_LIMIT}

#: Status text -> one-line meaning (for messages, docs and listings).
STATUS_MEANING: dict[str, str] = {
    FINISHED: "ran to t_final",
    DIVERGED: "the state became non-finite (NaN or inf)",
    STATE_LIMIT: "the state left sim.q_limit / sim.qd_limit",
}


def status_text(code: int) -> str:
    """The status text of loop status ``code`` (0, 1 or 2)."""
    return STATUS_TEXT[int(code)]
