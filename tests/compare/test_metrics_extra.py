"""Regulation metrics on hand-made signals."""

import numpy as np
import pytest

from armlab.compare import metrics_extra as mx
from armlab.errors import ParameterError
from armlab.metrics import hf_torque_share

T = np.linspace(0.0, 10.0, 10001)  # dt = 1 ms


def _pair(a, b):
    return np.stack([np.broadcast_to(a, T.shape), np.broadcast_to(b, T.shape)], axis=-1)


def test_holding_still_at_rest_and_not_when_vibrating():
    still = mx.holding_jitter(T, _pair(0.0, 0.0), _pair(3.0, 1.0), _pair(1e-4, 0.0), 5.0)
    assert still["holds_still"] and np.all(still["qd_rms"] == 0)
    assert np.all(still["torque_variation"] == 0) and np.all(still["error_band"] == 0)
    # 5 Hz vibration of amplitude 0.01 rad/s: RMS 0.00707 rad/s
    qd = _pair(0.01 * np.sin(2 * np.pi * 5 * T), 0.0)
    v = mx.holding_velocity_rms(T, qd, 5.0)
    assert v[0] == pytest.approx(0.01 / np.sqrt(2), rel=1e-3) and v[1] == 0
    # torque flipping by 0.2 N m every sample: 200 N m/s
    tau = _pair(2.0 + 0.1 * (-1.0) ** np.arange(T.size), 1.0)
    dtau = mx.holding_torque_variation(T, tau, 5.0)
    assert dtau[0] == pytest.approx(200.0, rel=1e-3)
    assert not mx.holds_still(v, dtau)
    assert not mx.holds_still([0, 0], dtau)


def test_error_band_settling_and_overshoot():
    e = _pair(np.exp(-T), 0.0)
    np.testing.assert_allclose(mx.holding_error_band(T, e, 5.0), [np.exp(-5) - np.exp(-10), 0])
    ts = mx.settling_time(T, e, 1e-2)
    assert ts[0] == pytest.approx(np.log(100), abs=2e-3) and ts[1] == 0.0
    assert mx.settling_time(T, _pair(1.0, 0.0), 0.1)[0] == np.inf
    q = _pair(1.0 - np.exp(-T) * np.cos(3 * T), 0.0)
    ov = mx.overshoot(q, (0.0, 0.0), (1.0, 0.0))
    assert 0.0 < ov[0] < 0.4 and ov[1] == 0.0
    assert mx.overshoot(-q, (0.0, 0.0), (-1.0, 0.0))[0] == pytest.approx(ov[0])


def test_stationary_reference():
    zero = _pair(0.0, 0.0)
    assert mx.is_stationary(T, zero, zero, 1.0)
    moving = _pair(np.where(T < 3.0, 1.0, 0.0), 0.0)
    assert not mx.is_stationary(T, moving, zero, 1.0)
    assert mx.is_stationary(T, moving, zero, 3.0)


def test_windowed_chattering_ignores_the_start_and_matches_the_full_definition():
    tau = _pair(5.0 + np.sin(2 * np.pi * 100 * T), 5.0 + np.sin(2 * np.pi * 0.5 * T))
    w = mx.windowed_chattering(T, tau, 0.0)
    np.testing.assert_allclose(w["hf_share"], hf_torque_share(T, tau), rtol=1e-12)
    late = mx.windowed_chattering(T, tau, 5.0)
    # 100 Hz part: 0.5 / (25 + 0.5) of the power; the slow joint ~0
    assert late["hf_share"][0] == pytest.approx(0.5 / 25.5, rel=0.02)
    assert late["hf_share"][1] < 1e-3


def test_validation():
    with pytest.raises(ParameterError, match="qd"):
        mx.holding_velocity_rms(T, np.zeros((3, 2)))
    with pytest.raises(ParameterError, match="t_from"):
        mx.holding_velocity_rms(T, _pair(0.0, 0.0), 20.0)
    with pytest.raises(ParameterError, match="band"):
        mx.settling_time(T, _pair(0.0, 0.0), 0.0)
