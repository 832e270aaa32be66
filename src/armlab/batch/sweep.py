"""Planning, chunking, execution and resumption of a sweep.

A sweep turns a study (:mod:`armlab.batch.study`) into runs, cuts them into chunks of
``chunk_size`` consecutive run indices and simulates each chunk as one
:func:`~armlab.sim.simulate_batch` call.  Every finished chunk is written at once and
atomically (``DIR/chunks/chunk_00012.parquet``, a temporary file then ``os.replace``), so an
interrupted sweep loses at most the chunks in flight; ``resume=True`` skips the chunks
present.  When all chunks are there they are joined into ``DIR/runs.parquet`` (one row per
run, sorted by run index) and the summary is written (:mod:`armlab.batch.summary`).

Where the chunks run:

* default: in this process, on all cores (numba threads of the compiled loop); several
  chunks are simulated in one call when a chunk is smaller than the loop's thread blocks;
* ``workers=N``: a local Dask cluster of N single-threaded worker processes;
* ``scheduler="tcp://host:port"``: an existing Dask cluster.

A row depends only on the study and its run index, so all three give the same table.
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from armlab.batch.build import Built, RunBuilder, section
from armlab.batch.study import DRAW_BLOCK, RandomVar, Study, did_you_mean, load_study
from armlab.errors import ArmlabError, ScenarioError
from armlab.files import atomic_write
from armlab.sim.status import FINISHED, STATUS_TEXT

__all__ = [
    "INVALID",
    "Plan",
    "ResumeError",
    "load_plan",
    "make_plan",
    "passed_mask",
    "run_chunk",
    "run_sweep",
]

#: ``status`` of a row whose realised scenario is invalid (e.g. a normal draw of a negative
#: mass): it was never simulated.  The other texts are the loop's (:mod:`armlab.sim.status`).
INVALID = "invalid"
#: Every ``status`` text of a sweep row, in the order the summary lists them.
STATUSES = (*STATUS_TEXT.values(), INVALID)

MANIFEST = "manifest.json"
RUNS = "runs.parquet"
CHUNKS = "chunks"
#: Table format: 2 has text ``status`` and a ``passed`` column, and block random draws.
FORMAT = 2


class ResumeError(ArmlabError, ValueError):
    """The output folder holds another sweep (or is not a sweep) and cannot be resumed."""


def _version() -> str:
    try:
        from armlab import __version__

        return str(__version__)
    except ImportError:  # pragma: no cover
        return "unknown"


# --------------------------------------------------------------------------- columns


@dataclass(frozen=True)
class Column:
    """One input column group: ``kind`` is 'int', 'float', 'vector' (m floats), 'str' or
    'json' (any other TOML value, stored as its JSON text)."""

    name: str
    kind: str
    size: int = 1

    def names(self) -> list[str]:
        if self.kind == "vector":
            return [f"{self.name}_{k}" for k in range(1, self.size + 1)]
        return [self.name]


def _kind_of(values: Sequence[Any]) -> tuple[str, int]:
    def num(v: Any) -> bool:
        return isinstance(v, int | float) and not isinstance(v, bool)

    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return "int", 1
    if all(num(v) for v in values):
        return "float", 1
    sizes = {len(v) for v in values if isinstance(v, list | tuple)}
    if len(sizes) == 1 and all(
        isinstance(v, list | tuple) and all(num(x) for x in v) for v in values
    ):
        return "vector", sizes.pop()
    if all(isinstance(v, str) for v in values):
        return "str", 1
    return "json", 1


def _input_columns(study: Study) -> list[tuple[Column, str]]:
    """Input columns ``(column, source)``; ``source`` is the entry column or a path."""
    out: list[tuple[Column, str]] = []
    seen: set[str] = {"seed"}  # the realised seed has its own column
    for _, entry in study.entries():
        if isinstance(entry, RandomVar):
            if entry.distribution == "integers":
                kind, size = "int", 1
            elif entry.size is None:
                kind, size = "float", 1
            else:
                kind, size = "vector", entry.size
            samples = None
        else:
            samples = entry.axis_values()
            kind, size = _kind_of(samples)
        names = [entry.column] + [p for p in entry.paths if p != entry.column]
        for name in names:
            if name in seen:
                continue
            seen.add(name)
            k, s = kind, size
            if name != entry.column and entry.scale is not None:
                k = "float" if kind in ("int", "float") else k
            out.append((Column(name, k, s), name))
    return out


def _metric_columns(chattering: bool = False) -> list[str]:
    """The metric columns of a result table (``chattering``: with the chattering metrics)."""
    from armlab.batch.study import CHATTER_NAMES
    from armlab.sim.engine import METRICS

    names = (*METRICS, *CHATTER_NAMES) if chattering else METRICS
    return [f"{m}_{j}" for m in names for j in (1, 2)]


# --------------------------------------------------------------------------- plan


@dataclass
class Plan:
    """Everything a chunk needs: picklable, sent as is to Dask workers."""

    study: Study
    study_text: str
    study_path: str
    base: Any  # armlab.scenarios.Scenario with the study's fixed overrides applied
    base_dict: dict[str, Any]
    digest: str
    version: str
    steps_per_run: int  # RK4 steps of a run of the base scenario (the study may vary `sim`)
    columns: list[tuple[Column, str]] = field(default_factory=list)
    varies_sim: bool = False
    fast: bool = False
    _config: Any = None
    _builder: Any = None

    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        state["_builder"] = None
        return state

    def builder(self) -> RunBuilder:
        if self._builder is None:
            b = RunBuilder(self.base, self.study)
            b.fast = b.fast and self.fast
            self._builder = b
        return self._builder

    @property
    def shared_config(self) -> bool:
        """Every run has the base scenario's time settings (the study varies no `sim`)."""
        return not self.varies_sim

    @property
    def n_runs(self) -> int:
        return self.study.n_runs

    @property
    def n_chunks(self) -> int:
        return self.study.n_chunks

    def config(self):
        if self._config is None:
            self._config = self.base.sim_config()
        return self._config

    def scenario(self, index: int):
        """The realised scenario of run ``index`` (ScenarioError if invalid)."""
        _, overrides = self.study.realise(index)
        return _apply(self.base, overrides, f"run {index}")

    def metadata(self) -> dict[bytes, bytes]:
        """Key-value metadata of the Parquet files (armlab version, study, hash)."""
        return {
            b"armlab.version": self.version.encode(),
            b"armlab.study_hash": self.digest.encode(),
            b"armlab.study_toml": self.study_text.encode(),
            b"armlab.study_json": json.dumps(self.study.canonical(), sort_keys=True).encode(),
            b"armlab.base_scenario": json.dumps(
                self.base_dict, sort_keys=True, default=str
            ).encode(),
            b"armlab.n_runs": str(self.n_runs).encode(),
        }


