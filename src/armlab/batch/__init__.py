"""Monte Carlo and grid sweeps over scenarios, in process or on Dask, resumable.

>>> from armlab.batch import run_sweep
>>> run_sweep(Path("study.toml"), Path("out"))          # doctest: +SKIP
PosixPath('out/runs.parquet')

* :mod:`armlab.batch.study` -- the study file (base scenario, grid axes, random inputs,
  success bounds), validated before any run starts;
* :mod:`armlab.batch.build` -- a chunk's runs from its input columns, one object per
  distinct value shared by the runs that have it;
* :mod:`armlab.batch.sweep` -- planning, checks, chunks, in-process execution, resume;
* :mod:`armlab.batch.dask_backend` -- chunks as Dask tasks (``--workers`` / ``--scheduler``);
* :mod:`armlab.batch.summary` -- runs per status, pass rate (Wilson interval), worst runs,
  and the figures (drawn by :mod:`armlab.plots.sweep`).

The study format is documented in ``docs/sweeps.md``; an example ships as
``armlab/batch/examples/mass_disturbance.toml`` (:func:`example_path`).
"""

from __future__ import annotations

from pathlib import Path

from armlab.batch.study import GridAxis, RandomVar, Study, load_study, parse_study
from armlab.batch.summary import wilson_interval, write_summary
from armlab.batch.sweep import Plan, ResumeError, load_plan, make_plan, run_chunk, run_sweep

__all__ = [
    "GridAxis",
    "Plan",
    "RandomVar",
    "ResumeError",
    "Study",
    "example_path",
    "load_plan",
    "load_study",
    "make_plan",
    "parse_study",
    "run_chunk",
    "run_sweep",
    "wilson_interval",
    "write_summary",
]


def example_path(name: str = "mass_disturbance") -> Path:
    """Path of a study shipped in ``armlab/batch/examples/`` (``name`` without ``.toml``)."""
    path = Path(__file__).parent / "examples" / f"{name}.toml"
    if not path.is_file():
        choices = sorted(p.stem for p in path.parent.glob("*.toml"))
        raise FileNotFoundError(f"no example study {name!r}; available: {', '.join(choices)}")
    return path
