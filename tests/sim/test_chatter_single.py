"""The single run's chattering metrics: of every sample whatever ``record_every``, the
angle's from the tracking error (as the chattering study), ``summary()`` on the run's own
transient, and a stated null when the full recording does not fit the memory budget."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from armlab import metrics as m
from armlab.cli.app import metrics_document
from armlab.metrics import CHATTER_METRICS, CHATTER_WORK_BYTES, METRIC_UNITS
from armlab.scenarios import load_scenario
from armlab.sim import simulate_batch
from armlab.sim.engine import _need

#: smc with sign (the suite's default law), 3 s with a 1 s transient: a 2 s window.
SHORT = {"sim.t_final": 3.0, "sim.transient": 1.0}


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("thesis_slow_sign").with_overrides(SHORT)


@pytest.fixture(scope="module")
def full(scenario):
    return scenario.simulate(warn=False, record_every=1)


def _arrays(res):
    return {
        f.name: getattr(res, f.name)
        for f in dataclasses.fields(res)
        if isinstance(getattr(res, f.name), np.ndarray)
    }


def test_thinned_run_has_the_chattering_metrics_of_every_sample(scenario, full):
    thin = scenario.simulate(warn=False, record_every=10)
    # the chattering metrics, computed here from the full-rate arrays
    ref = m.chattering(full.t, full.q, full.s, 1.0, q_ref=full.q_ref)
    for name in CHATTER_METRICS:
        assert name in METRIC_UNITS
        np.testing.assert_allclose(full.metrics[name], ref[name], rtol=1e-12, err_msg=name)
    assert set(thin.metrics) == set(full.metrics) >= set(CHATTER_METRICS)
    for name, v in full.metrics.items():
        assert np.array_equal(thin.metrics[name], v), name
    # the sign switch chatters: a finite frequency above the cut-off
    assert np.all(full.metrics["chatter_frequency"] > 10.0)
    assert np.all(full.metrics["s_chatter_pp"] > 0)
    # the thinned series are the full one's every 10th sample, in compact copies
    for name, a in _arrays(full).items():
        b = getattr(thin, name)
        assert np.array_equal(b, a[::10], equal_nan=True), name
        held = b if b.base is None else b.base
        assert held.size <= 16 * thin.t.size, name  # not a view of the full recording
    assert thin.info["record_every"] == 10 and "chatter_note" not in thin.info
    assert thin.thinned(50).metrics is thin.metrics
    doc = metrics_document(thin)
    for name in CHATTER_METRICS:
        assert doc["metrics"][name] == pytest.approx(list(full.metrics[name]), rel=1e-15)
        assert doc["units"][name] == METRIC_UNITS[name]


def test_summary_uses_the_runs_own_transient(full):
    assert full.info["transient"] == 1.0
    s = full.summary()
    for name, v in full.metrics.items():  # the loop's accumulation, the same window
        np.testing.assert_allclose(s[name], v, rtol=1e-9, atol=1e-12, err_msg=name)
    late = full.summary(transient=2.0)
    np.testing.assert_array_equal(late["max_error_after"], m.max_error(full.t, full.error, 2.0))
    assert np.all(late["max_error_after"] <= s["max_error_after"])


def test_single_run_and_chattering_study_give_the_same_numbers():
    # the audit's case (i11 item 4): a boundary layer, no chattering, a 0.3 rad slow swing
    sc = load_scenario("thesis_slow_sat").with_overrides(
        {"sim.t_final": 2.5, "sim.transient": 0.5, "initial.q": [0.5, 0.2]}
    )
    one = sc.simulate(warn=False, record_every=7)
    config = sc.sim_config()
    batch = simulate_batch([sc.to_run()], config, record_stride=1, warn=False)
    q_ref = batch.reference_table[batch.reference_index][:, :, 0:2].transpose(1, 2, 0)
    study = m.chattering_batch(batch.t, batch.trajectories, config.transient,
                               config.hf_cutoff, q_ref=q_ref)  # fmt: skip
    for name in CHATTER_METRICS:
        np.testing.assert_allclose(one.metrics[name], study[name][0], rtol=1e-12, err_msg=name)
    # the angle itself would carry the filter's edge transient of the slow swing
    angle = m.chattering(batch.t, batch.trajectories[0:2, :, 0].T,
                         batch.trajectories[10:12, :, 0].T, config.transient)  # fmt: skip
    assert np.all(angle["q_chatter_pp"] > 10 * one.metrics["q_chatter_pp"])


def test_chattering_metrics_are_null_with_a_note_when_the_recording_does_not_fit(scenario, full):
    config, run = scenario.sim_config(), scenario.to_run()
    n = config.n_ctrl + 1
    thin_need, _ = _need([run], config, config.n_ctrl // 10 + 1)
    full_need, _ = _need([run], config, n)
    full_need += CHATTER_WORK_BYTES * (n - int(round(config.transient * config.control_rate)))
    limit = 0.5 * (thin_need + full_need)
    res = scenario.simulate(warn=False, record_every=10, memory_limit=limit)
    assert res.success and res.t.size == config.n_ctrl // 10 + 1
    assert np.array_equal(res.q, full.q[::10])
    for name, v in full.metrics.items():
        if name in CHATTER_METRICS:
            assert np.isnan(res.metrics[name]).all(), name
        else:
            assert np.array_equal(res.metrics[name], v), name
    note = res.info["chatter_note"]
    assert "not computed" in note and "memory_limit" in note and "s_chatter_pp" in note
    doc = metrics_document(res)
    assert note in doc["note"] and doc["metrics"]["q_chatter_pp"] == [None, None]
    # every sample asked for: recorded (it fits), but the filter's work does not
    every = scenario.simulate(warn=False, memory_limit=limit)
    assert every.t.size == n and "chatter_note" in every.info
    assert np.isnan(every.metrics["chatter_frequency"]).all()
    assert "chatter_note" not in scenario.simulate(warn=False, memory_limit=2 * limit).info
