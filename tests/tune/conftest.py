"""A tiny tune study (4 members of 0.5 s at 1 kHz) written into a test's folder."""

from __future__ import annotations

from pathlib import Path

import pytest

#: Two groups: 3 tracking members (random disturbance seed and link-2 mass) and one
#: regulation member; a peak-torque constraint and a hold-still constraint.
TINY = """
name = "tiny"
controller = "smc"
trials = {trials}
batch = {batch}
sampler = "{sampler}"
[params]
K = {{}}
lam = {{ low = 1.0, high = 20.0 }}
phi = {{ tie = true, low = 0.02, high = 1.0 }}
[fixed]
switch = "sat"
[[ensemble]]
name = "tracking"
base = "thesis_dist3"
n_samples = 3
[ensemble.overrides]
"sim.t_final" = {t_final}
"sim.transient" = 0.25
"sim.dt" = 1e-3
"sim.control_rate" = 1e3
[[ensemble.random]]
path = "seed"
distribution = "integers"
[[ensemble.random]]
path = "plant.m2"
distribution = "uniform"
low = 0.4
high = 0.8
[[ensemble]]
name = "hold"
base = "hold_fixed"
[ensemble.overrides]
"sim.t_final" = {t_final}
"sim.transient" = 0.25
"sim.dt" = 1e-3
"sim.control_rate" = 1e3
{objective}
[[constraints]]
metric = "peak_torque"
below = {peak}
[[constraints]]
metric = "max_error_after"
below = 0.05
group = "hold"
"""

SINGLE = """
[objective]
risk = "cvar"
alpha = 0.5
terms = { rms_error_after = 1.0, torque_variation = 1e-5 }
"""

MULTI = """
[[objectives]]
name = "tracking"
terms = { rms_error_after = 1.0 }
risk = "mean"
[[objectives]]
name = "chattering"
terms = { torque_variation = 1.0 }
risk = "max"
"""


def write_study(folder: Path, *, trials: int = 12, batch: int = 4, sampler: str = "tpe",
                multi: bool = False, peak: float = 45.0, t_final: float = 0.5) -> Path:  # fmt: skip
    path = folder / "study.toml"
    text = TINY.format(trials=trials, batch=batch, sampler=sampler, peak=peak,
                       t_final=t_final, objective=MULTI if multi else SINGLE)  # fmt: skip
    path.write_text(text, encoding="utf-8")
    return path


@pytest.fixture
def tiny_study(tmp_path: Path) -> Path:
    return write_study(tmp_path)