def _apply(scenario, overrides: dict[str, Any], where: str):
    if not overrides:
        return scenario
    try:
        return scenario.with_overrides(overrides)
    except ScenarioError as e:
        raise ScenarioError(f"{where}: {e}") from None


def _load_base(study: Study, study_dir: Path):
    from armlab.scenarios import load_scenario

    base = study.base
    candidate = Path(base) if Path(base).is_absolute() else study_dir / base
    looks_like_path = base.endswith(".toml") or "/" in base or os.sep in base
    target: Any = candidate if (looks_like_path or candidate.is_file()) else base
    try:
        return load_scenario(target)
    except ScenarioError as e:
        raise ScenarioError(f"`base`: {e}") from None
    except (OSError, ArmlabError, ValueError) as e:
        raise ScenarioError(f"`base`: cannot load scenario {base!r}: {e}") from None


def _check_map(study: Study, columns, src: str) -> None:
    """``[summary] map`` names two numeric scalar input columns (else the pages would fall
    back to other columns without a word)."""
    if study.summary.map is None:
        return
    kinds = {col.name: col.kind for col, _ in columns}
    entries = [e.column for _, e in study.entries()]
    scalar = [c for c in entries if kinds.get(c) in ("int", "float")]
    for k, name in enumerate(study.summary.map):
        if name in scalar:
            continue
        why = (f"its values are {kinds[name]}s, not numbers" if name in kinds
               else "it is not an input column of this study")  # fmt: skip
        raise ScenarioError(
            f"{src}: `summary.map[{k}]`: {name!r} cannot be an axis of the map: {why}; "
            f"allowed: {', '.join(map(repr, scalar)) or 'none (no numeric input)'}"
            + did_you_mean(name, scalar)
        )


