"""The study file of a sweep: a base scenario and what to vary (see ``docs/sweeps.md``).

A study is a TOML file validated with pydantic (unknown keys are errors). Every error is
an :class:`~armlab.errors.ScenarioError` whose message names the key path and the reason,
and it is raised while loading, before any run starts.

Runs are the cartesian product of the ``[[grid]]`` axes (the first axis varies slowest)
times ``n_samples`` random draws per grid point::

    index = grid_index * n_samples + sample          # 0 <= sample < n_samples

Random entry ``k`` (its place in ``[[random]]``) is drawn in blocks of
:data:`DRAW_BLOCK` runs: block ``b = index // DRAW_BLOCK`` is one vectorised draw of
``DRAW_BLOCK`` values from ``numpy.random.default_rng([root_seed, k, b])`` and run
``index`` takes entry ``index % DRAW_BLOCK`` of it.  A run's inputs depend on the study and
its index alone, never on how the sweep was split into chunks or workers, and the inputs
of a whole chunk are a few NumPy calls (:meth:`Study.inputs`), not a generator per run.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from armlab.errors import ScenarioError

__all__ = [
    "DISTRIBUTIONS",
    "DRAW_BLOCK",
    "Inputs",
    "GridAxis",
    "RandomVar",
    "Study",
    "SummaryOptions",
    "Varied",
    "load_study",
    "parse_study",
]

#: Metric names of the compiled loop (kept in step with ``armlab.sim.engine.METRICS``).
METRIC_NAMES = (
    "rms_error",
    "max_error",
    "rms_error_after",
    "max_error_after",
    "iae",
    "itae",
    "control_energy",
    "peak_torque",
    "torque_variation",
    "hf_share",
    "reaching_time",
)

#: The chattering metrics (:data:`armlab.metrics.CHATTER_METRICS`), columns of the result
#: table of a study with ``chattering = true``.
CHATTER_NAMES = ("s_chatter_pp", "q_chatter_pp", "chatter_frequency", "chatter_power")

#: Column names of the result table that are not inputs.
RESERVED_COLUMNS = frozenset(
    {"index", "status", "fail_time", "passed", "success", "error"}
    | {f"{m}_{j}" for m in (*METRIC_NAMES, *CHATTER_NAMES) for j in (1, 2)}
)

DISTRIBUTIONS = ("uniform", "normal", "log-uniform", "integers")

#: Runs per block of random draws (see the module docstring); part of the run numbering.
DRAW_BLOCK = 1024

_PATH_RE = re.compile(r"^[A-Za-z_]\w*(\[\d+\])*(\.\w+(\[\d+\])*)*$")


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


def _check_path(p: str) -> str:
    if not isinstance(p, str) or not _PATH_RE.match(p):
        raise ValueError(
            f"key path {p!r} must be dotted names into the scenario, e.g. 'plant.m1' or "
            "'initial.q[0]'"
        )
    return p


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _is_vector(v: Any) -> bool:
    return isinstance(v, list | tuple) and len(v) > 0 and all(_is_number(x) for x in v)


class Varied(_Model):
    """What one ``[[grid]]`` or ``[[random]]`` entry sets: one or several key paths."""

    path: str | list[str] = Field(description="key path(s) into the scenario")
    name: str | None = Field(None, description="column name of the entry's value")
    scale: list[float] | None = Field(
        None, description="factor per path: path k is set to value * scale[k]"
    )

    @model_validator(mode="after")
    def _paths(self) -> Varied:
        paths = self.paths
        if not paths:
            raise ValueError("`path` must name at least one key path")
        for p in paths:
            _check_path(p)
        if len(set(paths)) != len(paths):
            raise ValueError(f"`path` lists a key path twice: {paths}")
        if len(paths) > 1 and self.name is None:
            raise ValueError("an entry with several paths needs a `name` for its column")
        if self.scale is not None:
            if len(self.scale) != len(paths):
                raise ValueError(
                    f"`scale` must have one factor per path ({len(paths)}), got {len(self.scale)}"
                )
            if not all(math.isfinite(x) for x in self.scale):
                raise ValueError("`scale` factors must be finite")
        if self.name is not None:
            if not self.name or self.name != self.name.strip():
                raise ValueError(f"`name` {self.name!r} must be a non-empty word")
            if self.name in RESERVED_COLUMNS:
                raise ValueError(f"`name` {self.name!r} is a result column; choose another")
        return self

    @property
    def paths(self) -> list[str]:
        return [self.path] if isinstance(self.path, str) else list(self.path)

    @property
    def column(self) -> str:
        """Column of the entry's own value (its name, or its single path)."""
        return self.name if self.name is not None else self.paths[0]

    def assign(self, value: Any) -> dict[str, Any]:
        """The scenario overrides for one value of this entry: ``{path: value}``."""
        if self.scale is None:
            return {p: value for p in self.paths}
        return {p: _scaled(value, c) for p, c in zip(self.paths, self.scale, strict=True)}


