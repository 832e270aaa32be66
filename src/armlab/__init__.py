"""armlab: design and test controllers of robot manipulators (see README.md).

The names most scripts need are here, imported on first use so that ``import armlab``
stays cheap:

>>> import armlab
>>> arm = armlab.TwoLinkArm()                                    # the thesis arm
>>> smc = armlab.make_controller("smc", arm, K=(24, 19))          # doctest: +SKIP
>>> result = armlab.load_scenario("thesis_fast").simulate()       # doctest: +SKIP

* :class:`TwoLinkArm` -- the arm: parameters, dynamics, kinematics (:mod:`armlab.model`);
* :func:`make_controller` -- a registered controller by name (:mod:`armlab.control`);
* :func:`load_scenario` -- a built-in scenario or a scenario file (:mod:`armlab.scenarios`);
* :func:`simulate`, :func:`simulate_batch` -- one run, or many in one compiled loop
  (:mod:`armlab.sim`).

The model and its equations: ``docs/model.md``.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"


#: Public name -> the module that defines it (imported on first access).
_LAZY: dict[str, str] = {
    "TwoLinkArm": "armlab.model",
    "make_controller": "armlab.control",
    "load_scenario": "armlab.scenarios",
    "simulate": "armlab.sim",
    "simulate_batch": "armlab.sim",
}

__all__ = ["TwoLinkArm", "__version__", "load_scenario", "make_controller", "simulate",
           "simulate_batch"]  # fmt: skip

if TYPE_CHECKING:  # pragma: no cover
    from armlab.control import make_controller
    from armlab.model import TwoLinkArm
    from armlab.scenarios import load_scenario
    from armlab.sim import simulate, simulate_batch


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'armlab' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
