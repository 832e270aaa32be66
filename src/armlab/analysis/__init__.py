"""Predictions of the chattering of the sign-switch SMC (``docs/chattering.md``).

* :class:`JointLoop` (:mod:`armlab.analysis.plant`): one joint's loop linearised at an
  operating point, with actuator, delay and the zero-order hold;
* :func:`describing_function`, :func:`lprs`, :func:`lprs_oscillation`
  (:mod:`armlab.analysis.relay`): the harmonic balance and Boiko's exact LPRS;
* :mod:`armlab.analysis.table`: predicted against simulated chattering of the full arm
  (``python -m armlab.analysis.table``);
* :mod:`armlab.analysis.study`: the chattering study with maps and a report
  (``python -m armlab.analysis.study``), and the boundary-layer criterion.
"""

from armlab.analysis.plant import ACTUATORS, JointLoop
from armlab.analysis.relay import (
    Oscillation,
    describing_function,
    lprs,
    lprs_oscillation,
    waveform,
)

#: Names of the two runnable modules, imported on first use (PEP 562): imported here, they
#: would be in ``sys.modules`` before ``python -m armlab.analysis.table`` runs them, and
#: runpy warns of that.
_LAZY = {
    "boundary_layer_criterion": "study",
    "run_study": "study",
    "compare_case": "table",
    "comparison_table": "table",
}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f"armlab.analysis.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'armlab.analysis' has no attribute {name!r}")


__all__ = [
    "ACTUATORS",
    "JointLoop",
    "Oscillation",
    "boundary_layer_criterion",
    "compare_case",
    "comparison_table",
    "describing_function",
    "lprs",
    "lprs_oscillation",
    "run_study",
    "waveform",
]