def make_plan(study: Study, text: str = "", study_path: str | Path = "<study>") -> Plan:
    """Check a study against its base scenario and plan its runs.

    Loads the base scenario, applies the fixed ``overrides``, then the varied overrides of
    several runs (one per grid value, plus run 0), so that every key path and value type is
    checked before any run starts.

    Raises
    ------
    ScenarioError
        Naming the study key (``grid[1]`` ...), the scenario key path and the reason.
    """
    study_dir = Path(study_path).parent if study_path != "<study>" else Path.cwd()
    src = f"invalid study {str(study_path)!r}"
    _check_controller_names(study, src)
    try:
        base0 = _load_base(study, study_dir)
    except ScenarioError as e:
        raise ScenarioError(f"{src}: {e}") from None
    try:
        fixed = _with_selectors(base0, study)
        base = base0.with_overrides(fixed) if fixed else base0
    except ScenarioError as e:
        raise ScenarioError(f"{src}: `overrides`: {e}") from None
    config = base.sim_config()
    for index in study.validation_indices():
        values, overrides = study.realise(index)
        try:
            sc = base.with_overrides(overrides)
            sc.to_run()
            sc.sim_config()
        except (ArmlabError, ValueError, TypeError) as e:
            where = _blame(study, overrides, str(e))
            raise ScenarioError(
                f"{src}: {where}: applied to base scenario {study.base!r} (run {index}): {e}"
            ) from None
    n_ctrl = config.n_ctrl
    plan = Plan(
        study=study,
        study_text=text,
        study_path=str(study_path),
        base=base,
        base_dict=base.to_dict(),
        digest="",
        version=_version(),
        steps_per_run=int(n_ctrl * config.n_sub),
        columns=_input_columns(study),
        varies_sim=any(section(p) == "sim" for _, e in study.entries() for p in e.paths),
    )
    _check_map(study, plan.columns, src)
    if study.chattering and plan.varies_sim:
        raise ScenarioError(
            f"{src}: `chattering = true` needs runs that share their time settings, but the "
            "study varies a `sim` key; sweep those in separate studies"
        )
    plan.digest = study.digest(
        {"base": plan.base_dict, "version": plan.version, "format": FORMAT, "block": DRAW_BLOCK}
    )
    builder = RunBuilder(base, study)
    plan.fast = builder.verify(study.validation_indices())
    plan._builder = builder
    return plan


def _with_selectors(base, study: Study) -> dict[str, Any]:
    """The study's fixed ``overrides``, plus each selector (``actuator.model``,
    ``sensor.velocity``, ``plant.fs1`` ...: :data:`armlab.scenarios.schema.SELECTORS`) that
    an axis varies and the fixed overrides leave out, written at its base value when they
    set a key of its section: the axis sets the selector of every run, so the keys it
    selects (``actuator.time_constant`` beside an axis over ``actuator.model``) are not
    refused as keys of a part that is off."""
    from armlab.scenarios.schema import SELECTORS, selector_value

    fixed = dict(study.overrides)
    varied = {p for _, e in study.entries() for p in e.paths}
    for path in SELECTORS:
        if path in varied and path not in fixed and any(section(k) == section(path) for k in fixed):
            fixed[path] = selector_value(base, path)
    return fixed


def _check_controller_names(study: Study, src: str) -> None:
    """Controller names in `overrides` and grid values are registered (with a hint)."""
    from armlab.control import available

    names = list(available())
    given = [("overrides", study.overrides.get("controller.type"))]
    for where, entry in study.entries():
        if "controller.type" in entry.paths and hasattr(entry, "axis_values"):
            given += [(where, v) for v in entry.axis_values()]
    for where, name in given:
        if name is not None and name not in names:
            raise ScenarioError(
                f"{src}: `{where}` (path 'controller.type'): unknown controller {name!r}"
                f"{did_you_mean(name, names)}; allowed: {', '.join(names)}"
            )


