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


# --------------------------------------------------------------------------- chattering

FS_CH = 10_000.0  # Hz, the thesis control rate
T_CH = np.arange(int(6.0 * FS_CH)) / FS_CH  # 6 s


def _trend(t: np.ndarray) -> np.ndarray:
    # slow motion to be removed: a 0.5 Hz swing of 1 rad and a ramp of 0.3 rad/s
    return np.sin(2 * np.pi * 0.5 * t) + 0.3 * t


def test_chattering_of_sine_on_slow_trend():
    amp, f0 = np.array([0.02, 0.005]), np.array([47.3, 131.0])  # not on a Welch bin
    x = amp * np.sin(2 * np.pi * f0 * T_CH[:, None] + 0.4) + _trend(T_CH)[:, None]
    # peak-to-peak 2A: filter gain 1 - (f_cut/f)^8 / 2 >= 1 - 1e-5 at 47 Hz, sampling of
    # the crest loses at most A (1 - cos(pi f / fs)) ~ 1e-3 A
    np.testing.assert_allclose(m.peak_to_peak(T_CH, x, t_from=1.0), 2 * amp, rtol=2e-3)
    np.testing.assert_allclose(m.dominant_frequency(T_CH, x, t_from=1.0), f0, atol=0.05)
    # averaged power A^2 / 2 (Perez-Ventura & Fridman 2019); 4.6 s window, not whole periods
    np.testing.assert_allclose(m.chattering_index(T_CH, x, t_from=1.0), amp**2 / 2, rtol=3e-3)
    # the trend alone has no chattering
    slow = np.column_stack([_trend(T_CH), 2 * _trend(T_CH)])
    assert np.all(m.peak_to_peak(T_CH, slow, t_from=1.0) < 1e-4 * 2 * amp)


def test_chattering_of_triangle_wave():
    # triangle of amplitude A at 40 Hz: peak-to-peak 2 A, mean square A^2 / 3; its
    # harmonics (odd, 1/k^2) lie above f_cut and pass the filter
    amp, f0 = 0.01, 40.0
    ph = (T_CH * f0) % 1.0
    tri = amp * (4 * np.abs(ph - 0.5) - 1)
    x = np.column_stack([tri + _trend(T_CH), tri])
    np.testing.assert_allclose(m.peak_to_peak(T_CH, x, 1.0), 2 * amp, rtol=3e-3)
    np.testing.assert_allclose(m.chattering_index(T_CH, x, 1.0), amp**2 / 3, rtol=3e-3)
    np.testing.assert_allclose(m.dominant_frequency(T_CH, x, 1.0), f0, atol=0.05)


def test_chattering_window_ignores_transient():
    x = 0.01 * np.sin(2 * np.pi * 60.0 * T_CH)
    big = np.where(T_CH < 1.0, 5.0 * np.sin(2 * np.pi * 60.0 * T_CH), x)
    out = m.chattering(T_CH, np.column_stack([big, x]), np.column_stack([x, big]), t_from=1.5)
    np.testing.assert_allclose(out["q_chatter_pp"], [0.02, 0.02], rtol=2e-3)
    np.testing.assert_allclose(out["s_chatter_pp"], [0.02, 0.02], rtol=2e-3)
    np.testing.assert_allclose(out["chatter_frequency"], [60.0, 60.0], atol=0.05)
    np.testing.assert_allclose(out["chatter_power"], [0.01**2 / 2] * 2, rtol=3e-3)
    assert set(out) == set(m.CHATTER_METRICS) <= set(m.METRIC_UNITS)


def test_chattering_without_sliding_variable_and_constant():
    q = np.column_stack([np.full(T_CH.size, 0.2), 0.01 * np.sin(2 * np.pi * 50 * T_CH)])
    out = m.chattering(T_CH, q, np.full((T_CH.size, 2), np.nan), t_from=1.0)
    assert np.isnan(out["s_chatter_pp"]).all() and np.isnan(out["chatter_frequency"]).all()
    assert out["q_chatter_pp"][0] == pytest.approx(0.0, abs=1e-12)
    assert out["q_chatter_pp"][1] == pytest.approx(0.02, rel=2e-3)
    # a window beyond the run: NaN
    assert np.isnan(m.peak_to_peak(T_CH, q, t_from=10.0)).all()
    assert np.isnan(m.dominant_frequency(T_CH, np.zeros((T_CH.size, 2)), 1.0)).all()


def test_chattering_batch_equals_single_runs():
    rng = np.random.default_rng(3)
    n_runs = 3
    rec = np.zeros((16, T_CH.size, n_runs))
    for k in range(n_runs):
        f = 30.0 + 25.0 * k
        rec[0, :, k] = 0.2 + 1e-3 * (k + 1) * np.sin(2 * np.pi * f * T_CH)
        rec[1, :, k] = _trend(T_CH) + 2e-3 * np.sin(2 * np.pi * 1.7 * f * T_CH)
        rec[10, :, k] = 0.05 * np.sign(np.sin(2 * np.pi * f * T_CH)) + _trend(T_CH)
        rec[11, :, k] = rng.normal(0.0, 0.01, T_CH.size)
    batch = m.chattering_batch(T_CH, rec, t_from=1.0)
    for k in range(n_runs):
        one = m.chattering(T_CH, rec[0:2, :, k].T, rec[10:12, :, k].T, t_from=1.0)
        for name in m.CHATTER_METRICS:
            np.testing.assert_allclose(batch[name][k], one[name], rtol=1e-12, err_msg=name)
    # a square wave of amplitude 0.05: fundamental at f
    np.testing.assert_allclose(batch["chatter_frequency"][:, 0], [30.0, 55.0, 80.0], atol=0.05)


def test_chattering_rejects_bad_input():
    x = np.zeros((T_CH.size, 2))
    with pytest.raises(ValueError, match="f_cut"):
        m.peak_to_peak(T_CH, x, f_cut=6000.0)
    with pytest.raises(ValueError, match="`trajectories`"):
        m.chattering_batch(T_CH, np.zeros((16, 10, 2)))
    with pytest.raises(ValueError, match="`q`"):
        m.chattering(T_CH, np.zeros((5, 2)), x)


@pytest.mark.parametrize("amp", [0.0, 1e-9])
def test_angle_chattering_from_tracking_error_drops_the_slow_motion(amp):
    # the thesis's slow reference (eqs. 6.1-6.2) tracked exactly, plus a 200 Hz oscillation
    # of amplitude `amp`: the tracking error's fast part is that oscillation alone, while
    # the angle's carries the filter's edge transient of the 0.3-0.4 rad swing
    t = T_CH[: int(2.5 * FS_CH)]
    ref = np.column_stack([0.2 + 0.3 * np.cos(t), 0.2 - 0.4 * np.sin(t)])
    q = ref + amp * np.sin(2 * np.pi * 200.0 * t)[:, None]
    s = np.zeros_like(q)
    err = m.chattering(t, q, s, 0.5, q_ref=ref)["q_chatter_pp"]
    ang = m.chattering(t, q, s, 0.5)["q_chatter_pp"]
    if amp == 0.0:
        assert np.all(err < 1e-12)
    else:
        np.testing.assert_allclose(err, 2 * amp, rtol=2e-3)
    assert np.all(np.abs(ang - 2 * amp) > 10 * np.abs(err - 2 * amp))  # the edge transient
    with pytest.raises(ValueError, match="`q_ref`"):
        m.chattering(t, q, s, 0.5, q_ref=ref[:-1])
