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
