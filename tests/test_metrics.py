"""Metrics on hand-made signals with closed forms."""

from __future__ import annotations

import numpy as np
import pytest

from armlab import metrics as m

DT = 1e-3
N = 10_000  # t = 0 .. 9.999 s, covers [0, 10) under the zero-order hold
T = np.arange(N) * DT


def const(a: float, b: float) -> np.ndarray:
    return np.column_stack([np.full(N, a), np.full(N, b)])


def test_constant_error():
    e = const(0.1, -0.2)
    np.testing.assert_allclose(m.rms_error(T, e), [0.1, 0.2])
    np.testing.assert_allclose(m.max_error(T, e), [0.1, 0.2])
    np.testing.assert_allclose(m.rms_error(T, e, t_from=5.0), [0.1, 0.2])
    np.testing.assert_allclose(m.iae(T, e), [0.1 * 10.0, 0.2 * 10.0], rtol=1e-12)


def test_itae_of_constant():
    # sum_k k dt |c| dt = |c| dt^2 N (N - 1) / 2, -> |c| T^2 / 2 as dt -> 0
    e = const(0.5, -2.0)
    expected = np.array([0.5, 2.0]) * DT**2 * N * (N - 1) / 2
    np.testing.assert_allclose(m.itae(T, e), expected, rtol=1e-12)
    np.testing.assert_allclose(m.itae(T, e), np.array([0.5, 2.0]) * 50.0, rtol=1e-3)


def test_sine_rms_and_max():
    a1, a2 = 0.3, 0.05
    w = 2 * np.pi * 1.0  # integer number of periods over 10 s
    e = np.column_stack([a1 * np.sin(w * T), a2 * np.cos(w * T)])
    np.testing.assert_allclose(m.rms_error(T, e), [a1 / np.sqrt(2), a2 / np.sqrt(2)], rtol=1e-9)
    np.testing.assert_allclose(m.max_error(T, e), [a1, a2], rtol=1e-6)
    # IAE of |A sin| over whole periods: 2 A T / pi
    np.testing.assert_allclose(m.iae(T, e), [2 * a1 * 10 / np.pi, 2 * a2 * 10 / np.pi], rtol=1e-4)


def test_window_after_transient():
    e = np.zeros((N, 2))
    e[T < 5.0, 0] = 1.0  # decayed transient
    e[:, 1] = 0.01
    np.testing.assert_allclose(m.max_error(T, e, t_from=5.0), [0.0, 0.01])
    np.testing.assert_allclose(m.rms_error(T, e, t_from=5.0), [0.0, 0.01])
    np.testing.assert_allclose(m.max_error(T, e), [1.0, 0.01])
    assert np.isnan(m.rms_error(T, e, t_from=20.0)).all()


def test_energy_and_peak():
    tau = const(3.0, -4.0)
    np.testing.assert_allclose(m.control_energy(T, tau), [90.0, 160.0], rtol=1e-12)
    np.testing.assert_allclose(m.peak_torque(tau), [3.0, 4.0])


def test_total_variation_of_square_wave():
    # square wave of amplitude A, period 1 s: 2 jumps of 2A per second
    amp = 5.0
    sq = np.where((T % 1.0) < 0.5, amp, -amp)
    tau = np.column_stack([sq, np.full(N, 7.0)])
    jumps = np.count_nonzero(np.diff(sq))
    assert jumps == 19
    rate = m.torque_variation_rate(T, tau)
    np.testing.assert_allclose(rate, [jumps * 2 * amp / T[-1], 0.0], rtol=1e-12)
    np.testing.assert_allclose(rate[0], 4 * amp, rtol=0.06)


def test_hf_share_bounds():
    low = np.sin(2 * np.pi * 1.0 * T)
    high = np.sin(2 * np.pi * 100.0 * T)
    tau = np.column_stack([low, high])
    share = m.hf_torque_share(T, tau, f_cut=10.0)
    assert 0.0 <= share[0] < 1e-4
    assert 0.95 < share[1] <= 1.0 + 1e-9
    # identically zero torque -> 0
    np.testing.assert_array_equal(m.hf_torque_share(T, np.zeros((N, 2))), [0.0, 0.0])
    # matches an explicit causal filter from zero state
    from scipy import signal

    sos = signal.butter(4, 10.0, btype="highpass", fs=1 / DT, output="sos")
    y = signal.sosfilt(sos, low)
    np.testing.assert_allclose(share[0], np.sum(y**2) / np.sum(low**2), rtol=1e-12)