def _blame(study: Study, overrides: dict[str, Any], message: str) -> str:
    """The study entry whose key path the scenario error names (best effort)."""
    for where, entry in study.entries():
        for p in entry.paths:
            if f"`{p}" in message or repr(p) in message or p in message:
                return f"`{where}` (path {p!r})"
    return "a varied key"


# --------------------------------------------------------------------------- chunks


def _build(plan: Plan, start: int, stop: int) -> Built:
    """The runs of ``[start, stop)`` (:meth:`armlab.batch.build.RunBuilder.build`)."""
    return plan.builder().build(start, stop)


def _simulate(plan: Plan, runs: list, configs: list, threads: int | None):
    """One :func:`~armlab.sim.simulate_batch` call (it groups the runs by controller law
    and time settings)."""
    from armlab.sim import simulate_batch

    config = plan.config() if plan.shared_config else configs
    chattering = plan.study.chattering
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the sampling warning is given once, by the plan
        res = simulate_batch(runs, config, threads=threads, warn=False,
                             record_stride=1 if chattering else 0)  # fmt: skip
    return _with_chattering(res, config) if chattering else res


def _with_chattering(res, config):
    """``res`` (recorded at every control sample) with the chattering metrics of every run
    in its metrics and without the recording: those of
    :func:`armlab.metrics.chattering_batch`, the angle's from the tracking error (as the
    single run and the chattering study)."""
    from armlab.metrics import chattering_batch

    ch = chattering_batch(res.t, res.trajectories, config.transient, config.hf_cutoff,
                          q_ref=res.reference_angles())  # fmt: skip
    done = (res.status == 0)[:, None]
    metrics = {**res.metrics, **{k: np.where(done, v, np.nan) for k, v in ch.items()}}
    n = res.status.size  # the recording goes (as with record_stride = 0)
    return dataclasses.replace(res, metrics=metrics, t=np.empty(0),
                               trajectories=np.empty((res.trajectories.shape[0], 0, n)),
                               measured=np.empty((res.measured.shape[0], 0, n)))  # fmt: skip


def status_texts(codes: np.ndarray) -> np.ndarray:
    """Status texts of the loop's status codes (or the texts, if given texts)."""
    codes = np.asarray(codes)
    if codes.dtype.kind in "UO":
        return codes.astype(object)
    table = np.array([STATUS_TEXT[k] for k in range(len(STATUS_TEXT))], dtype=object)
    return table[codes.astype(np.int64)]


def _input_arrays(plan: Plan, start: int, stop: int) -> dict[str, Any]:
    """Per input column source (entry column or path), its values in ``[start, stop)``."""
    inp = plan.study.inputs(start, stop)
    out: dict[str, Any] = {}
    for k, (_, entry) in enumerate(plan.study.entries()):
        out.setdefault(entry.column, inp.entry_array(k))
        for j, p in enumerate(entry.paths):
            out.setdefault(p, inp.path_array(k, j))
    return out


def _table(plan: Plan, start: int, stop: int, built: Built, result, offset: int = 0):
    """The rows of chunk ``[start, stop)`` as a pyarrow Table (no metadata)."""
    import pyarrow as pa

    n = stop - start
    cols: dict[str, Any] = {"index": pa.array(np.arange(start, stop, dtype=np.int64))}
    arrays = _input_arrays(plan, start, stop)
    for col, src in plan.columns:
        raw = arrays[src]
        if col.kind == "int":
            arr = np.asarray(raw)
            cols[col.name] = pa.array(arr if arr.dtype.kind in "iu" else arr.astype(np.int64))
        elif col.kind == "float":
            cols[col.name] = pa.array(np.asarray(raw, dtype=np.float64))
        elif col.kind == "vector":
            arr = np.asarray(raw, dtype=np.float64).reshape(n, col.size)
            for k, name in enumerate(col.names()):
                cols[name] = pa.array(arr[:, k])
        elif col.kind == "str":
            cols[col.name] = pa.array(list(raw), pa.string())
        else:
            cols[col.name] = pa.array([json.dumps(x, sort_keys=True) for x in raw], pa.string())
    cols["seed"] = pa.array(built.seeds)
    status = np.full(n, INVALID, dtype=object)
    fail_time = np.full(n, np.nan)
    metrics = {m: np.full(n, np.nan) for m in _metric_columns(plan.study.chattering)}
    if built.pos.size:
        p = built.pos
        sl = slice(offset, offset + p.size)
        status[p] = status_texts(result.status[sl])
        fail_time[p] = result.fail_time[sl]
        for name, arr in result.metrics.items():
            metrics[f"{name}_1"][p] = arr[sl, 0]
            metrics[f"{name}_2"][p] = arr[sl, 1]
    for name, arr in metrics.items():
        cols[name] = pa.array(arr)
    cols["status"] = pa.array(status.tolist(), pa.string())
    cols["fail_time"] = pa.array(fail_time)
    cols["passed"] = pa.array(passed_mask(plan.study, metrics, status))
    cols["error"] = pa.array(built.errors, pa.string())
    return pa.table(cols)


