"""The batch writes of armlab.tune.records read back as Optuna's own public calls write."""

from __future__ import annotations

import optuna

from armlab.tune import driver, tune
from armlab.tune.driver import STUDY_NAME
from tests.tune.conftest import write_study


def _trials(out):
    st = optuna.load_study(study_name=STUDY_NAME, storage=f"sqlite:///{out / 'study.db'}")
    return st.get_trials()


def test_bulk_and_public_writes_give_the_same_study(tmp_path, monkeypatch):
    study = write_study(tmp_path, trials=8, batch=4)
    tune(study, tmp_path / "bulk", report=False)
    monkeypatch.setattr(driver, "bulk_available", lambda storage: False)
    tune(study, tmp_path / "public", report=False)
    a, b = _trials(tmp_path / "bulk"), _trials(tmp_path / "public")
    assert len(a) == len(b) == 8
    for x, y in zip(a, b, strict=True):
        assert (x.number, x.state, x.params, x.values) == (y.number, y.state, y.params, y.values)
        assert x.distributions == y.distributions
        assert x.user_attrs["constraints"] == y.user_attrs["constraints"]
        assert x.system_attrs["constraints"] == y.system_attrs["constraints"]
        assert x.user_attrs["worker"] == y.user_attrs["worker"]
        assert x.datetime_start is not None and x.datetime_complete >= x.datetime_start
