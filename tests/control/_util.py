"""Shared helpers of the controller tests: short simulations on the thesis arm."""

from __future__ import annotations

import numpy as np

from armlab.control import make_controller
from armlab.model import TwoLinkArm
from armlab.sim import Run, SimConfig, simulate, simulate_batch

ARM = TwoLinkArm()


def sim(name, reference, disturbance=None, *, t_final=5.0, transient=2.0, plant=ARM,
        nominal=None, q0=(0.0, 0.0), qd0=(0.0, 0.0), **params):  # fmt: skip
    """``simulate`` of controller ``name`` (its defaults updated by ``params``)."""
    from armlab.disturbance import NONE

    ctrl = make_controller(name, nominal, **params)
    cfg = SimConfig(t_final=t_final, transient=transient)
    return simulate(plant, ctrl, reference, disturbance or NONE, q0=q0, qd0=qd0, config=cfg,
                    warn=False)  # fmt: skip


def final_state(ctrl, reference, *, t_final, plant=ARM, q0=None, qd0=None, disturbance=None):
    """Final controller state (n_state,) and the batch result of one run."""
    from armlab.disturbance import NONE

    q, qd, _ = reference.evaluate(np.array([0.0]))
    run = Run(
        plant=plant,
        controller=ctrl,
        reference=reference,
        disturbance=disturbance or NONE,
        q0=tuple(q[0]) if q0 is None else q0,
        qd0=tuple(qd[0]) if qd0 is None else qd0,
    )
    out = simulate_batch([run], SimConfig(t_final=t_final, transient=t_final / 2), warn=False)
    assert out.status[0] == 0, out.message(0)
    return out.final_controller_state[:, 0].copy(), out


def settling(t, e, band):
    """Per joint, the time after which ``|e| <= band`` for good (inf if never)."""
    from armlab.compare.metrics_extra import settling_time

    return settling_time(t, e, band)
