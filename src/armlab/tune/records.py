"""Writing a batch of trials to the RDB storage in one transaction.

Optuna's public storage calls write one trial attribute per transaction and check every
parameter's distribution against earlier trials: about 35 ms per new trial and 16 ms per
told trial on the 2-core development machine, as long as the compiled loop takes for a
trial of 64 runs.  Here a batch's new trials (RUNNING, with their parameters and user
attributes) are one transaction, and so are their results (values, attributes, state),
through Optuna's own table models (``optuna.storages._rdb.models``), so that Optuna reads
them back as it reads its own.  Where those models are not as expected (another Optuna
version), :func:`bulk_available` is False and the driver uses the public calls instead.
"""

from __future__ import annotations

import datetime
import json
from collections.abc import Sequence
from typing import Any

__all__ = ["bulk_available", "complete_trials", "count_states", "create_running"]


def _models():
    from optuna.storages._rdb import models

    return models


def bulk_available(storage: Any) -> bool:
    """Whether the raw RDB storage's table models are the ones this module writes."""
    try:
        m = _models()
        needed = {
            m.TrialModel: ("trial_id", "number", "study_id", "state"),
            m.TrialParamModel: ("trial_id", "param_name", "param_value", "distribution_json"),
            m.TrialValueModel: ("trial_id", "objective", "value", "value_type"),
            m.TrialUserAttributeModel: ("trial_id", "key", "value_json"),
            m.TrialSystemAttributeModel: ("trial_id", "key", "value_json"),
        }
        ok = all(hasattr(cls, c) for cls, cols in needed.items() for c in cols)
        return ok and hasattr(m.TrialValueModel, "value_to_stored_repr") and hasattr(
            storage, "scoped_session"
        )
    except (ImportError, AttributeError):
        return False


def create_running(storage: Any, study_id: int, points: Sequence[dict[str, Any]],
                   distributions: dict[str, Any],
                   user_attrs: dict[str, Any]) -> list[int]:  # fmt: skip
    """Insert one RUNNING trial per point (its parameters and ``user_attrs``); returns the
    trial ids.  Call it under the study's ask lock (trial numbers are counted here)."""
    from optuna.distributions import distribution_to_json
    from optuna.trial import TrialState
    from sqlalchemy import func

    m = _models()
    dist_json = {k: distribution_to_json(d) for k, d in distributions.items()}
    attrs = {k: json.dumps(v) for k, v in user_attrs.items()}
    session = storage.scoped_session()
    try:
        number = session.query(func.count(m.TrialModel.trial_id)).filter(
            m.TrialModel.study_id == study_id
        ).scalar()
        trials = []
        now = datetime.datetime.now()
        for k in range(len(points)):
            t = m.TrialModel(study_id=study_id, number=number + k, state=TrialState.RUNNING)
            t.datetime_start = now
            trials.append(t)
        session.add_all(trials)
        session.flush()
        rows: list[Any] = []
        for t, p in zip(trials, points, strict=True):
            for name, d in distributions.items():
                rows.append(m.TrialParamModel(trial_id=t.trial_id, param_name=name,
                                              param_value=d.to_internal_repr(p[name]),
                                              distribution_json=dist_json[name]))  # fmt: skip
            for key, v in attrs.items():
                rows.append(m.TrialUserAttributeModel(trial_id=t.trial_id, key=key,
                                                      value_json=v))  # fmt: skip
        session.add_all(rows)
        ids = [int(t.trial_id) for t in trials]
        session.commit()
        return ids
    except BaseException:
        session.rollback()
        raise
    finally:
        session.close()


def complete_trials(storage: Any, results: Sequence[tuple[int, Sequence[float], dict, dict]]
                    ) -> None:  # fmt: skip
    """Store ``(trial_id, values, user_attrs, system_attrs)`` of RUNNING trials and mark
    them COMPLETE, in one transaction."""
    from optuna.trial import TrialState

    m = _models()
    session = storage.scoped_session()
    try:
        now = datetime.datetime.now()
        ids = [tid for tid, *_ in results]
        trials = {t.trial_id: t for t in session.query(m.TrialModel).filter(
            m.TrialModel.trial_id.in_(ids)).all()}  # fmt: skip
        rows: list[Any] = []
        for tid, values, user, system in results:
            t = trials[tid]
            if t.state != TrialState.RUNNING:
                raise RuntimeError(f"trial {t.number} is {t.state.name}, not RUNNING")
            for k, v in enumerate(values):
                stored, kind = m.TrialValueModel.value_to_stored_repr(float(v))
                rows.append(m.TrialValueModel(trial_id=tid, objective=k, value=stored,
                                              value_type=kind))  # fmt: skip
            for key, v in user.items():
                rows.append(m.TrialUserAttributeModel(trial_id=tid, key=key,
                                                      value_json=json.dumps(v)))  # fmt: skip
            for key, v in system.items():
                rows.append(m.TrialSystemAttributeModel(trial_id=tid, key=key,
                                                        value_json=json.dumps(v)))  # fmt: skip
            t.state = TrialState.COMPLETE
            t.datetime_complete = now
        session.add_all(rows)
        session.commit()
    except BaseException:
        session.rollback()
        raise
    finally:
        session.close()


def count_states(storage: Any, study_id: int) -> dict[Any, int]:
    """``{TrialState: number of trials}`` of the study, in one query."""
    from sqlalchemy import func

    m = _models()
    session = storage.scoped_session()
    try:
        rows = session.query(m.TrialModel.state, func.count(m.TrialModel.trial_id)).filter(
            m.TrialModel.study_id == study_id).group_by(m.TrialModel.state).all()  # fmt: skip
        return {state: int(n) for state, n in rows}
    finally:
        session.close()
