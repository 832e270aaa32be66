"""The study file of ``armlab tune`` (see ``docs/tuning.md``), validated with pydantic.

A tune study names a controller, which of its declared parameters to search (bounds and
scale from the declaration, overridable), a training ensemble of scenarios (groups, each a
base scenario with sweep-style ``overrides`` / ``[[grid]]`` / ``[[random]]`` entries, see
``docs/sweeps.md``), the objective(s) and the constraints.  Every table rejects unknown
keys; every error is one :class:`~armlab.errors.ScenarioError` naming the key path, the
value and what is allowed, raised before anything runs or is written.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from armlab.batch.study import (
    GridAxis,
    RandomVar,
    check_metric_name,
    did_you_mean,
    read_toml,
    validation_message,
)
from armlab.errors import ScenarioError

__all__ = [
    "Constraint",
    "EnsembleGroup",
    "Objective",
    "ParamChoice",
    "SAMPLERS",
    "TuneStudy",
    "Validation",
    "load_tune_study",
    "parse_tune_study",
]

#: Samplers of ``sampler`` (Optuna's): TPE, CMA-ES (package ``cmaes``), NSGA-II, random.
SAMPLERS = ("tpe", "cmaes", "nsga2", "random")
#: Risk measures of an objective or a constraint over the ensemble members.
RISKS = ("mean", "max", "cvar")
#: How a metric given without ``_1`` / ``_2`` combines the two joints.
JOINTS = ("max", "sum", "mean")


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ParamChoice(_Model):
    """How one declared parameter is searched (a ``[params]`` entry; ``{}`` = declared)."""

    low: float | None = Field(None, description="lower search bound (default: declared)")
    high: float | None = Field(None, description="upper search bound (default: declared)")
    scale: Literal["linear", "log"] | None = Field(None, description="default: declared")
    tie: bool = Field(False, description="one value for every joint of a per-joint parameter")
    choices: list[str | bool] | None = Field(
        None, description="values searched of a choice parameter (default: all declared)"
    )


class Measure(_Model):
    """A risk measure over the ensemble of a weighted sum of metrics (per member)."""

    risk: Literal["mean", "max", "cvar"] = "mean"
    alpha: float = Field(0.9, gt=0.0, lt=1.0, description="CVaR level: mean of the worst 1-alpha")
    joints: Literal["max", "sum", "mean"] = "max"
    group: str | None = Field(None, description="only the members of this ensemble group")


class Objective(Measure):
    """One objective: ``risk`` over the members of ``sum_k w_k metric_k`` (minimised)."""

    name: str | None = None
    terms: dict[str, float] = Field(description="metric -> weight (metric_1 / _2: one joint)")

    @model_validator(mode="after")
    def _check(self) -> Objective:
        if not self.terms:
            raise ValueError("`terms` must name at least one metric")
        for m, w in self.terms.items():
            check_metric_name(m)
            if not math.isfinite(w):
                raise ValueError(f"`terms.{m}` must be a finite weight, got {w}")
        return self

    @property
    def label(self) -> str:
        if self.name:
            return self.name
        return " + ".join(m if w == 1 else f"{w:g} {m}" for m, w in self.terms.items())


class Constraint(Measure):
    """A bound on a metric: ``risk`` over the members of ``metric`` must be <= ``below``."""

    metric: str
    below: float
    risk: Literal["mean", "max", "cvar"] = "max"

    @model_validator(mode="after")
    def _check(self) -> Constraint:
        check_metric_name(self.metric)
        if not math.isfinite(self.below):
            raise ValueError(f"`below` must be a finite bound, got {self.below}")
        return self

    @property
    def label(self) -> str:
        where = f" ({self.group})" if self.group else ""
        return f"{self.risk} {self.metric}{where} <= {self.below:g}"


class EnsembleGroup(_Model):
    """One group of ensemble members: a base scenario and sweep-style variations."""

    name: str | None = None
    base: str = Field(description="built-in scenario or scenario file (relative to the study)")
    root_seed: int = Field(0, ge=0, lt=2**63)
    n_samples: int = Field(1, ge=1, le=100_000)
    overrides: dict[str, Any] = Field(default_factory=dict)
    grid: list[GridAxis] = Field(default_factory=list)
    random: list[RandomVar] = Field(default_factory=list)

    def sweep(self, root_seed: int | None = None, n_samples: int | None = None) -> dict:
        """The group as a sweep study table (:mod:`armlab.batch.study`)."""
        return {
            "base": self.base,
            "root_seed": self.root_seed if root_seed is None else root_seed,
            "n_samples": self.n_samples if n_samples is None else n_samples,
            "overrides": dict(self.overrides),
            "grid": [g.model_dump(exclude_none=True) for g in self.grid],
            "random": [r.model_dump(exclude_none=True) for r in self.random],
        }


class Validation(_Model):
    """The held-out ensemble: every group drawn again with another root seed."""

    root_seed: int = Field(1_000_003, ge=0, lt=2**63)
    n_samples: int | None = Field(None, ge=1, le=100_000, description="default: training's")
    enabled: bool = True


class TuneStudy(_Model):
    """A tuning study (``docs/tuning.md``)."""

    name: str | None = None
    description: str = ""
    controller: str = Field(description="registered controller name (armlab controllers)")
    trials: int = Field(100, ge=1, le=1_000_000, description="trials to complete")
    sampler: Literal["tpe", "cmaes", "nsga2", "random"] | None = None
    seed: int = Field(0, ge=0, lt=2**32, description="sampler seed")
    batch: int = Field(8, ge=1, le=4096, description="trials asked at once, one batch")
    params: dict[str, ParamChoice] = Field(description="parameters to tune")
    fixed: dict[str, Any] = Field(default_factory=dict, description="fixed parameter values")
    ensemble: list[EnsembleGroup] = Field(description="training ensemble groups")
    validation: Validation = Field(default_factory=Validation)
    objective: Objective | None = None
    objectives: list[Objective] | None = None
    constraints: list[Constraint] = Field(default_factory=list)

    @model_validator(mode="after")
    def _consistent(self) -> TuneStudy:
        if (self.objective is None) == (self.objectives is None):
            raise ValueError("give exactly one of `[objective]` and `[[objectives]]`")
        if self.objectives is not None and not self.objectives:
            raise ValueError("`objectives` is empty: give at least one objective")
        if not self.params:
            raise ValueError("`params` is empty: name at least one parameter to tune")
        if not self.ensemble:
            raise ValueError("`ensemble` is empty: give at least one group")
        both = sorted(set(self.params) & set(self.fixed))
        if both:
            raise ValueError(f"`{both[0]}` is both tuned (`params`) and `fixed`")
        names = [g.name for g in self.ensemble if g.name is not None]
        if len(set(names)) != len(names):
            raise ValueError(f"`ensemble` group names must differ, got {names}")
        for where, m in [*(("objective", o) for o in self.objective_list),
                         *(("constraints", c) for c in self.constraints)]:  # fmt: skip
            if m.group is not None and m.group not in names:
                raise ValueError(
                    f"`{where}` group {m.group!r} is not an ensemble group"
                    f"{did_you_mean(m.group, names)}; groups: {', '.join(names) or 'none named'}"
                )
        if self.chosen_sampler == "cmaes" and self.constraints:
            raise ValueError(
                "sampler 'cmaes' does not handle constraints; use 'tpe' or 'nsga2' "
                "(constraints are the sampler's, never a penalty)"
            )
        if self.chosen_sampler == "cmaes" and len(self.objective_list) > 1:
            raise ValueError("sampler 'cmaes' has one objective; use 'nsga2' or 'tpe'")
        return self

    @property
    def objective_list(self) -> list[Objective]:
        return [self.objective] if self.objective is not None else list(self.objectives or [])

    @property
    def multi(self) -> bool:
        return len(self.objective_list) > 1

    @property
    def chosen_sampler(self) -> str:
        """``sampler``, default TPE for one objective and NSGA-II for several."""
        if self.sampler is not None:
            return self.sampler
        return "nsga2" if self.objectives is not None and len(self.objectives) > 1 else "tpe"

    def digest(self) -> str:
        """SHA-256 of what decides the trials (``name``, ``description``, ``trials`` left out:
        a study may be resumed with a larger budget)."""
        data = self.model_dump(mode="json", exclude={"name", "description", "trials"})
        return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def parse_tune_study(data: Mapping[str, Any], source: str = "<study>") -> TuneStudy:
    """Validate a tune study given as a mapping (the parsed TOML)."""
    try:
        return TuneStudy.model_validate(dict(data))
    except ValidationError as err:
        raise ScenarioError(validation_message(err, source, model=TuneStudy,
                                               what="tune study", doc="docs/tuning.md")) from None


def load_tune_study(path: str | Path) -> tuple[TuneStudy, str]:
    """Read and validate a tune study file; returns ``(study, text)``.

    Raises
    ------
    ScenarioError
        The file is missing, is not TOML, or breaks the schema (the key path is named).
    """
    path = Path(path)
    data, text = read_toml(path, "tune study")
    return parse_tune_study(data, repr(str(path))), text