def test_hf_share_rejects_cutoff_above_nyquist():
    with pytest.raises(ValueError, match="f_cut"):
        m.hf_torque_share(T, np.ones((N, 2)), f_cut=600.0)


def test_reaching_time():
    t = np.arange(10) * 0.1
    s = np.zeros((10, 2))
    s[:, 0] = [1.0, 0.5, -0.3, 0.05, -0.2, 0.08, 0.0, -0.05, 0.02, 0.01]
    # joint 1, phi 0.1: last outside sample is index 4 -> reaches at t[5]
    s[:, 1] = 0.05  # always inside
    np.testing.assert_allclose(m.reaching_time(t, s, np.array([0.1, 0.1])), [0.5, 0.0])
    # last sample outside -> never settles
    s2 = s.copy()
    s2[-1, 0] = 0.5
    out = m.reaching_time(t, s2, 0.1)
    assert np.isnan(out[0]) and out[1] == 0.0
    # controllers without a sliding variable
    assert np.isnan(m.reaching_time(t, np.full((10, 2), np.nan), 0.1)).all()


def test_summarize_and_flatten():
    e = const(0.1, 0.2)
    tau = const(1.0, 2.0)
    s = np.full((N, 2), np.nan)
    out = m.summarize(T, e, tau, s, np.array([0.1, 0.1]), transient=5.0)
    assert set(out) == set(m.METRIC_UNITS)
    for v in out.values():
        assert v.shape == (2,)
    np.testing.assert_allclose(out["rms_error_after"], [0.1, 0.2])
    np.testing.assert_allclose(out["torque_variation"], [0.0, 0.0])
    flat = m.flatten(out)
    assert len(flat) == 2 * len(out)
    assert flat["rms_error_after_1"] == pytest.approx(0.1)
    assert flat["rms_error_after_2"] == pytest.approx(0.2)
    assert all(isinstance(v, float) for v in flat.values())
    assert list(flat)[:2] == ["rms_error_1", "rms_error_2"]


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: m.rms_error(T, np.zeros((N, 3))), "`e`"),
        (lambda: m.rms_error(T, np.zeros(N)), "`e`"),
        (lambda: m.iae(T[:-1], np.zeros((N, 2))), "`e`"),
        (lambda: m.control_energy(T, np.zeros((N + 1, 2))), "`tau`"),
        (lambda: m.torque_variation_rate(T.reshape(-1, 2), np.zeros((N, 2))), "`t`"),
        (lambda: m.reaching_time(T, np.zeros((N, 1)), 0.1), "`s`"),
        (lambda: m.reaching_time(T, np.zeros((N, 2)), [0.1, 0.1, 0.1]), "`phi`"),
        (lambda: m.reaching_time(T, np.zeros((N, 2)), -1.0), "`phi`"),
        (lambda: m.peak_torque(np.zeros((N, 3))), "`tau`"),
        (lambda: m.summarize(T, np.zeros((N, 2)), np.zeros((N, 2)), np.zeros((5, 2)), 0.1), "`s`"),
    ],
)
def test_shape_errors(call, name):
    with pytest.raises(ValueError, match=name):
        call()


def test_time_must_increase_and_be_uniform():
    t_bad = T.copy()
    t_bad[10] = t_bad[9]
    with pytest.raises(ValueError, match="`t`.*increasing"):
        m.iae(t_bad, np.zeros((N, 2)))
    t_jit = T.copy()
    t_jit[10] += 0.3 * DT
    with pytest.raises(ValueError, match="`t`.*uniform"):
        m.iae(t_jit, np.zeros((N, 2)))
    with pytest.raises(ValueError, match="`t`"):
        m.iae(np.array([0.0]), np.zeros((1, 2)))
