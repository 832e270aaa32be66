"""Write ``builtin_v01.npz``: today's numbers of every built-in controller, frozen.

The record is the reference that a rewrite of the controllers (how they declare their
parameters, how their laws are compiled into the loop) must reproduce bit for bit;
``tests/sim/test_builtin_record.py`` re-runs the same simulations and compares.

Made from the ``src/`` of commit ``9a2cc79965002ca3a9bb03428b55d16ca6deb4f5``
("sim.status: the status texts of a run, defined once"; the script warns when ``src/``
differs from it) on an x86-64 host with FMA and AVX-512 (512-bit vectors),
numba 0.68.1, NumPy and SciPy of the project virtual environment.  Run it again only to start a new
record under a new file name (it will not overwrite one without ``--force``), never to
make a failing comparison pass::

    PYTHONPATH=src python tests/data/make_builtin_record.py

What is simulated, for each entry of :func:`entries` (every registered controller with
its defaults, and ``smc`` with ``switch="sign"`` and ``switch="tanh"``): the seven thesis
cases (``armlab.scenarios.THESIS_CASES``) with their controller replaced by
``make_controller(name, nominal, **params)`` (the nominal arm of the case), as
``tests/control/test_conformance.py`` does, in one :func:`armlab.sim.simulate_batch` call
of 2 s (``SimConfig(t_final=2.0, transient=1.0)``, 10 kHz) recording every
``RECORD_STRIDE``-th control sample.  What is stored, per entry ``<label>``:

=====================================  ===============  ===============================
key                                    shape            content
=====================================  ===============  ===============================
``<label>/metric/<name>``              (7, 2)           every metric of the batch
``<label>/final_state``                (7, 4)           q1, q2 (rad), qd1, qd2 (rad/s)
``<label>/final_controller_state``     (n_state, 7)     rows ``state_names``
``<label>/status``                     (7,)             0 for success
``<label>/trajectories``               (16, 41, 7)      rows ``loop.REC_FIELDS``
=====================================  ===============  ===============================

The trajectories keep every ``KEEP``-th recorded sample (every 0.05 s, both ends
included): all 401 recorded samples of 16 entries are 3.6 MB even compressed (float64
states do not compress), against a budget well under 1 MB; the metrics, which sum every
sample, and the final states catch a change anywhere in the run, the kept samples say
when it began.  Once: ``t`` (41,) s and ``meta/*`` (labels, controller names and
parameters as JSON, cases, settings, commit, whether the host had FMA).  All floats are
float64, stored losslessly (``np.savez_compressed``).
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np

COMMIT = "9a2cc79965002ca3a9bb03428b55d16ca6deb4f5"
RECORD = Path(__file__).with_name("builtin_v01.npz")
T_FINAL = 2.0  # s
TRANSIENT = 1.0  # s
RECORD_STRIDE = 50  # control samples between recorded ones
KEEP = 10  # recorded samples between stored ones


def entries() -> dict[str, tuple[str, dict[str, Any]]]:
    """``label -> (controller name, parameters)``: every registered controller with its
    defaults, and the two other switching functions of ``smc``."""
    from armlab.control import available

    out: dict[str, tuple[str, dict[str, Any]]] = {name: (name, {}) for name in available()}
    out["smc_sign"] = ("smc", {"switch": "sign"})
    out["smc_tanh"] = ("smc", {"switch": "tanh"})
    return out


def simulate_entry(name: str, params: dict[str, Any]):
    """The ``BatchResult`` of the seven thesis cases under ``make_controller(name,
    nominal, **params)``."""
    from armlab.control import make_controller
    from armlab.scenarios import THESIS_CASES, load_scenario
    from armlab.sim import SimConfig, simulate_batch

    runs = []
    for case in THESIS_CASES:
        run = load_scenario(case).to_run()
        ctrl = make_controller(name, run.controller.nominal, **params)
        runs.append(dataclasses.replace(run, controller=ctrl))
    config = SimConfig(t_final=T_FINAL, transient=TRANSIENT)
    return simulate_batch(runs, config, record_stride=RECORD_STRIDE, warn=False)


def arrays_of(label: str, out) -> dict[str, np.ndarray]:
    """The arrays stored for one entry, keyed as in the record."""
    arrays = {f"{label}/metric/{k}": np.asarray(v) for k, v in out.metrics.items()}
    arrays[f"{label}/final_state"] = out.final_state
    arrays[f"{label}/final_controller_state"] = out.final_controller_state
    arrays[f"{label}/status"] = out.status
    arrays[f"{label}/trajectories"] = np.ascontiguousarray(out.trajectories[:, ::KEEP])
    return arrays


def host_has_fma() -> bool:
    """Whether numba compiles for a CPU with fused multiply-add (the loop contracts
    ``a * b + c`` into one where it can: other hardware gives other bits)."""
    from numba.core import config
    from numba.core.codegen import get_host_cpu_features

    return "+fma" in (config.CPU_FEATURES or get_host_cpu_features()).split(",")


def main() -> int:
    from armlab.scenarios import THESIS_CASES

    if RECORD.exists() and "--force" not in sys.argv[1:]:
        print(f"error: {RECORD.name} exists and is the frozen reference; write a new record "
              f"under a new name (or pass --force)", file=sys.stderr)  # fmt: skip
        return 2
    same = subprocess.run(["git", "diff", "--quiet", COMMIT, "--", "src"],
                          cwd=Path(__file__).parent, check=False)  # fmt: skip
    if same.returncode != 0:
        print(f"warning: src/ differs from commit {COMMIT}, which the record documents",
              file=sys.stderr)  # fmt: skip
    arrays: dict[str, np.ndarray] = {}
    table = entries()
    for label, (name, params) in table.items():
        out = simulate_entry(name, params)
        arrays.update(arrays_of(label, out))
        arrays["t"] = out.t[::KEEP]
        print(f"{label}: status {out.status.tolist()}", flush=True)
    arrays["meta/labels"] = np.array(list(table))
    arrays["meta/names"] = np.array([name for name, _ in table.values()])
    arrays["meta/params"] = np.array([json.dumps(params) for _, params in table.values()])
    arrays["meta/cases"] = np.array(THESIS_CASES)
    arrays["meta/commit"] = np.array(COMMIT)
    arrays["meta/settings"] = np.array([T_FINAL, TRANSIENT, RECORD_STRIDE, KEEP], dtype=float)
    arrays["meta/fma"] = np.array(host_has_fma())
    np.savez_compressed(RECORD, **arrays)
    print(f"wrote {RECORD} ({RECORD.stat().st_size / 1e3:.0f} kB)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
