"""The ensemble of a tune study: its members as runs, built once, shared by every trial.

Each ``[[ensemble]]`` group is a sweep study (:mod:`armlab.batch`) on its base scenario,
with the study's controller and ``[fixed]`` values set in its ``overrides``; its runs are
built once by the sweep's column builder.  A trial changes only the tuned parameters of
the members' controllers, so every trial sees the same plants, references, initial states
and disturbance seeds (common random numbers).  The held-out ensemble is the same groups
drawn with ``validation.root_seed``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from armlab.errors import ScenarioError

__all__ = ["Ensemble", "build_ensemble"]


@dataclass
class Ensemble:
    """The members of an ensemble (in group order) and how to rebuild each one.

    Attributes
    ----------
    runs : list of Run
        One run per member, with the controller of the study's defaults and ``[fixed]``.
    configs : list of SimConfig
        Time settings per member.
    group : (N,) int
        Group of each member.
    group_names : list
        Name (or None) of each group.
    plans : list of armlab.batch.Plan
        The sweep plan of each group.
    index : (N,) int
        Run index of each member in its group's plan.
    """

    runs: list[Any]
    configs: list[Any]
    group: np.ndarray
    group_names: list[str | None]
    plans: list[Any]
    index: np.ndarray

    def __len__(self) -> int:
        return len(self.runs)

    @property
    def config(self):
        """One SimConfig for all members, or the list of them."""
        first = self.configs[0]
        return first if all(c == first for c in self.configs) else list(self.configs)

    def scenario(self, member: int, params: dict[str, Any] | None = None):
        """The realised scenario of ``member``, with controller ``params`` if given."""
        plan = self.plans[int(self.group[member])]
        sc = plan.scenario(int(self.index[member]))
        if params:
            sc = sc.with_overrides({f"controller.{k}": list(v) if isinstance(v, tuple) else v
                                    for k, v in params.items()})  # fmt: skip
        return sc

    def trial_runs(self, points: list[dict[str, Any]]) -> tuple[list[Any], Any]:
        """Runs of several trials, trial after trial, and their time settings.

        ``points`` holds each trial's controller parameters; members that share a
        controller object share the trial's controller too (the engine sets it up once).
        """
        runs = []
        for params in points:
            made: dict[int, Any] = {}
            for r in self.runs:
                c = made.get(id(r.controller))
                if c is None:
                    c = made[id(r.controller)] = dataclasses.replace(r.controller, **params)
                runs.append(dataclasses.replace(r, controller=c))
        config = self.config
        configs = config if not isinstance(config, list) else config * len(points)
        return runs, configs


def build_ensemble(study, study_dir: Path, *, held_out: bool = False,
                   source: str = "tune study") -> Ensemble:  # fmt: skip
    """The training (or ``held_out``) ensemble of ``study``; ScenarioError naming the group."""
    from armlab.batch import make_plan, parse_study

    runs, configs, group, index, plans = [], [], [], [], []
    for g, entry in enumerate(study.ensemble):
        where = f"`ensemble[{g}]`" + (f" ({entry.name})" if entry.name else "")
        table = entry.sweep(
            root_seed=study.validation.root_seed if held_out else None,
            n_samples=study.validation.n_samples if held_out else None,
        )
        ctrl_keys = [k for k in table["overrides"] if k.startswith("controller.")]
        if ctrl_keys:
            raise ScenarioError(
                f"{source}: {where}: `overrides` sets {ctrl_keys[0]!r}; the controller is the "
                f"study's (`controller`, `[fixed]`, `[params]`)"
            )
        for e in (*entry.grid, *entry.random):
            bad = [p for p in e.paths if p.startswith("controller")]
            if bad:
                raise ScenarioError(f"{source}: {where}: varies {bad[0]!r}; the controller "
                                    f"is the study's")  # fmt: skip
        table["overrides"]["controller.type"] = study.controller
        for k, v in study.fixed.items():
            table["overrides"][f"controller.{k}"] = v
        sweep = parse_study(table, f"{source} {where}")
        plan = make_plan(sweep, "", study_dir / "study.toml")
        built = plan.builder().build(0, plan.n_runs)
        bad = [e for e in built.errors if e]
        if bad:
            k = next(i for i, e in enumerate(built.errors) if e)
            raise ScenarioError(f"{source}: {where}: member {k} is invalid: {bad[0]}")
        runs += built.runs
        configs += built.configs
        group += [g] * len(built.runs)
        index += list(range(plan.n_runs))
        plans.append(plan)
    return Ensemble(runs, configs, np.asarray(group, dtype=np.int64),
                    [e.name for e in study.ensemble], plans,
                    np.asarray(index, dtype=np.int64))  # fmt: skip
