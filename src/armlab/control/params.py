"""Declared controller parameters and state: one declaration, read by everything else.

A controller declares each parameter once, as a class attribute made by :func:`param`,
and each internal state by :func:`state` (as Drake's ``DeclareNumericParameter`` /
``DeclareDiscreteState``)::

    class MySMC(Controller):
        name = "my_smc"
        K = param((24.0, 19.0), unit="N m", per_joint=True, low=0.0, low_open=True,
                  tune=(1.0, 200.0), scale="log", doc="switching gain")
        integral = state(per_joint=True, unit="rad s", doc="integral of the error")

From that one declaration armlab generates: the dataclass field and its validation (the
error names the parameter, the value and the allowed range), the parameter rows of the
compiled law (:func:`param_layout`), the law's by-name access (``c.p.K[j]``, see
:mod:`armlab.control._law`), the ``show --resolved`` comments, the docs tables
(:func:`markdown_table`) and the search space of ``armlab tune`` (``tune``, ``scale``).

Per-joint values are vectors over the arm's joints (length ``nominal.n_joints``); a scalar
given for a per-joint parameter is used for every joint.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from armlab.errors import ParameterError

SCALES = ("linear", "log")


@dataclass(frozen=True)
class ParamSpec:
    """One declared parameter (see :func:`param` for the fields)."""

    default: Any
    unit: str = ""
    doc: str = ""
    per_joint: bool = False
    low: float = -math.inf
    high: float = math.inf
    low_open: bool = False
    high_open: bool = False
    allow_inf: bool = False
    choices: tuple | None = None
    length: int | None = None
    tune: tuple[float, float] | None = None
    scale: str = "linear"
    static: bool = False
    integer: bool = False
    name: str = ""

    @property
    def kind(self) -> str:
        """``"choice"`` (choices or bool), ``"joint"`` (per joint), ``"vector"`` (fixed
        length) or ``"scalar"``."""
        if self.choices is not None:
            return "choice"
        if self.per_joint:
            return "joint"
        if self.length is not None:
            return "vector"
        return "scalar"

    @property
    def tunable(self) -> bool:
        """Whether ``armlab tune`` may search this parameter (it has a ``tune`` range)."""
        return self.tune is not None

    def n_rows(self, n_joints: int) -> int:
        """Rows of the parameter matrix this parameter occupies."""
        if self.kind == "joint":
            return n_joints
        if self.kind == "vector":
            return int(self.length)
        return 1

    def allowed(self) -> str:
        """The allowed values in words, for messages and docs."""
        if self.choices is not None:
            return "one of " + ", ".join(str(c).lower() if isinstance(c, bool) else str(c)
                                         for c in self.choices)  # fmt: skip
        lo = "(" if self.low_open or (math.isinf(self.low) and not self.allow_inf) else "["
        hi = ")" if self.high_open or (math.isinf(self.high) and not self.allow_inf) else "]"
        return f"{lo}{_fmt(self.low)}, {_fmt(self.high)}{hi}"

    def validate(self, value: Any, n_joints: int) -> Any:
        """Return the value in canonical form (float, tuple of floats, or a choice);
        :class:`ParameterError` naming the parameter, the value and what is allowed."""
        if self.choices is not None:
            if isinstance(value, bool) != isinstance(self.choices[0], bool) or (
                value not in self.choices
            ):
                raise ParameterError(
                    f"`{self.name}` must be {self.allowed()}, got {value!r}"
                )
            return value
        if self.kind == "scalar":
            return self._number(value, value)
        n = n_joints if self.kind == "joint" else int(self.length)
        given = value  # what the user wrote, for messages
        if self.kind == "joint" and _is_number(value):
            value = (value,) * n
        if isinstance(value, str | bytes) or not isinstance(value, Sequence | tuple):
            try:
                value = tuple(value)
            except TypeError:
                what = "a number or a list of numbers" if self.kind == "joint" else "a list"
                raise ParameterError(
                    f"`{self.name}` must be {what} ({n} entries), got {value!r}"
                ) from None
        if len(value) != n:
            per = " (one per joint)" if self.kind == "joint" else ""
            raise ParameterError(
                f"`{self.name}` must have {n} entries{per}, got {len(value)}: {value!r}"
            )
        return tuple(self._number(v, given) for v in value)

    def _number(self, v: Any, whole: Any) -> float:
        unit = f" ({self.unit})" if self.unit else ""
        if self.integer:
            if isinstance(v, bool) or not isinstance(v, int):
                raise ParameterError(f"`{self.name}` must be a whole number, got {whole!r}")
            if not self.low <= v <= self.high:
                raise ParameterError(f"`{self.name}` must be in {self.allowed()}, got {whole!r}")
            return v
        if not _is_number(v):
            raise ParameterError(f"`{self.name}` must be a number{unit}, got {whole!r}")
        x = float(v)
        if math.isnan(x) or (math.isinf(x) and not self.allow_inf):
            raise ParameterError(f"`{self.name}` must be finite{unit}, got {whole!r}")
        bad_lo = x < self.low or (self.low_open and x == self.low)
        bad_hi = x > self.high or (self.high_open and x == self.high)
        if bad_lo or bad_hi:
            raise ParameterError(
                f"`{self.name}` must be in {self.allowed()}{unit}, got {whole!r}"
            )
        return x

    def encode(self, value: Any) -> list[float]:
        """The validated value as parameter rows (a choice as its index)."""
        if self.choices is not None:
            return [float(self.choices.index(value))]
        if isinstance(value, tuple):
            return [float(v) for v in value]
        return [float(value)]


@dataclass(frozen=True)
class StateSpec:
    """One declared state (see :func:`state`)."""

    unit: str = ""
    doc: str = ""
    per_joint: bool = False
    length: int | None = None
    name: str = ""

    @property
    def kind(self) -> str:
        """``"joint"``, ``"vector"`` or ``"scalar"``."""
        if self.per_joint:
            return "joint"
        return "vector" if self.length is not None else "scalar"

    def n_rows(self, n_joints: int) -> int:
        """Rows of the state matrix this state occupies."""
        if self.per_joint:
            return n_joints
        return int(self.length) if self.length is not None else 1


def param(
    default: Any,
    *,
    unit: str = "",
    doc: str = "",
    per_joint: bool = False,
    low: float = -math.inf,
    high: float = math.inf,
    low_open: bool = False,
    high_open: bool = False,
    allow_inf: bool = False,
    choices: Sequence | None = None,
    length: int | None = None,
    tune: tuple[float, float] | None = None,
    scale: str = "linear",
    static: bool = False,
    integer: bool = False,
) -> Any:
    """Declare a controller parameter (a class attribute of a :class:`Controller`).

    Parameters
    ----------
    default : float, tuple, str or bool
        Default value; for ``per_joint`` a number (every joint) or one entry per joint.
    unit : str
        Physical unit, e.g. ``"N m"``, ``"1/s"`` (shown in docs, messages and listings).
    doc : str
        One line saying what the parameter is.
    per_joint : bool
        A vector over the arm's joints (the law reads ``c.p.NAME[j]``).
    low, high : float
        Allowed range (inclusive unless ``low_open`` / ``high_open``).
    allow_inf : bool
        Accept ``inf`` (e.g. "no limit").
    choices : sequence, optional
        The allowed values of a discrete parameter (strings or booleans); the law reads the
        index of the value (``c.p.NAME == "sat"`` compares by name).
    length : int, optional
        A vector of fixed length not tied to the joints (``c.p.NAME[k]``).
    tune : (float, float), optional
        The search range of ``armlab tune``; ``None`` for a parameter that is not tunable.
    scale : {"linear", "log"}
        Search scale of ``armlab tune``.
    static : bool
        For a choice: compile one loop per value, so that each loop holds only the
        arithmetic of its branch (``c.p.NAME == "tanh"`` is decided at compile time).
    integer : bool
        A whole number (stored as a float row).
    """
    if isinstance(default, bool) and choices is None:
        choices = (False, True)
    if scale not in SCALES:
        raise ValueError(f"`scale` must be one of {SCALES}, got {scale!r}")
    if tune is not None:
        lo, hi = (float(x) for x in tune)
        if not lo < hi or (scale == "log" and lo <= 0):
            raise ValueError(f"`tune` range {tune!r} must have low < high (> 0 on a log scale)")
        tune = (lo, hi)
    return ParamSpec(
        default=default, unit=unit, doc=doc, per_joint=per_joint, low=float(low),
        high=float(high), low_open=low_open, high_open=high_open, allow_inf=allow_inf,
        choices=tuple(choices) if choices is not None else None, length=length, tune=tune,
        scale=scale, static=static, integer=integer,
    )  # fmt: skip


def state(*, unit: str = "", doc: str = "", per_joint: bool = False,
          length: int | None = None) -> Any:  # fmt: skip
    """Declare a controller state (a class attribute of a :class:`Controller`).

    Parameters
    ----------
    unit : str
        Physical unit of the state.
    doc : str
        One line saying what it holds.
    per_joint : bool
        A vector over the joints (the law reads and writes ``c.x.NAME[j]``).
    length : int, optional
        A vector of fixed length (``c.x.NAME[k]``).
    """
    return StateSpec(unit=unit, doc=doc, per_joint=per_joint, length=length)


@dataclass(frozen=True)
class Layout:
    """Where each declared parameter and state lives in the law's rows.

    ``params[name] = (first_row, n_rows)`` counts from the first row after the nominal
    model's rows (:data:`N_NOMINAL_ROWS`); ``states[name] = (first_row, n_rows)``.
    """

    params: dict[str, tuple[int, int]]
    states: dict[str, tuple[int, int]]
    n_param_rows: int
    n_state_rows: int


#: Rows of the controller's nominal arm at the top of every parameter column:
#: the 9 lumped plant numbers (``PLANT_FIELDS``), ``g`` (m/s^2) and the 5 base parameters
#: of the regressor (:meth:`armlab.model.TwoLinkArm.parameters`).
N_NOMINAL_ROWS = 15


def param_layout(specs: dict[str, ParamSpec], states: dict[str, StateSpec],
                 n_joints: int) -> Layout:  # fmt: skip
    """Rows of every parameter (after the nominal rows) and state, in declaration order."""
    p: dict[str, tuple[int, int]] = {}
    row = N_NOMINAL_ROWS
    for name, s in specs.items():
        p[name] = (row, s.n_rows(n_joints))
        row += s.n_rows(n_joints)
    x: dict[str, tuple[int, int]] = {}
    srow = 0
    for name, s in states.items():
        x[name] = (srow, s.n_rows(n_joints))
        srow += s.n_rows(n_joints)
    return Layout(params=p, states=x, n_param_rows=row, n_state_rows=srow)


def collect(cls: type) -> tuple[dict[str, ParamSpec], dict[str, StateSpec]]:
    """The parameter and state declarations of ``cls`` and its bases, in order."""
    params: dict[str, ParamSpec] = {}
    states: dict[str, StateSpec] = {}
    for klass in reversed(cls.__mro__):
        for name, v in vars(klass).items():
            if isinstance(v, ParamSpec):
                params[name] = dataclasses.replace(v, name=name)
            elif isinstance(v, StateSpec):
                states[name] = dataclasses.replace(v, name=name)
            elif isinstance(v, dataclasses.Field) and "armlab_param" in v.metadata:
                params[name] = v.metadata["armlab_param"]
    return params, states


def markdown_table(params: dict[str, ParamSpec]) -> str:
    """A Markdown table of the parameters (name, unit, default, allowed, tuning)."""
    rows = ["| parameter | unit | default | allowed | tune | meaning |",
            "|---|---|---|---|---|---|"]  # fmt: skip
    for name, s in params.items():
        tune = f"{_fmt(s.tune[0])} .. {_fmt(s.tune[1])} ({s.scale})" if s.tune else "no"
        per = " per joint" if s.per_joint else ""
        rows.append(
            f"| `{name}` | {s.unit or '-'} | {_fmt(s.default)} | {s.allowed()}{per} | "
            f"{tune} | {s.doc} |"
        )
    return "\n".join(rows)


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _fmt(v: Any) -> str:
    if isinstance(v, tuple):
        return "(" + ", ".join(_fmt(x) for x in v) + ")"
    if isinstance(v, float):
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return f"{v:g}"
    return repr(v) if isinstance(v, str) else str(v)
