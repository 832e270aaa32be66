"""Shared helpers of the sweep tests: tiny, fast studies (0.5 s runs at 2 kHz)."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

#: A small study: 3 masses x 2 amplitudes x 2 random samples = 12 runs, chunks of 5.
SMALL = """
name = "small"
base = "thesis_dist3"
root_seed = 7
n_samples = 2
chunk_size = 5

[overrides]
"sim.t_final" = 0.5
"sim.transient" = 0.25
"sim.dt" = 2e-4
"sim.control_rate" = 5000.0

[[grid]]
path = "plant.m1"
values = [0.5, 0.7, 1.2]

[[grid]]
name = "amplitude"
path = ["disturbance.d1.low", "disturbance.d1.high"]
scale = [-1.0, 1.0]
values = [2.0, 12.0]

[[random]]
path = "seed"
distribution = "integers"

[[random]]
path = "controller.K"
distribution = "uniform"
low = [20.0, 15.0]
high = [28.0, 23.0]

[success]
max_error_after = 0.05

[summary]
map = ["plant.m1", "amplitude"]
worst = 3
"""


def write_study(folder: Path, text: str = SMALL, name: str = "study.toml") -> Path:
    path = Path(folder) / name
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


@pytest.fixture
def small_study(tmp_path: Path) -> Path:
    return write_study(tmp_path)


def read_rows(path: Path):
    import pyarrow.parquet as pq

    return pq.read_table(path)


def assert_same_rows(a, b) -> None:
    """Same columns, types and values bit for bit (NaN where the other has NaN)."""
    import pandas as pd

    assert a.schema.remove_metadata() == b.schema.remove_metadata()
    pd.testing.assert_frame_equal(a.to_pandas(), b.to_pandas(), check_exact=True)
