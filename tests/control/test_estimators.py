"""Estimation-based controllers: their estimate follows the applied disturbance.

On thesis disturbance set 2 (10 s, 10 kHz, exact nominal model), RMS of
``estimate - disturbance`` after 1 s, measured (N m): smc_pe (0.0003, 0.0006),
tdc (0.0003, 0.0006), ude (0.071, 0.144), ndob_ct (0.081, 0.029).  The laws see only the
sampled q, qd and their own past samples.
"""

import numpy as np
import pytest

from armlab.disturbance import THESIS_SET_2
from armlab.model import TwoLinkArm
from armlab.trajectory import THESIS_SLOW

from ._util import sim

BOUND = {"smc_pe": 0.01, "tdc": 0.01, "ude": 0.3, "ndob_ct": 0.3}


@pytest.mark.parametrize("name", sorted(BOUND))
def test_estimate_follows_the_disturbance(name):
    r = sim(name, THESIS_SLOW, THESIS_SET_2, t_final=10.0, transient=5.0)
    late = r.t >= 1.0
    rms = np.sqrt(np.mean((r.estimate[late] - r.disturbance[late]) ** 2, axis=0))
    assert np.all(rms < BOUND[name]), rms
    assert np.all(rms < 1.0)
    assert r.estimate[0].tolist() == [0.0, 0.0]  # no past sample yet: no estimate
    assert np.all(r.metrics["rms_error_after"] < 5e-4)


@pytest.mark.parametrize("name", sorted(BOUND))
def test_estimate_includes_the_model_error(name):
    # plant heavier than the nominal model, no external torque: the estimate is the
    # lumped model error, and tracking stays tight
    r = sim(name, THESIS_SLOW, plant=TwoLinkArm(m1=1.2), t_final=6.0, transient=3.0)
    late = r.t >= 3.0
    assert np.abs(r.estimate[late]).max() > 1.0
    assert np.all(r.metrics["rms_error_after"] < 1e-3)


def _saturating(name, limit):
    from armlab.control import make_controller
    from armlab.sim import SimConfig, simulate

    return simulate(TwoLinkArm(), make_controller(name), THESIS_SLOW, THESIS_SET_2,
                    torque_limit=limit, config=SimConfig(t_final=4.0, transient=2.0),
                    warn=False)  # fmt: skip


@pytest.mark.parametrize("name", ["smc_pe", "tdc"])
def test_estimate_under_a_saturating_torque_limit(name):
    """With a torque limit that saturates, the estimators use the applied torque
    (``c.tau_applied``): saturation is not taken for a disturbance.  The estimate then
    tracks the disturbance as closely while saturated as without a limit (a law that used
    its own command would be off by the clipped part, here up to ~15 N m)."""
    free = _saturating(name, (np.inf, np.inf))
    limit = np.array([22.0, 8.0])
    sat = _saturating(name, tuple(limit))
    clipped = np.abs(sat.tau) >= limit - 1e-12
    assert clipped.sum(axis=0).min() > 20  # it does saturate, on both joints
    assert (np.abs(free.tau).max(axis=0) > limit + 5.0).all()  # by several N m
    late = sat.t >= 0.01
    err_free = np.abs(free.estimate[late] - free.disturbance[late]).max(axis=0)
    err_sat = np.abs(sat.estimate[late] - sat.disturbance[late])
    on = clipped[late]
    for j in range(2):
        # while clipped, the error stays within the free run's worst error (+ 0.05 N m)
        assert err_sat[on[:, j], j].max() < err_free[j] + 0.05, (j, err_sat[on[:, j], j].max())