def passed_mask(study: Study, metrics: dict[str, np.ndarray], status: np.ndarray) -> np.ndarray:
    """Runs that meet the study's success criterion: finished, with every ``[success]``
    metric strictly below its bound (on both joints, or the one named by ``_1`` / ``_2``)."""
    ok = np.asarray(status) == FINISHED
    with np.errstate(invalid="ignore"):
        for name, bound in study.success.items():
            joints = [name] if name.endswith(("_1", "_2")) else [f"{name}_1", f"{name}_2"]
            for j in joints:
                ok &= np.asarray(metrics[j]) < bound
    return ok


def run_chunk(plan: Plan, chunk: int, threads: int | None = None):
    """Simulate chunk number ``chunk`` and return its rows (a pyarrow Table)."""
    return run_chunks(plan, [chunk], threads)[0]


def run_chunks(plan: Plan, chunks: Sequence[int], threads: int | None = None) -> list:
    """Simulate several chunks in one batch (to fill every thread); a Table per chunk."""
    bounds = [plan.study.chunk_bounds(c) for c in chunks]
    builts = [_build(plan, a, b) for a, b in bounds]
    runs = [r for b in builts for r in b.runs]
    configs = [c for b in builts for c in b.configs]
    result = _simulate(plan, runs, configs, threads) if runs else None
    out, offset = [], 0
    for (a, b), built in zip(bounds, builts, strict=True):
        out.append(_table(plan, a, b, built, result, offset))
        offset += len(built.runs)
    return out


# --------------------------------------------------------------------------- files


def chunk_path(out: Path, chunk: int) -> Path:
    return out / CHUNKS / f"chunk_{chunk:05d}.parquet"


def write_table_atomic(table, path: Path, metadata: dict[bytes, bytes] | None = None) -> None:
    """Write ``table`` to ``path`` through a temporary file and ``os.replace``."""
    import pyarrow.parquet as pq

    if metadata:
        table = table.replace_schema_metadata({**(table.schema.metadata or {}), **metadata})
    atomic_write(path, lambda p: pq.write_table(table, p), fsync=True)


