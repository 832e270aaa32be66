"""The controller interface and the registry of controllers by name.

A controller is a frozen dataclass of its parameters (units in its docstring) plus a
compiled law (see :mod:`armlab.control._law` for the law's argument order).  To add one:

1. write a module ``armlab/control/<name>.py`` with a numba ``law`` function;
2. subclass :class:`Controller`, set ``name``, ``law``, ``state_names`` and implement
   :meth:`Controller.param_row` (and :meth:`Controller.initial_state` if it has state);
3. decorate the class with :func:`register`.

The simulator never changes: it compiles its one loop with the new law.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from armlab.errors import ParameterError
from armlab.model import TwoLinkArm
from armlab.model.dynamics import plant_row

_REGISTRY: dict[str, type[Controller]] = {}


def pair(name: str, value: Any, *, positive: bool = True, allow_zero: bool = False) -> tuple:
    """Validate a per-joint parameter: a number (both joints) or a pair of numbers."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        value = (value, value)
    try:
        v = tuple(float(x) for x in value)
    except (TypeError, ValueError):
        raise ParameterError(
            f"`{name}` must be a number or a pair of numbers, got {value!r}"
        ) from None
    if len(v) != 2:
        raise ParameterError(f"`{name}` must have 2 entries (joint 1, joint 2), got {value!r}")
    for x in v:
        if not math.isfinite(x):
            raise ParameterError(f"`{name}` must be finite, got {value!r}")
        if positive and (x < 0 or (x == 0 and not allow_zero)):
            bound = ">= 0" if allow_zero else "> 0"
            raise ParameterError(f"`{name}` entries must be {bound}, got {value!r}")
    return v


def scalar(name: str, value: Any, *, unit: str = "", allow_zero: bool = False) -> float:
    """Validate a scalar parameter: a finite number > 0 (or >= 0), not a bool."""
    bound = ">= 0" if allow_zero else "> 0"
    ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or value < 0 or (value == 0 and not allow_zero):
        suffix = f" ({unit})" if unit else ""
        raise ParameterError(f"`{name}` must be a finite number {bound}{suffix}, got {value!r}")
    return float(value)


@dataclass(frozen=True, kw_only=True)
class Controller:
    """Base class of all controllers.

    Parameters
    ----------
    nominal : TwoLinkArm
        The controller's own model of the arm (may differ from the plant).

    Notes
    -----
    Rules for implementers (as SciPy's ``OdeSolver`` states them):

    * ``param_row()`` returns a 1-D float array; rows 0-8 are ``plant_row(self.nominal)``
      when the law uses the nominal model (helpers in :mod:`armlab.control._nominal`).
    * ``initial_state(q0, qd0, ref0)`` returns the state column (length
      ``len(state_names)``), computed only from what the controller measures at t = 0.
    * ``boundary()`` is the boundary-layer width per joint (rad/s) used by the
      reaching-time metric, NaN for controllers without a sliding variable.
    * ``loop_rate()`` is the largest rate (1/s) of the linearised sampled loop; the
      simulator warns when ``T * loop_rate() > 1`` (SPEC section 3).
    """

    name: ClassVar[str] = ""
    law: ClassVar[Callable]
    state_names: ClassVar[tuple[str, ...]] = ()
    nominal: TwoLinkArm = field(default_factory=TwoLinkArm)

    def param_row(self) -> np.ndarray:
        """Parameters of the law as one float64 column (see class notes)."""
        raise NotImplementedError

    def initial_state(self, q0: np.ndarray, qd0: np.ndarray, ref0: np.ndarray) -> np.ndarray:
        """Initial controller state from q0 (rad), qd0 (rad/s) and ref0 (6,) at t = 0."""
        return np.zeros(len(self.state_names))

    def compiled_law(self) -> Callable:
        """The numba law this instance runs (default: the class's ``law``).

        A class may have several laws (e.g. one per switching function) so that each
        compiled loop contains only the arithmetic it needs; one batch runs one law.
        """
        return type(self).law

    def boundary(self) -> np.ndarray:
        """Boundary-layer width per joint (rad/s); NaN when there is no sliding variable."""
        return np.full(2, np.nan)

    def loop_rate(self) -> float | None:
        """Largest rate (1/s) of the linearised sampled loop, or None if not applicable."""
        return None

    def sampling_warning(self, period: float) -> str | None:
        """A message if the control ``period`` (s) is too long for the gains, else None."""
        rate = self.loop_rate()
        if rate is None or period * rate <= 1.0:
            return None
        return (
            f"control period {period:g} s is too long for the gains of `{self.name}`: "
            f"T * rate = {period * rate:.2f} (rate {rate:.0f} 1/s); the sampled loop "
            f"is smooth only while this stays well below 2 (SPEC section 3). "
            f"Use a control rate of at least {2.0 * rate:.0f} Hz or lower the gains."
        )

    def nominal_row(self) -> np.ndarray:
        """``plant_row(self.nominal)``: rows 0-8 of :meth:`param_row`."""
        return plant_row(self.nominal)

    def to_dict(self) -> dict[str, Any]:
        """The controller as a scenario-file table (``type`` plus its parameters)."""
        out: dict[str, Any] = {"type": self.name}
        for f in dataclasses.fields(self):
            if f.name == "nominal":
                continue
            v = getattr(self, f.name)
            out[f.name] = list(v) if isinstance(v, tuple) else v
        return out

    @classmethod
    def from_params(cls, nominal: TwoLinkArm | None = None, **params: Any) -> Controller:
        """Build from scenario-file parameters; unknown keys raise ParameterError."""
        names = {f.name for f in dataclasses.fields(cls)} - {"nominal"}
        unknown = sorted(set(params) - names)
        if unknown:
            raise ParameterError(
                f"unknown parameter `{unknown[0]}` for controller `{cls.name}`; "
                f"allowed: {', '.join(sorted(names))}"
            )
        if nominal is not None:
            params["nominal"] = nominal
        return cls(**params)


def register(cls: type[Controller]) -> type[Controller]:
    """Class decorator adding a controller to the registry under ``cls.name``."""
    if not cls.name:
        raise TypeError(f"{cls.__name__} has no `name`")
    _REGISTRY[cls.name] = cls
    return cls


def available() -> list[str]:
    """Names of all registered controllers, sorted."""
    _load_builtin()
    return sorted(_REGISTRY)


def controller_class(name: str) -> type[Controller]:
    """The registered class called ``name``; ParameterError naming the choices otherwise."""
    _load_builtin()
    try:
        return _REGISTRY[name]
    except KeyError:
        raise ParameterError(
            f"unknown controller `{name}`; available: {', '.join(sorted(_REGISTRY))}"
        ) from None


def make_controller(name: str, nominal: TwoLinkArm | None = None, **params: Any) -> Controller:
    """Build the controller ``name`` with ``params`` (see each class for its fields)."""
    return controller_class(name).from_params(nominal, **params)


def stack_params(controllers: Sequence[Controller]) -> np.ndarray:
    """Parameter columns of a batch of controllers of one class, shape (n_params, N)."""
    rows = [np.asarray(c.param_row(), dtype=np.float64) for c in controllers]
    return np.ascontiguousarray(np.stack(rows, axis=1))


def _load_builtin() -> None:
    import armlab.control  # noqa: F401  (registers the built-in controllers)