def _scaled(value: Any, c: float) -> Any:
    # ``+ 0.0`` turns -0.0 (e.g. -1 * 0) into 0.0
    if _is_number(value):
        return float(value) * c + 0.0
    return [float(x) * c + 0.0 for x in value]


class GridAxis(Varied):
    """One axis of the grid: exactly one of ``values``, ``linspace``, ``range``."""

    values: list[Any] | None = Field(None, description="the values, any TOML values")
    linspace: list[float] | None = Field(None, description="[start, stop, n], ends included")
    range: list[int] | None = Field(None, description="[start, stop] or [start, stop, step]")

    @model_validator(mode="after")
    def _one_kind(self) -> GridAxis:
        given = [k for k in ("values", "linspace", "range") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError(
                "give exactly one of `values`, `linspace`, `range`"
                + (f" (got {', '.join(given)})" if given else "")
            )
        if self.linspace is not None:
            ls = self.linspace
            if len(ls) != 3 or not float(ls[2]).is_integer() or ls[2] < 1:
                raise ValueError(f"`linspace` must be [start, stop, n] with whole n >= 1, got {ls}")
            if not (math.isfinite(ls[0]) and math.isfinite(ls[1])):
                raise ValueError(f"`linspace` ends must be finite, got {ls}")
        if self.range is not None:
            r = self.range
            if len(r) not in (2, 3) or (len(r) == 3 and r[2] == 0):
                raise ValueError(
                    f"`range` must be [start, stop] or [start, stop, step != 0], got {r}"
                )
            if len(range(*r)) == 0:
                raise ValueError(f"`range` {r} is empty")
        if self.values is not None and len(self.values) == 0:
            raise ValueError("`values` is empty")
        vals = self.axis_values()
        if self.scale is not None and not all(_is_number(v) or _is_vector(v) for v in vals):
            raise ValueError("`scale` needs numeric values")
        return self

    def axis_values(self) -> list[Any]:
        """The axis' values as plain Python objects (ints stay ints, floats floats)."""
        return self._values

    @cached_property
    def _values(self) -> list[Any]:
        if self.linspace is not None:
            a, b, n = self.linspace
            return [float(x) for x in np.linspace(a, b, int(n))]
        if self.range is not None:
            return list(range(*self.range))
        vals = list(self.values or [])
        # a numeric axis mixing ints and floats is a float axis
        if all(_is_number(v) for v in vals) and any(isinstance(v, float) for v in vals):
            vals = [float(v) for v in vals]
        return vals

    def __len__(self) -> int:
        return len(self.axis_values())


class RandomVar(Varied):
    """One random input, drawn per run.

    ``uniform`` (``low``, ``high``), ``normal`` (``mean``, ``std``), ``log-uniform``
    (``low``, ``high`` > 0: uniform in ``log``), ``integers`` (``low`` included, ``high``
    excluded; default 0 and 2**32, e.g. for ``seed``). Parameters are numbers or lists of
    equal length (one independent draw per entry, e.g. both gains of ``controller.K``).
    """

    distribution: Literal["uniform", "normal", "log-uniform", "integers"]
    low: float | list[float] | None = None
    high: float | list[float] | None = None
    mean: float | list[float] | None = None
    std: float | list[float] | None = None

    @model_validator(mode="after")
    def _params(self) -> RandomVar:
        need = {
            "uniform": ("low", "high"),
            "log-uniform": ("low", "high"),
            "normal": ("mean", "std"),
            "integers": (),
        }[self.distribution]
        allowed = {"integers": ("low", "high")}.get(self.distribution, need)
        for k in ("low", "high", "mean", "std"):
            if getattr(self, k) is not None and k not in allowed:
                raise ValueError(f"`{k}` does not apply to distribution {self.distribution!r}")
            if k in need and getattr(self, k) is None:
                raise ValueError(f"distribution {self.distribution!r} needs `{k}`")
        arrs = {
            k: np.atleast_1d(np.asarray(getattr(self, k), float))
            for k in allowed
            if getattr(self, k) is not None
        }
        sizes = {a.size for a in arrs.values()}
        if len(sizes) > 1:
            raise ValueError(f"parameters must have the same length, got {sorted(sizes)}")
        for k, a in arrs.items():
            if not np.all(np.isfinite(a)):
                raise ValueError(f"`{k}` must be finite")
        d = self.distribution
        if d in ("uniform", "log-uniform") and np.any(arrs["high"] < arrs["low"]):
            raise ValueError("`high` must be >= `low`")
        if d == "log-uniform" and np.any(arrs["low"] <= 0):
            raise ValueError("log-uniform needs `low` > 0")
        if d == "normal" and np.any(arrs["std"] < 0):
            raise ValueError("`std` must be >= 0")
        if d == "integers":
            if self.scale is not None:
                raise ValueError("`scale` does not apply to distribution 'integers'")
            for k in ("low", "high"):
                v = getattr(self, k)
                if isinstance(v, list) or (v is not None and not float(v).is_integer()):
                    raise ValueError(f"`{k}` of 'integers' must be one whole number")
            lo, hi = self.int_bounds()
            if not (0 <= lo < hi <= 2**63):
                raise ValueError(f"'integers' needs 0 <= low < high <= 2**63, got [{lo}, {hi})")
        return self

    def int_bounds(self) -> tuple[int, int]:
        lo = 0 if self.low is None else int(self.low)
        hi = 2**32 if self.high is None else int(self.high)
        return lo, hi

    @property
    def size(self) -> int | None:
        """Entries per draw: None for a scalar draw, else the length of the parameters."""
        for k in ("low", "high", "mean", "std"):
            v = getattr(self, k)
            if isinstance(v, list):
                return len(v)
        return None

    def draw(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` draws from ``rng`` in one call: shape ``(n,)``, or ``(n, size)`` for a
        vector entry; int64 (uint64 above 2**62) for ``integers``, else float64."""
        d, size = self.distribution, self.size
        shape = (n,) if size is None else (n, size)
        if d == "integers":
            lo, hi = self.int_bounds()
            return rng.integers(lo, hi, size=n, dtype=np.uint64 if hi > 2**62 else np.int64)
        if d == "uniform":
            return rng.uniform(self.low, self.high, size=shape)
        if d == "normal":
            return rng.normal(self.mean, self.std, size=shape)
        return np.exp(rng.uniform(np.log(self.low), np.log(self.high), size=shape))


class SummaryOptions(_Model):
    """What the summary shows (all optional)."""

    metric: str | None = Field(
        None,
        description="metric ranking the worst runs and coloring the map (default: "
        "the first [success] metric, else max_error_after); max over joints unless _1/_2",
    )
    map: list[str] | None = Field(None, description="two input columns for the robustness map")
    aggregate: Literal["max", "mean", "median", "min"] = "max"
    histograms: list[str] = Field(
        default_factory=lambda: [
            "max_error_after",
            "rms_error_after",
            "peak_torque",
            "torque_variation",
        ]
    )
    worst: int = Field(5, ge=0, le=1000, description="worst runs written to worst/")

    @model_validator(mode="after")
    def _names(self) -> SummaryOptions:
        for m in [self.metric, *self.histograms]:
            if m is not None:
                check_metric_name(m)
        if self.map is not None and len(self.map) != 2:
            raise ValueError(f"`map` must name two input columns, got {self.map}")
        return self


def did_you_mean(word: str, choices: Sequence[str]) -> str:
    """``" (did you mean 'x'?)"`` for the closest of ``choices``, or ``""``."""
    import difflib

    close = difflib.get_close_matches(str(word), list(choices), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def check_metric_name(m: str) -> str:
    base = m[:-2] if m.endswith(("_1", "_2")) else m
    names = (*METRIC_NAMES, *CHATTER_NAMES)
    if base not in names:
        hint = did_you_mean(m, [*names, *(f"{x}_{j}" for x in names for j in (1, 2))])
        raise ValueError(
            f"unknown metric {m!r}{hint}; allowed: {', '.join(names)} (max over "
            f"joints; the last four with `chattering = true`), or one of them with _1 / _2 "
            f"for one joint"
        )
    return m


class Study(_Model):
    """A sweep: base scenario, fixed overrides, grid axes, random inputs, success bounds.

    See ``docs/sweeps.md`` for the file format and an example.
    """

    name: str | None = None
    description: str = ""
    base: str = Field(
        description="built-in scenario name, or a scenario file path (relative to the study file)"
    )
    root_seed: int = Field(0, ge=0, lt=2**63)
    n_samples: int = Field(1, ge=1, description="random draws per grid point")
    chunk_size: int = Field(64, ge=1, le=1_000_000, description="runs per chunk")
    overrides: dict[str, Any] = Field(
        default_factory=dict, description="fixed scenario overrides for every run"
    )
    grid: list[GridAxis] = Field(default_factory=list)
    random: list[RandomVar] = Field(default_factory=list)
    success: dict[str, float] = Field(
        default_factory=dict,
        description="metric -> bound: a run succeeds when it finished and each metric is "
        "below its bound (on every joint, or on the joint named by _1 / _2)",
    )
    summary: SummaryOptions = Field(default_factory=SummaryOptions)
    chattering: bool = Field(
        False,
        description="also compute the chattering metrics of every run (s_chatter_pp, "
        "q_chatter_pp, chatter_frequency, chatter_power); a chunk then records every control "
        "sample of its runs in memory",
    )

    @model_validator(mode="after")
    def _consistent(self) -> Study:
        for m, bound in self.success.items():
            check_metric_name(m)
            if not math.isfinite(bound):
                raise ValueError(f"`success.{m}` must be a finite bound, got {bound}")
        if not self.chattering:
            named = [("success", m) for m in self.success]
            named += [("summary.metric", self.summary.metric)] if self.summary.metric else []
            named += [("summary.histograms", m) for m in self.summary.histograms]
            for where, m in named:
                if (m[:-2] if m.endswith(("_1", "_2")) else m) in CHATTER_NAMES:
                    raise ValueError(
                        f"`{where}` names {m!r}, a chattering metric: set `chattering = true` "
                        "(the study's rows have those only then)"
                    )
        seen: dict[str, str] = {}
        columns: dict[str, str] = {}
        for where, entry in self.entries():
            for p in entry.paths:
                for q, w in seen.items():
                    if p == q or p.startswith(q + ".") or q.startswith(p + "."):
                        raise ValueError(f"`{where}` varies {p!r}, which `{w}` varies too ({q!r})")
                seen[p] = where
                if p in self.overrides:
                    raise ValueError(f"`{where}` varies {p!r}, which `overrides` sets too")
                if any(o.startswith(p + ".") for o in self.overrides):
                    raise ValueError(
                        f"`{where}` varies {p!r} but `overrides` sets a key inside it; "
                        "put that key in each varied value instead"
                    )
            for c in {entry.column, *entry.paths}:
                if c in columns and columns[c] != where:
                    raise ValueError(f"`{where}` column {c!r} is used by `{columns[c]}` too")
                columns[c] = where
        if self.n_samples > 1 and not self.random:
            raise ValueError(
                f"`n_samples` = {self.n_samples} but nothing is random ([[random]] is empty): "
                "the samples would be identical; vary `seed` for replicates"
            )
        return self

    def entries(self) -> list[tuple[str, Varied]]:
        """``(key path in the study, entry)`` of every grid axis, then every random input."""
        return [(f"grid[{k}]", g) for k, g in enumerate(self.grid)] + [
            (f"random[{k}]", r) for k, r in enumerate(self.random)
        ]

    @cached_property
    def grid_shape(self) -> tuple[int, ...]:
        return tuple(len(g) for g in self.grid)

    @property
    def n_runs(self) -> int:
        """Number of runs: the product of the grid axis lengths times ``n_samples``."""
        return math.prod(self.grid_shape) * self.n_samples

    @property
    def n_chunks(self) -> int:
        return -(-self.n_runs // self.chunk_size)

    def chunk_bounds(self, chunk: int) -> tuple[int, int]:
        """Run indices ``[start, stop)`` of chunk number ``chunk``."""
        start = chunk * self.chunk_size
        return start, min(start + self.chunk_size, self.n_runs)

    def inputs(self, start: int, stop: int) -> Inputs:
        """The inputs of runs ``[start, stop)`` as columns (see :class:`Inputs`)."""
        if not 0 <= start <= stop <= self.n_runs:
            raise IndexError(f"runs [{start}, {stop}) outside [0, {self.n_runs})")
        index = np.arange(start, stop, dtype=np.int64)
        g = index // self.n_samples
        codes: list[np.ndarray] = []
        if self.grid:
            codes = list(np.unravel_index(g, self.grid_shape))  # C order: last axis fastest
        draws = []
        for k in range(len(self.random)):
            parts = []
            for b in range(start // DRAW_BLOCK, -(-stop // DRAW_BLOCK)):
                block = self._block(k, b)
                lo = max(start - b * DRAW_BLOCK, 0)
                hi = min(stop - b * DRAW_BLOCK, DRAW_BLOCK)
                parts.append(block[lo:hi])
            draws.append(np.concatenate(parts) if parts else self._block(k, 0)[:0])
        return Inputs(self, start, stop, tuple(codes), tuple(draws))

    def _block(self, k: int, b: int) -> np.ndarray:
        """Block ``b`` of random entry ``k`` (the last few are kept)."""
        cache = self._blocks
        key = (k, b)
        block = cache.get(key)
        if block is None:
            if len(cache) >= 4 * max(1, len(self.random)):
                cache.clear()
            rng = np.random.default_rng([self.root_seed, k, b])
            block = cache[key] = self.random[k].draw(rng, DRAW_BLOCK)
            block.flags.writeable = False
        return block

    @cached_property
    def _blocks(self) -> dict[tuple[int, int], np.ndarray]:
        return {}

    def realise(self, index: int) -> tuple[dict[str, Any], dict[str, Any]]:
        """Inputs of run ``index``: ``(values by column, scenario overrides by path)``.

        ``values`` holds each entry's value under its column (name or path) and the value
        each of its paths received (after ``scale``), as plain Python values (the same
        numbers as :meth:`inputs` gives for the run).
        """
        if not 0 <= index < self.n_runs:
            raise IndexError(f"run index {index} outside [0, {self.n_runs})")
        inp = self.inputs(index, index + 1)
        values: dict[str, Any] = {}
        overrides: dict[str, Any] = {}
        for k, (_, entry) in enumerate(self.entries()):
            v = inp.entry_value(k, 0)
            values[entry.column] = v
            assigned = entry.assign(v)
            overrides.update(assigned)
            values.update({p: x for p, x in assigned.items() if p not in values})
        return values, overrides

    def validation_indices(self) -> list[int]:
        """Runs that exercise every grid value (others at their first value) and sample 0."""
        out = {0, self.n_runs - 1}
        shape = self.grid_shape
        for a, n in enumerate(shape):
            for k in range(n):
                idx = [0] * len(shape)
                idx[a] = k
                out.add(int(np.ravel_multi_index(idx, shape)) * self.n_samples)
        return sorted(out)

    def canonical(self) -> dict[str, Any]:
        """The validated study as plain JSON data (defaults filled in)."""
        return self.model_dump(mode="json")

    def digest(self, extra: Any = None) -> str:
        """SHA-256 of what decides the rows (and ``extra``, e.g. the base scenario).

        ``name``, ``description`` and ``[summary]`` do not change a row, so they are left
        out: a sweep may be resumed after editing them.
        """
        data = {
            k: v for k, v in self.canonical().items() if k not in ("name", "description", "summary")
        }
        text = json.dumps([data, extra], sort_keys=True, default=repr)
        return hashlib.sha256(text.encode()).hexdigest()


def _plain_value(x: Any) -> Any:
    """A drawn value as a plain Python value: int, float or list of floats."""
    if isinstance(x, np.ndarray):
        return [float(v) for v in x]
    if isinstance(x, np.integer):
        return int(x)
    return float(x)


@dataclass(frozen=True)
class Inputs:
    """The inputs of the runs ``[start, stop)`` of a study, as columns.

    Attributes
    ----------
    codes : tuple of (n,) int arrays
        Per grid axis, the position of each run's value in ``axis.axis_values()``.
    draws : tuple of arrays
        Per random entry, the draws: ``(n,)`` or ``(n, size)``.
    """

    study: Study
    start: int
    stop: int
    codes: tuple[np.ndarray, ...]
    draws: tuple[np.ndarray, ...]

    @property
    def n(self) -> int:
        return self.stop - self.start

    def entry_value(self, k: int, i: int) -> Any:
        """Value of entry ``k`` (grid axes, then random entries) for run ``start + i``."""
        ng = len(self.codes)
        if k < ng:
            return self.study.grid[k].axis_values()[int(self.codes[k][i])]
        return _plain_value(self.draws[k - ng][i])

    def entry_key(self, k: int) -> np.ndarray:
        """(n, c) int64 keys of entry ``k``: runs with equal rows have equal values."""
        ng = len(self.codes)
        if k < ng:
            return self.codes[k].astype(np.int64).reshape(-1, 1)
        d = np.ascontiguousarray(self.draws[k - ng])
        if d.dtype == np.float64:
            d = d + 0.0  # -0.0 and 0.0 are one value
        return d.view(np.int64).reshape(self.n, -1)

    def entry_array(self, k: int) -> np.ndarray | list[Any]:
        """Values of entry ``k`` per run: an array for numbers and vectors, else a list."""
        ng = len(self.codes)
        if k >= ng:
            return self.draws[k - ng]
        vals = self.study.grid[k].axis_values()
        table = _as_array(vals)
        if table is None:
            return [vals[int(c)] for c in self.codes[k]]
        return table[self.codes[k]]

    def path_array(self, k: int, j: int) -> np.ndarray | list[Any]:
        """Values that path ``j`` of entry ``k`` receives per run (after ``scale``)."""
        entry = self.study.entries()[k][1]
        v = self.entry_array(k)
        if entry.scale is None:
            return v
        return np.asarray(v, dtype=np.float64) * entry.scale[j] + 0.0


def _as_array(vals: list[Any]) -> np.ndarray | None:
    """The values as an int64 / float64 array (vectors as rows), or None."""
    if all(isinstance(v, int) and not isinstance(v, bool) for v in vals):
        return np.asarray(vals, dtype=np.int64)
    if all(_is_number(v) for v in vals):
        return np.asarray(vals, dtype=np.float64)
    if all(_is_vector(v) for v in vals) and len({len(v) for v in vals}) == 1:
        return np.asarray(vals, dtype=np.float64)
    return None


def _loc(loc: Sequence[Any]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif isinstance(part, str) and (
            part.startswith(("function-", "list[", "dict[", "literal["))
            or part in ("float", "int", "str", "bool")
        ):
            continue  # pydantic's union-member labels
        elif out and not isinstance(part, int):
            sep = "." if re.match(r"^[A-Za-z_][A-Za-z0-9_]*$", str(part)) else ""
            out += f".{part}" if sep else f'."{part}"'
        else:
            out += str(part)
    return out


def _keys_at(loc: Sequence[Any], model: Any) -> list[str]:
    """Keys of the table of ``model`` at ``loc`` (e.g. ``("grid", 2)`` -> a grid axis' keys)."""
    import types
    import typing

    for part in loc:
        if isinstance(part, int):
            continue
        field = getattr(model, "model_fields", {}).get(part)
        if field is None:
            return []
        ann = field.annotation
        while typing.get_origin(ann) in (list, typing.Union, types.UnionType):
            args = [a for a in typing.get_args(ann) if a is not type(None)]
            ann = args[0] if args else None
        model = ann
    return list(getattr(model, "model_fields", {}))


def validation_message(err: ValidationError, source: str, *, model: Any = None,
                       what: str = "study", doc: str = "docs/sweeps.md") -> str:  # fmt: skip
    """One line for a pydantic error of a study file of ``model`` (default :class:`Study`):
    every bad key path with its reason and value, "did you mean" for unknown keys."""
    model = Study if model is None else model
    lines = []
    for e in err.errors(include_url=False):
        where = _loc(e["loc"])
        msg = e["msg"].removeprefix("Value error, ")
        if e["type"] == "extra_forbidden":
            keys = _keys_at(e["loc"][:-1], model)
            hint = did_you_mean(e["loc"][-1], keys) if e["loc"] else ""
            msg = f"unknown key{hint} (not part of the {what} format; see {doc})"
        elif e["type"] == "missing":
            msg = "required key is missing"
        elif "input" in e and e["type"] != "value_error":
            msg = f"{msg}, got {e['input']!r}"
        lines.append(f"`{where}`: {msg}" if where else msg)
    return f"invalid {what} {source}: " + "; ".join(dict.fromkeys(lines))


def read_toml(path: str | Path, what: str = "study file") -> tuple[dict[str, Any], str]:
    """The parsed TOML of ``path`` and its text; ScenarioError when unreadable or not TOML."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as e:
        raise ScenarioError(f"cannot read {what} {str(path)!r}: {e.strerror or e}") from None
    try:
        return tomllib.loads(text), text
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(f"{what} {str(path)!r} is not valid TOML: {e}") from None


def parse_study(data: Mapping[str, Any], source: str = "<study>") -> Study:
    """Validate a study given as a mapping (the parsed TOML)."""
    try:
        return Study.model_validate(dict(data))
    except ValidationError as err:
        raise ScenarioError(validation_message(err, source)) from None


def load_study(path: str | Path) -> tuple[Study, str]:
    """Read and validate a study file; returns ``(study, text)``.

    Raises
    ------
    ScenarioError
        If the file is missing, is not TOML, or breaks the schema; the message names the
        key path and the reason.
    """
    data, text = read_toml(path)
    return parse_study(data, repr(str(path))), text
