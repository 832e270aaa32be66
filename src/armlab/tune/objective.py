"""Objectives and constraints of a tune study: metrics per member, risk over the ensemble.

A member's value of an objective is a weighted sum of its metrics,
``v = sum_k w_k m_k`` (a metric named ``NAME_1`` / ``NAME_2`` is that joint's value, a
bare ``NAME`` combines the joints by ``joints``: max, sum or mean).  A member whose run did
not finish (diverged, left the state limits) has ``v = +inf``.  The objective is a risk
measure of the members' values:

* ``mean``: ``(1/N) sum_i v_i``;
* ``max``: ``max_i v_i``;
* ``cvar``: the conditional value at risk at level ``alpha``, the mean of the worst
  ``1 - alpha`` share of the members (Rockafellar & Uryasev 2000): with the values sorted
  in decreasing order, each member carries mass ``1/N`` until the tail mass ``1 - alpha``
  is used up, the last one fractionally, so that
  ``CVaR = VaR + (1 / ((1 - alpha) N)) sum_i max(v_i - VaR, 0)`` with ``VaR`` the
  ``alpha``-quantile (the smallest ``v`` whose share of members at or below it is at least
  ``alpha``).

A constraint's value is ``risk(metric) - below`` (feasible when <= 0), as Optuna's
``constraints_func`` takes it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

__all__ = ["cvar", "evaluate", "member_values", "risk"]


def cvar(values: Sequence[float] | np.ndarray, alpha: float) -> float:
    """Conditional value at risk: the mean of the worst ``1 - alpha`` share of ``values``.

    Parameters
    ----------
    values : (N,) array
        Losses of the ensemble members (larger is worse); ``inf`` allowed.
    alpha : float
        Level in (0, 1); ``alpha -> 0`` gives the mean, ``alpha -> 1`` the max.
    """
    v = np.sort(np.asarray(values, dtype=float).reshape(-1))[::-1]
    if v.size == 0:
        raise ValueError("cvar of no values")
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"`alpha` must be in (0, 1), got {alpha!r}")
    tail = 1.0 - alpha
    n = v.size
    # mass of each sorted member inside the tail: 1/n until the tail is used up
    used = np.arange(n) / n
    mass = np.clip(tail - used, 0.0, 1.0 / n)
    keep = mass > 0
    return float(np.sum(mass[keep] * v[keep]) / tail)


def risk(values: Sequence[float] | np.ndarray, how: str, alpha: float = 0.9) -> float:
    """``mean``, ``max`` or ``cvar`` (at ``alpha``) of ``values``."""
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        raise ValueError("risk of no values")
    if how == "mean":
        return float(np.mean(v)) if np.all(np.isfinite(v)) else math.inf
    if how == "max":
        return float(np.max(v))
    if how == "cvar":
        return cvar(v, alpha)
    raise ValueError(f"unknown risk measure {how!r}; allowed: mean, max, cvar")


def _metric(metrics: Mapping[str, np.ndarray], name: str, joints: str) -> np.ndarray:
    if name.endswith(("_1", "_2")) and name[:-2] in metrics:
        return np.asarray(metrics[name[:-2]][:, int(name[-1]) - 1], dtype=float)
    both = np.asarray(metrics[name], dtype=float)
    if joints == "max":
        return both.max(axis=1)
    if joints == "sum":
        return both.sum(axis=1)
    return both.mean(axis=1)


def member_values(metrics: Mapping[str, np.ndarray], terms: Mapping[str, float], joints: str,
                  finished: np.ndarray) -> np.ndarray:  # fmt: skip
    """Per member, ``sum_k w_k metric_k`` (``inf`` where the run did not finish).

    Parameters
    ----------
    metrics : dict of (N, 2) arrays
        The batch's metrics (:attr:`armlab.sim.BatchResult.metrics`).
    terms : dict
        Metric name -> weight.
    joints : {"max", "sum", "mean"}
        How a metric without ``_1`` / ``_2`` combines the joints.
    finished : (N,) bool
        The runs that finished.
    """
    n = np.asarray(finished).size
    total = np.zeros(n)
    for name, w in terms.items():
        total = total + w * _metric(metrics, name, joints)
    with np.errstate(invalid="ignore"):
        return np.where(np.asarray(finished, dtype=bool) & np.isfinite(total), total, math.inf)


def evaluate(study, metrics: Mapping[str, np.ndarray], finished: np.ndarray,
             groups: np.ndarray, group_names: Sequence[str | None]) -> dict:  # fmt: skip
    """Objective values, constraint values and per-member values of one trial.

    Parameters
    ----------
    study : TuneStudy
        The study (its objectives and constraints).
    metrics : dict of (N, 2) arrays
        Metrics of the trial's N members, in member order.
    finished : (N,) bool
        The members whose run finished.
    groups : (N,) int
        Ensemble group of each member.
    group_names : list
        Name of each group (None if unnamed).

    Returns
    -------
    dict
        ``values`` (one per objective), ``constraints`` (``risk - below`` per constraint,
        then the number of runs that did not finish), ``members`` (per objective, the
        members' values) and ``failed`` (runs that did not finish).
    """
    finished = np.asarray(finished, dtype=bool)

    def select(group: str | None) -> np.ndarray:
        if group is None:
            return np.ones(finished.size, dtype=bool)
        return np.asarray(groups) == list(group_names).index(group)

    values, members = [], []
    for o in study.objective_list:
        v = member_values(metrics, o.terms, o.joints, finished)
        members.append(v)
        values.append(risk(v[select(o.group)], o.risk, o.alpha))
    cons = []
    for c in study.constraints:
        v = member_values(metrics, {c.metric: 1.0}, c.joints, finished)
        cons.append(risk(v[select(c.group)], c.risk, c.alpha) - c.below)
    failed = int(np.count_nonzero(~finished))
    return {"values": values, "constraints": [*cons, float(failed)], "members": members,
            "failed": failed}  # fmt: skip