def write_text_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically."""
    atomic_write(path, lambda p: p.write_text(text, encoding="utf-8"))


def _chunk_ok(plan: Plan, path: Path, chunk: int) -> bool:
    import pyarrow.parquet as pq

    try:
        meta = pq.read_metadata(path)
        kv = meta.metadata or {}
    except Exception:  # noqa: BLE001 - unreadable file: recompute the chunk
        return False
    start, stop = plan.study.chunk_bounds(chunk)
    return (
        kv.get(b"armlab.study_hash") == plan.digest.encode()
        and kv.get(b"armlab.chunk") == str(chunk).encode()
        and meta.num_rows == stop - start
    )


def check_out(plan: Plan, out: Path, resume: bool) -> None:
    """Check that the sweep can use folder ``out``, touching nothing.

    Raises
    ------
    ResumeError
        ``out`` is a file, is not writable, holds another sweep, holds this one without
        ``resume``, or holds chunk files without a manifest.
    """
    if out.exists() and not out.is_dir():
        raise ResumeError(f"--out {out}: exists and is not a folder")
    parent = out
    while not parent.exists():  # the nearest existing folder must let us create `out`
        parent = parent.parent
    if not parent.is_dir():
        raise ResumeError(f"--out {out}: {parent} is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ResumeError(f"--out {out}: cannot write in {parent} (permission denied)")
    man_path = out / MANIFEST
    if man_path.exists():
        if not resume:
            raise ResumeError(
                f"{out} already holds a sweep ({MANIFEST}); pass --resume to continue it, "
                "or choose an empty --out folder"
            )
        try:
            man = json.loads(man_path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as e:
            raise ResumeError(f"cannot read {man_path}: {e}") from None
        if man.get("study_hash") != plan.digest:
            why = ""
            if man.get("armlab_version") != plan.version:
                why = f" (written by armlab {man.get('armlab_version')}, this is {plan.version})"
            elif man.get("format") != FORMAT:
                why = f" (table format {man.get('format')}, this is {FORMAT})"
            raise ResumeError(
                f"cannot resume {out}: it holds a sweep of another study (study hash "
                f"{str(man.get('study_hash'))[:12]}, this study {plan.digest[:12]}){why}; the "
                "study file, its base scenario or armlab changed. Restore them, or use a "
                "new --out folder"
            )
    elif (out / CHUNKS).is_dir() and any((out / CHUNKS).glob("chunk_*.parquet")):
        raise ResumeError(
            f"{out / CHUNKS} holds chunk files but no {MANIFEST}: not a sweep folder this "
            "can resume; choose an empty --out folder"
        )


def _pending(plan: Plan, out: Path) -> list[int]:
    """Chunks of ``out`` still to run (missing or not this sweep's), touching nothing."""
    return [
        c
        for c in range(plan.n_chunks)
        if not (chunk_path(out, c).exists() and _chunk_ok(plan, chunk_path(out, c), c))
    ]


def _prepare_out(plan: Plan, out: Path, resume: bool) -> list[int]:
    """Create ``out`` (checked by :func:`check_out`), write the manifest and return the
    chunks still to run."""
    check_out(plan, out, resume)
    out.mkdir(parents=True, exist_ok=True)
    (out / CHUNKS).mkdir(exist_ok=True)
    for tmp in (out / CHUNKS).glob(".chunk_*.tmp*"):  # left by a killed writer
        tmp.unlink(missing_ok=True)
    manifest = {
        "format": FORMAT,
        "armlab_version": plan.version,
        "study_hash": plan.digest,
        "study_file": plan.study_path,
        "base": plan.study.base,
        "n_runs": plan.n_runs,
        "n_chunks": plan.n_chunks,
        "chunk_size": plan.study.chunk_size,
        "steps_per_run": plan.steps_per_run,
        "study_toml": plan.study_text,
    }
    write_text_atomic(out / MANIFEST, json.dumps(manifest, indent=2) + "\n")
    todo = []
    for c in range(plan.n_chunks):
        p = chunk_path(out, c)
        if p.exists() and _chunk_ok(plan, p, c):
            continue
        p.unlink(missing_ok=True)
        todo.append(c)
    return todo


def _save_chunk(plan: Plan, out: Path, chunk: int, table) -> None:
    meta = {**plan.metadata(), b"armlab.chunk": str(chunk).encode()}
    write_table_atomic(table, chunk_path(out, chunk), meta)


def combine(plan: Plan, out: Path):
    """Join the chunk files into ``DIR/runs.parquet`` (sorted by index, each run once)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    tables = []
    for c in range(plan.n_chunks):
        t = pq.read_table(chunk_path(out, c))
        tables.append(t.replace_schema_metadata(None))
    table = pa.concat_tables(tables)
    table = table.sort_by("index")
    idx = table.column("index").to_numpy()
    if idx.size != plan.n_runs or not np.array_equal(idx, np.arange(plan.n_runs)):
        raise RuntimeError(  # pragma: no cover - guards the bookkeeping
            f"the chunks of {out} do not hold every run exactly once"
        )
    write_table_atomic(table, out / RUNS, plan.metadata())
    return table


# --------------------------------------------------------------------------- progress


class _Progress:
    """A rich display of runs done, runs/s, arm-steps/s and time left (or nothing)."""

    def __init__(self, plan: Plan, done: int, enabled: bool) -> None:
        self.plan = plan
        self.total = plan.n_runs
        self.done0 = done
        self.done = done
        self.t0 = time.perf_counter()
        self.enabled = enabled
        self._p = None
        if enabled:
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )

            self._p = Progress(
                TextColumn("[bold]sweep[/]"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("runs"),
                TextColumn("{task.fields[rate]}"),
                TimeElapsedColumn(),
                TextColumn("left"),
                TimeRemainingColumn(),
            )
            self._p.start()
            self._task = self._p.add_task("runs", total=self.total, completed=done, rate="")

    def rates(self) -> tuple[float, float, float]:
        dt = max(time.perf_counter() - self.t0, 1e-9)
        runs = self.done - self.done0
        return dt, runs / dt, runs * self.plan.steps_per_run / dt

    def advance(self, n: int) -> None:
        self.done += n
        if self._p is not None:
            _, rps, sps = self.rates()
            self._p.update(
                self._task, advance=n, rate=f"{rps:,.1f} runs/s  {sps / 1e6:,.2f} M arm-steps/s"
            )

    def close(self) -> None:
        if self._p is not None:
            self._p.stop()
            self._p = None


# --------------------------------------------------------------------------- execution


_RUNS_PER_THREAD = 512


def _groups(plan: Plan, chunks: list[int], threads: int | None) -> Iterable[list[int]]:
    """Consecutive chunks simulated in one batch: at least ``_RUNS_PER_THREAD`` runs per
    thread, so that every thread has several blocks of the loop and the per-call setup is
    shared."""
    import numba

    n_threads = threads or numba.get_num_threads()
    target = max(plan.study.chunk_size, _RUNS_PER_THREAD * n_threads)
    group: list[int] = []
    size = 0
    for c in chunks:
        a, b = plan.study.chunk_bounds(c)
        group.append(c)
        size += b - a
        if size >= target:
            yield group
            group, size = [], 0
    if group:
        yield group


def _sampling_warning(plan: Plan) -> str | None:
    """The controller's sampling-rate warning for the base run or any check run."""
    builder = plan.builder()
    for index in [None, *plan.study.validation_indices()]:
        try:
            if index is None:
                run, config = plan.base.to_run(), plan.config()
            else:
                run, config = builder.slow(plan.study.realise(index)[1])
        except (ArmlabError, ValueError, TypeError):  # pragma: no cover - checked by the plan
            continue
        msg = run.controller.sampling_warning(config.period)
        if msg:
            return msg if index is None else f"run {index} (and maybe others): {msg}"
    return None


def run_sweep(
    study: Path,
    out: Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    progress: bool = True,
    threads: int | None = None,
    on_chunk: Callable[[int], None] | None = None,
    connect_timeout: float = 10.0,
) -> Path:
    """Run the study file ``study`` into folder ``out``; return ``out / "runs.parquet"``.

    Parameters
    ----------
    study : Path
        Study file (TOML, see ``docs/sweeps.md``).
    out : Path
        Output folder: ``manifest.json``, ``chunks/``, ``runs.parquet``, ``summary.json``,
        ``summary.md``, figures and ``worst/`` (the worst runs as scenario files).
    workers : int, optional
        Start a local Dask cluster of this many single-threaded worker processes.
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://host:port``).
    resume : bool
        Continue the sweep already in ``out`` (same study), skipping finished chunks.
    progress : bool
        Show a progress display and print the summary.
    threads : int, optional
        numba threads of an in-process sweep (default: all cores).
    on_chunk : callable, optional
        Called with each chunk number once its file is written (for tools and tests).
    connect_timeout : float
        Seconds to wait for the ``scheduler`` (s).

    Raises
    ------
    ScenarioError
        The study is invalid.
    ResumeError
        ``out`` is not a folder this sweep can use: it holds another sweep, or holds this
        one and ``resume`` is false.
    SchedulerError
        The scheduler cannot be reached.

    All three are raised before anything is written: no folder, manifest or run.
    """
    if workers is not None and scheduler is not None:
        raise ScenarioError("give either `workers` or `scheduler`, not both")
    if workers is not None and workers < 1:
        raise ScenarioError(f"`workers` must be >= 1, got {workers}")
    study_path = Path(study)
    out = Path(out)
    # every check before the first side effect: the study, its runs, the output folder
    # and the scheduler are known to be good before a folder or manifest is written
    st, text = load_study(study_path)
    plan = make_plan(st, text, study_path)
    check_out(plan, out, resume)
    todo = _pending(plan, out)
    session = None
    if todo and (workers is not None or scheduler is not None):
        from armlab.batch.dask_backend import connect

        session = connect(workers=workers, scheduler=scheduler, timeout=connect_timeout)
    try:
        msg = _sampling_warning(plan)
        if msg:
            from armlab.errors import SamplingWarning

            warnings.warn(msg, SamplingWarning, stacklevel=2)
        todo = _prepare_out(plan, out, resume)
        done = plan.n_runs - sum(b - a for a, b in map(st.chunk_bounds, todo))
        bar = _Progress(plan, done, progress)
        t0 = time.perf_counter()

        def saved(chunk: int, table) -> None:
            _save_chunk(plan, out, chunk, table)
            bar.advance(table.num_rows)
            if on_chunk is not None:
                on_chunk(chunk)

        try:
            if todo and session is not None:
                from armlab.batch.dask_backend import run_dask

                run_dask(plan, todo, saved, session)
            elif todo:
                for group in _groups(plan, todo, threads):
                    for c, t in zip(group, run_chunks(plan, group, threads), strict=True):
                        saved(c, t)
        finally:
            bar.close()
    finally:
        if session is not None:
            session.close()
    _, rps, sps = bar.rates()
    table = combine(plan, out)
    from armlab.batch.summary import write_summary

    throughput = {
        "runs_this_session": bar.done - bar.done0,
        "seconds": round(time.perf_counter() - t0, 3),
        "runs_per_s": rps,
        "arm_steps_per_s": sps,
        "steps_per_run": plan.steps_per_run,
        "varies_sim": plan.varies_sim,
        "backend": "dask-scheduler"
        if scheduler
        else (f"dask-local-{workers}" if workers else "in-process"),
    }
    summary = write_summary(plan, table, out, throughput=throughput)
    if progress:
        _print_summary(summary, out)
    return out / RUNS


def _print_summary(summary: dict[str, Any], out: Path) -> None:
    from rich.console import Console

    from armlab.batch.summary import headline

    c = Console()
    tp = summary["throughput"]
    counts = ", ".join(f"{k}: {v}" for k, v in summary["status"].items() if v)
    c.print(f"[bold]{summary['n_runs']}[/] runs ({counts})", soft_wrap=True)
    c.print(headline(summary), soft_wrap=True)
    c.print(f"criterion: {summary['passed']['criterion']}", soft_wrap=True)
    if tp["runs_this_session"]:
        c.print(
            f"throughput: {tp['runs_per_s']:,.1f} runs/s, {tp['arm_steps_per_s']:,.3g} "
            f"arm-steps/s ({tp['runs_this_session']} runs in {tp['seconds']:.2f} s, "
            f"{tp['backend']})"
        )
    if summary.get("worst"):
        c.print(f"replay a worst run from {out}:", soft_wrap=True)
    for w in summary.get("worst", [])[:5]:
        c.print(f"  run {w['index']}: {w['replay']}", soft_wrap=True)
    c.print(f"results: {out / RUNS}, summary: {out / 'summary.md'}")


def load_plan(out: Path) -> Plan:
    """The plan of the sweep in folder ``out``, from the study text in its manifest.

    ``load_plan(out).scenario(index)`` is the realised scenario of any run (``.to_toml()``
    writes it as a file for ``armlab simulate``).
    """
    import tomllib

    from armlab.batch.study import parse_study

    try:
        man = json.loads((Path(out) / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:
        raise ResumeError(f"{out} is not a sweep folder ({MANIFEST}: {e})") from None
    if man.get("format") != FORMAT:
        raise ResumeError(
            f"{out} holds a sweep of table format {man.get('format')} (armlab "
            f"{man.get('armlab_version')}); this armlab draws and reads format {FORMAT}, so "
            "its runs would not be the rows of that table: replay them with that armlab"
        )
    st = parse_study(tomllib.loads(man["study_toml"]), repr(man["study_file"]))
    return make_plan(st, man["study_toml"], man["study_file"])
