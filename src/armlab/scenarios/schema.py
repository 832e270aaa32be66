"""The scenario schema: pydantic models of a scenario file and their validation.

A scenario file is TOML (format in ``docs/scenarios.md``).  The models here check its
structure (every table rejects unknown keys, numbers are numbers, strings are strings)
and then its meaning, by building the objects the simulator runs: the plant and the
nominal arm (:class:`~armlab.model.TwoLinkArm`), the controller
(:func:`~armlab.control.make_controller`), the reference
(:func:`~armlab.trajectory.reference_from_dict`), the disturbance
(:meth:`~armlab.disturbance.Disturbance.from_dict`) and the time settings
(:class:`~armlab.sim.SimConfig`).

Every problem becomes one :class:`~armlab.errors.ScenarioError` whose message names the key
path, the value and what is allowed::

    scenario.toml: `controller.K`: value [24] is invalid: must have 2 entries (joint 1, joint 2)

:func:`validate` is the one entry point that turns a plain dictionary into a
:class:`Scenario` with such messages; ``Scenario(**data)`` raises pydantic's own error.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
from collections.abc import Mapping
from typing import TYPE_CHECKING, Annotated, Any, ClassVar

import numpy as np
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    PrivateAttr,
    StrictInt,
    ValidationError,
    field_validator,
    model_validator,
)

from armlab.errors import ArmlabError, ParameterError, ScenarioError
from armlab.model import TwoLinkArm

if TYPE_CHECKING:  # pragma: no cover
    from armlab.control import Controller
    from armlab.disturbance import Disturbance
    from armlab.sim import Run, SimConfig, SimulationResult
    from armlab.trajectory import Reference

__all__ = [
    "ActuatorSpec",
    "ControllerSpec",
    "DelaySpec",
    "DisturbanceSpec",
    "InitialSpec",
    "PlantSpec",
    "Scenario",
    "SensorSpec",
    "SimSpec",
    "validate",
]

#: A number: under the models' strict mode a float field takes ints, never strings or bools.
Number = float
#: A per-joint pair ``[joint 1, joint 2]``.
Pair = Annotated[list[float], Field(min_length=2, max_length=2)]

_STRICT = ConfigDict(extra="forbid", strict=True, validate_default=True)


# --------------------------------------------------------------------------- errors


class _Invalid(ValueError):
    """A problem found while building a section; ``path`` is relative to the section."""

    def __init__(self, path: tuple[str | int, ...], detail: str, value: Any = None,
                 has_value: bool = False) -> None:  # fmt: skip
        super().__init__(detail)
        self.path = path
        self.detail = detail
        self.value = value
        self.has_value = has_value


def show(value: Any) -> str:
    """A value as it would be written in TOML (strings in double quotes)."""
    try:
        return _toml_value(value)
    except (ScenarioError, TypeError, ValueError, RecursionError):
        return repr(value)


def join_path(path: tuple[str | int, ...] | list[str | int]) -> str:
    """``("controller", "K", 0)`` -> ``"controller.K[0]"``."""
    out = ""
    for p in path:
        if isinstance(p, int):
            out += f"[{p}]"
        else:
            out += f".{p}" if out else str(p)
    return out


_NAME = re.compile(r"`([A-Za-z_][\w.]*(?:\[\d+\])*)`")
_INDEX = re.compile(r"\[(\d+)\]")


def _split(name: str) -> tuple[str | int, ...]:
    """``"q_start[0]"`` -> ``("q_start", 0)``; ``"a.b"`` -> ``("a", "b")``."""
    out: list[str | int] = []
    for part in name.split("."):
        base = _INDEX.split(part)
        out.append(base[0])
        out.extend(int(x) for x in base[1::2])
    return tuple(out)


def _lookup(data: Any, path: tuple[str | int, ...]) -> tuple[bool, Any]:
    cur = data
    for p in path:
        if isinstance(p, int) and isinstance(cur, list) and -len(cur) <= p < len(cur):
            cur = cur[p]
        elif isinstance(p, str) and isinstance(cur, Mapping) and p in cur:
            cur = cur[p]
        else:
            return False, None
    return True, cur


def rebase(exc: Exception, data: Any, prefix: tuple[str | int, ...] = ()) -> _Invalid:
    """Turn a domain error (``"`K` must have 2 entries, got [24]"``) into an :class:`_Invalid`.

    The first name in backticks that is a key of ``data`` (or already starts with the
    section ``prefix``) becomes the path; a leading ``"`name` "`` and a trailing
    ``", got ..."`` are dropped from the detail, since the message states the value itself.
    """
    msg = str(exc)
    for m in _NAME.finditer(msg):
        parts = _split(m.group(1))
        if prefix and parts[: len(prefix)] == prefix:
            rel = parts[len(prefix) :]
        else:
            rel = parts
        found, value = _lookup(data, rel)
        if not found:
            continue
        detail = msg
        rest = msg[m.end() :].lstrip(" :")
        if m.start() == 0 and rest[:1].isalpha():
            detail = re.sub(r",? got [^;]*$", "", rest)
        return _Invalid(rel, detail or msg, value, True)
    return _Invalid((), msg)


# --------------------------------------------------------------------------- sections

_ARM_HELP = {
    "m1": "mass of link 1 in kg, > 0",
    "m2": "mass of link 2 in kg, > 0",
    "l1": "length of link 1 in m, > 0",
    "l2": "length of link 2 in m, > 0",
    "lc1": "distance of the centre of mass of link 1 from joint 1 in m, in [0, l1] "
    "(omit for the tip, the thesis model)",
    "lc2": "distance of the centre of mass of link 2 from joint 2 in m, in [0, l2] "
    "(omit for the tip)",
    "I1": "inertia of link 1 about its centre of mass in kg m^2, >= 0",
    "I2": "inertia of link 2 about its centre of mass in kg m^2, >= 0",
    "payload": "point mass at the tip in kg, >= 0",
    "b1": "viscous friction of joint 1 in N m s/rad, >= 0",
    "b2": "viscous friction of joint 2 in N m s/rad, >= 0",
    "fc1": "Coulomb friction of joint 1 in N m, >= 0",
    "fc2": "Coulomb friction of joint 2 in N m, >= 0",
    "g": "gravitational acceleration in m/s^2, > 0",
}

_FRICTION_HELP = {
    "fs1": "Stribeck static friction level of joint 1 in N m, >= fc1 (0 or omit: off)",
    "fs2": "Stribeck static friction level of joint 2 in N m, >= fc2 (0 or omit: off)",
    "vs1": "Stribeck velocity of joint 1 in rad/s, > 0 (default 0.01)",
    "vs2": "Stribeck velocity of joint 2 in rad/s, > 0 (default 0.01)",
    "coulomb_eps": "regularisation of sign(qd) as tanh(qd/eps), both joints, in rad/s, >= 0 "
    "(0: the discontinuous sign)",
    "coulomb_eps1": "regularisation velocity of joint 1 in rad/s, >= 0",
    "coulomb_eps2": "regularisation velocity of joint 2 in rad/s, >= 0",
}
#: Keys of ``[plant]`` that are not fields of the arm but of its unmodelled friction.
FRICTION_KEYS = tuple(_FRICTION_HELP)


def _per_joint(v: Any) -> Any:
    """One number (both joints) or two, kept as written."""
    def num(x: Any) -> bool:
        return isinstance(x, int | float) and not isinstance(x, bool)

    if num(v):
        return float(v)
    if isinstance(v, list) and len(v) == 2 and all(num(x) for x in v):
        return [float(x) for x in v]
    raise _Invalid((), "expected a number (both joints) or two numbers [joint 1, joint 2]", v,
                   True)  # fmt: skip


#: A per-joint value: one number for both joints or ``[joint 1, joint 2]``.
PerJoint = Annotated[Any, BeforeValidator(_per_joint)]


def _per_joint_count(v: Any) -> Any:
    """One whole number >= 0 (both joints) or two, as integers (``4096.0`` -> 4096)."""
    from armlab.model.unmodelled import whole_counts

    try:
        pair = whole_counts("counts", v)
    except ArmlabError:
        raise _Invalid((), "expected a whole number of counts >= 0 (0: no encoder) or two "
                       "[joint 1, joint 2]", v, True) from None  # fmt: skip
    return list(pair) if isinstance(v, list) else pair[0]


#: A per-joint count: one whole number >= 0 for both joints or ``[joint 1, joint 2]``.
PerJointCount = Annotated[Any, BeforeValidator(_per_joint_count)]


class _Section(BaseModel):
    model_config = _STRICT


class PlantSpec(_Section):
    """An arm: the fields of :class:`~armlab.model.TwoLinkArm` (defaults: the thesis arm)."""

    m1: Number = Field(0.7, description=_ARM_HELP["m1"])
    m2: Number = Field(0.5, description=_ARM_HELP["m2"])
    l1: Number = Field(1.0, description=_ARM_HELP["l1"])
    l2: Number = Field(0.8, description=_ARM_HELP["l2"])
    lc1: Number | None = Field(None, description=_ARM_HELP["lc1"])
    lc2: Number | None = Field(None, description=_ARM_HELP["lc2"])
    I1: Number = Field(0.0, description=_ARM_HELP["I1"])
    I2: Number = Field(0.0, description=_ARM_HELP["I2"])
    payload: Number = Field(0.0, description=_ARM_HELP["payload"])
    b1: Number = Field(0.0, description=_ARM_HELP["b1"])
    b2: Number = Field(0.0, description=_ARM_HELP["b2"])
    fc1: Number = Field(0.0, description=_ARM_HELP["fc1"])
    fc2: Number = Field(0.0, description=_ARM_HELP["fc2"])
    g: Number = Field(9.8, description=_ARM_HELP["g"])
    fs1: Number | None = Field(None, description=_FRICTION_HELP["fs1"])
    fs2: Number | None = Field(None, description=_FRICTION_HELP["fs2"])
    vs1: Number | None = Field(None, description=_FRICTION_HELP["vs1"])
    vs2: Number | None = Field(None, description=_FRICTION_HELP["vs2"])
    coulomb_eps: Number | None = Field(None, description=_FRICTION_HELP["coulomb_eps"])
    coulomb_eps1: Number | None = Field(None, description=_FRICTION_HELP["coulomb_eps1"])
    coulomb_eps2: Number | None = Field(None, description=_FRICTION_HELP["coulomb_eps2"])

    @model_validator(mode="after")
    def _build(self) -> PlantSpec:
        arm = self.arm()
        self.friction(arm)
        return self

    def friction(self, arm: TwoLinkArm | None = None):
        """The Stribeck and regularisation terms
        (:class:`~armlab.model.unmodelled.Friction`) of these keys."""
        from armlab.model.unmodelled import Friction

        arm = arm or self.arm()
        if self.coulomb_eps is not None and (self.coulomb_eps1 is not None
                                             or self.coulomb_eps2 is not None):  # fmt: skip
            raise _Invalid(("coulomb_eps",), "give `coulomb_eps` (both joints) or "
                           "`coulomb_eps1` / `coulomb_eps2`, not both", self.coulomb_eps, True)
        checks = {"fs": (0.0, False), "vs": (0.0, True), "coulomb_eps": (0.0, False)}
        values: dict[str, list[float]] = {}
        defaults = {"fs": 0.0, "vs": 0.01, "coulomb_eps": self.coulomb_eps or 0.0}
        for base, (low, strict) in checks.items():
            pair = []
            for jt in (1, 2):
                v = getattr(self, f"{base}{jt}")
                v = defaults[base] if v is None else v
                ok = math.isfinite(v) and (v > low if strict else v >= low)
                if not ok:
                    key = f"{base}{jt}" if getattr(self, f"{base}{jt}") is not None else base
                    raise _Invalid((key,), f"must be a finite number {'>' if strict else '>='} "
                                   f"{low:g}", v, True)  # fmt: skip
                pair.append(float(v))
            values[base] = pair
        for jt, fc in ((1, arm.fc1), (2, arm.fc2)):
            fs = values["fs"][jt - 1]
            if 0 < fs < fc:
                raise _Invalid((f"fs{jt}",), f"must be >= the Coulomb level `fc{jt}` = {fc:g} "
                               "N m (or 0 for off)", fs, True)  # fmt: skip
        return Friction(fs=tuple(values["fs"]), vs=tuple(values["vs"]),
                        coulomb_eps=tuple(values["coulomb_eps"]))

    def arm(self) -> TwoLinkArm:
        """The :class:`~armlab.model.TwoLinkArm` of these fields."""
        data = self.model_dump()
        known = {f.name for f in dataclasses.fields(TwoLinkArm)}
        try:
            return TwoLinkArm(**{k: v for k, v in data.items() if k in known})
        except (ArmlabError, ValueError, TypeError) as exc:
            raise rebase(exc, data) from None


class ControllerSpec(BaseModel):
    """``type`` (a registered controller name) plus that controller's parameters.

    The parameters are checked by the controller itself (unknown ones are rejected).
    The table keeps the parameters as given: a parameter left out takes the controller's
    default, which may depend on the nominal arm (``to_toml`` lists the defaults in effect
    as comments).
    """

    model_config = ConfigDict(extra="allow", strict=True, validate_default=True)

    type: str = Field("smc", description="a registered controller name")
    file: str | None = Field(
        None, description="a Python file defining the controller (relative to the scenario "
        "file; kept as an absolute path)",
    )

    @model_validator(mode="before")
    @classmethod
    def _type_from_file(cls, data: Any) -> Any:
        """With ``file`` and no ``type``: the file's controller, if it defines one."""
        if isinstance(data, Mapping) and data.get("file") and "type" not in data:
            from armlab.control.loader import load_controller_file

            try:
                classes = load_controller_file(str(data["file"]))
            except (ArmlabError, ValueError) as exc:
                raise _Invalid(("file",), str(exc), data["file"], True) from None
            if len(classes) != 1:
                names = ", ".join(c.name for c in classes)
                raise _Invalid(("type",), f"the file defines {len(classes)} controllers "
                                          f"({names}): name one", None, True)  # fmt: skip
            data = {**data, "type": classes[0].name}
        return data

    @model_validator(mode="after")
    def _build(self) -> ControllerSpec:
        self.controller()
        self.__pydantic_extra__ = {k: _plain(v) for k, v in self.params.items()}
        return self

    @property
    def params(self) -> dict[str, Any]:
        """The controller parameters (everything but ``type`` and ``file``)."""
        return dict(self.__pydantic_extra__ or {})

    def controller(self, nominal: TwoLinkArm | None = None) -> Controller:
        """Build the controller with the ``nominal`` arm (default: the thesis arm)."""
        from armlab.control import controller_class

        if self.file is not None:
            from armlab.control.loader import load_controller_file

            try:
                load_controller_file(self.file)
            except (ArmlabError, ValueError) as exc:
                raise _Invalid(("file",), str(exc), self.file, True) from None
        try:
            cls = controller_class(self.type)
        except (ArmlabError, ValueError) as exc:
            raise _Invalid(("type",), str(exc).split("; ", 1)[-1], self.type,
                           True) from None  # fmt: skip
        params = self.params
        try:
            return cls.from_params(nominal, **params)
        except (ArmlabError, ValueError, TypeError) as exc:
            raise rebase(exc, params) from None


def _plain(v: Any) -> Any:
    """Plain Python values for TOML: tuples and arrays to lists, NumPy scalars to floats."""
    import numpy as np

    if isinstance(v, Mapping):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, tuple | list | np.ndarray):
        return [_plain(x) for x in v]
    if isinstance(v, np.bool_):
        return bool(v)
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.floating):
        return float(v)
    return v


def _check_term(value: Any, path: tuple[str | int, ...]) -> None:
    """Check one disturbance term (number, expression or table) at ``path`` by building it.

    ``path`` is the full key path (``("disturbance", "d1", ...)``), so are the paths of
    the :class:`_Invalid` it raises.
    """
    from armlab.disturbance import term_from_dict

    if isinstance(value, bool) or not isinstance(value, int | float | str | Mapping):
        raise _Invalid(
            path, "must be a number (N m), an expression string in t or a table with `kind`",
            value, True,
        )  # fmt: skip
    if isinstance(value, Mapping) and value.get("kind") == "sum":
        terms = value.get("terms", [])
        if not isinstance(terms, list):
            raise _Invalid((*path, "terms"), "must be a list of terms", terms, True)
        for k, item in enumerate(terms):
            _check_term(item, (*path, "terms", k))
    try:
        term_from_dict(_plain(value), join_path(path))
    except (ArmlabError, ValueError, TypeError) as exc:
        if isinstance(value, Mapping) and not isinstance(exc, ArmlabError):
            # a value that is not a number (float() failed inside the term)
            for key, v in value.items():
                if key not in ("kind", "expr", "terms") and (
                    isinstance(v, bool) or not isinstance(v, int | float)
                ):
                    raise _Invalid((*path, key), "must be a number", v, True) from None
        inv = rebase(exc, value, path)
        if not inv.has_value:
            inv.value, inv.has_value = value, True
        inv.path = (*path, *inv.path)
        raise inv from None


class DisturbanceSpec(_Section):
    """External torques per joint: ``d1``, ``d2`` each a number (N m), an expression
    string in ``t`` or a table with ``kind`` (see :mod:`armlab.disturbance`)."""

    d1: Any = Field(0.0, description="disturbance of joint 1: number (N m), expression or table")
    d2: Any = Field(0.0, description="disturbance of joint 2: number (N m), expression or table")

    @field_validator("d1", "d2", mode="after")
    @classmethod
    def _term(cls, v: Any, info) -> Any:
        try:
            _check_term(v, ("disturbance", info.field_name))
        except _Invalid as inv:
            inv.path = inv.path[2:]  # pydantic's location already holds disturbance.dN
            raise
        return _plain(v)

    def disturbance(self) -> Disturbance:
        """The :class:`~armlab.disturbance.Disturbance`."""
        from armlab.disturbance import Disturbance

        return Disturbance.from_dict({"d1": self.d1, "d2": self.d2})


class InitialSpec(_Section):
    """Initial state."""

    q: Pair = Field([0.0, 0.0], description="initial angles [q1, q2] in rad")
    qd: Pair = Field([0.0, 0.0], description="initial rates [qd1, qd2] in rad/s")

    @model_validator(mode="after")
    def _finite(self) -> InitialSpec:
        for name in ("q", "qd"):
            v = getattr(self, name)
            if not all(math.isfinite(x) for x in v):
                raise _Invalid((name,), "entries must be finite", v, True)
        return self


class SimSpec(_Section):
    """Time settings (:class:`~armlab.sim.SimConfig`)."""

    t_final: Number = Field(20.0, description="duration in s, > 0")
    dt: Number = Field(1e-4, description="plant RK4 step in s, > 0")
    control_rate: Number = Field(
        1e4, description="controller sampling rate in Hz; 1/control_rate a multiple of dt"
    )
    transient: Number = Field(
        5.0, description="start in s of the window of the *_after metrics, in [0, t_final]"
    )
    hf_cutoff: Number = Field(
        10.0, description="cut-off in Hz of the chattering metric hf_share, < control_rate/2"
    )
    record_every: StrictInt | None = Field(
        None, ge=1,
        description="keep every n-th control sample in the trajectories, >= 1 (metrics use "
        "all); omit for every sample in Python and at most 20001 rows from `armlab simulate`",
    )  # fmt: skip

    #: A setting checked against another: (key, the keys it is checked against).  When the
    #: key of a failed check keeps its default, the message blames the key the user wrote.
    PARTNERS: ClassVar[dict[str, tuple[str, ...]]] = {
        "hf_cutoff": ("control_rate",),
        "transient": ("t_final",),
        "control_rate": ("dt",),
        "t_final": ("control_rate",),
    }

    @model_validator(mode="after")
    def _build(self) -> SimSpec:
        self.config()
        return self

    def config(self) -> SimConfig:
        """The :class:`~armlab.sim.SimConfig` (every key but ``record_every``)."""
        from armlab.sim import SimConfig

        data = self.model_dump(exclude={"record_every"})
        try:
            return SimConfig(**{k: float(v) for k, v in data.items()})
        except (ArmlabError, ValueError, TypeError) as exc:
            inv = rebase(exc, data)
            raise self._blame_written(inv) from None

    def _blame_written(self, inv: _Invalid) -> _Invalid:
        """``inv`` about a default the user never wrote -> about the key they wrote."""
        key = inv.path[0] if inv.path else None
        given = self.model_fields_set
        if key is None or key in given:
            return inv
        for partner in self.PARTNERS.get(key, ()):
            if partner in given:
                default = type(self).model_fields[key].default
                value = getattr(self, partner)
                return _Invalid(
                    (partner,),
                    f"conflicts with the default `sim.{key}` = {show(default)} ({inv.detail}); "
                    f"set `sim.{key}` as well, or change `sim.{partner}`",
                    value, True,
                )  # fmt: skip
        return inv


def _part(cls: Any, name: str, data: dict[str, Any]) -> Any:
    """Build a part of :mod:`armlab.model.unmodelled` from its table, errors by key."""
    try:
        return cls(**data)
    except (ArmlabError, ValueError, TypeError) as exc:
        raise rebase(exc, data, (name,)) from None


def _unselected(spec: BaseModel, section: str, selector: str, keys: Mapping[str, str]) -> None:
    """Refuse a key that only a choice of ``selector`` reads when ``selector`` was not written.

    ``keys`` maps each such key to the choice that reads it.  A ``selector`` written
    explicitly (even as its default, e.g. ``model = "none"``, or set by a sweep axis)
    accepts the keys of every choice; left at its default it does not, since the key
    would silently do nothing (``[actuator] time_constant = 0.05`` alone is no lag).
    """
    given = spec.model_fields_set
    if selector in given:
        return
    default = type(spec).model_fields[selector].default
    for key, choice in keys.items():
        if key in given:
            raise _Invalid(
                (key,),
                f"set, but `{section}.{selector}` is not (its default {show(default)} does "
                f"not use `{key}`, so it would do nothing); set `{section}.{selector}` = "
                f"{show(choice)}, or write `{selector} = {show(default)}` to keep the key unused",
                getattr(spec, key), True,
            )  # fmt: skip


#: Keys that switch a part on and decide which other keys of it are read
#: (:func:`_unselected`, :meth:`Scenario._friction_selected`).
SELECTORS = ("actuator.model", "sensor.velocity", "plant.fs1", "plant.fs2", "plant.fc1",
             "plant.fc2")  # fmt: skip


def selector_value(scenario: Scenario, path: str) -> Any:
    """The value in effect of a :data:`SELECTORS` key of ``scenario`` (its default when
    unwritten; 0 for an unwritten Stribeck level): the value that writing it keeps."""
    name, key = path.split(".")
    spec = getattr(scenario, name)
    if spec is None:
        model = _model_at((name,))
        assert model is not None
        return model.model_fields[key].default
    value = getattr(spec, key)
    return 0.0 if value is None else value


class ActuatorSpec(_Section):
    """The actuator between the commanded and the applied torque
    (:class:`~armlab.model.unmodelled.Actuator`); per-joint keys take one number or two."""

    model: str = Field("none", description="none, first_order, second_order or dc_motor")
    time_constant: PerJoint = Field(0.005, description="first_order: time constant in s, > 0")
    natural_frequency: PerJoint = Field(
        300.0, description="second_order: natural frequency in rad/s, > 0")
    damping: PerJoint = Field(0.7, description="second_order: damping ratio, > 0")
    rate_limit: PerJoint = Field(
        math.inf, description="torque rate limit in N m/s, > 0 (inf: none), any model")
    resistance: PerJoint = Field(1.0, description="dc_motor: armature resistance in ohm, > 0")
    inductance: PerJoint = Field(1e-3, description="dc_motor: armature inductance in H, > 0")
    torque_constant: PerJoint = Field(
        0.05, description="dc_motor: torque constant in N m/A, > 0")
    back_emf_constant: PerJoint = Field(
        0.05, description="dc_motor: back-EMF constant in V s/rad, > 0")
    gear_ratio: PerJoint = Field(50.0, description="dc_motor: gear ratio (motor/joint), > 0")
    rotor_inertia: PerJoint = Field(
        1e-5, description="dc_motor: rotor inertia (motor side) in kg m^2, > 0")
    current_loop_bandwidth: PerJoint = Field(
        2000.0, description="dc_motor: PI current loop bandwidth in rad/s, > 0")

    #: The keys each model reads (``rate_limit`` applies to every model).
    MODEL_KEYS: ClassVar[dict[str, tuple[str, ...]]] = {
        "first_order": ("time_constant",),
        "second_order": ("natural_frequency", "damping"),
        "dc_motor": ("resistance", "inductance", "torque_constant", "back_emf_constant",
                     "gear_ratio", "rotor_inertia", "current_loop_bandwidth"),
    }  # fmt: skip

    _built: Any = PrivateAttr(None)

    @model_validator(mode="after")
    def _build(self) -> ActuatorSpec:
        self._built = self.part()
        _unselected(self, "actuator", "model", {k: m for m, keys in self.MODEL_KEYS.items()
                                                for k in keys})  # fmt: skip
        return self

    def part(self):
        from armlab.model.unmodelled import Actuator

        return _part(Actuator, "actuator", self.model_dump())


class DelaySpec(_Section):
    """Transport delays (:class:`~armlab.model.unmodelled.Delay`), both joints."""

    command_periods: StrictInt = Field(
        0, description="control periods the command is applied late, >= 0")
    measurement_periods: StrictInt = Field(
        0, description="control periods the measurement reaches the law late, >= 0")

    @model_validator(mode="after")
    def _build(self) -> DelaySpec:
        self.part()
        return self

    def part(self):
        from armlab.model.unmodelled import Delay

        return _part(Delay, "delay", self.model_dump())


class SensorSpec(_Section):
    """What the law measures (:class:`~armlab.model.unmodelled.Sensor`)."""

    counts_per_rev: PerJointCount = Field(
        0, description="encoder counts per revolution, a whole number >= 0 (0: no "
        "quantisation)")
    angle_noise: PerJoint = Field(
        0.0, description="std of Gaussian noise on the angle in rad, >= 0")
    rate_noise: PerJoint = Field(
        0.0, description="std of Gaussian noise on the rate in rad/s, >= 0")
    velocity: str = Field(
        "true", description="true, or difference (backward difference + first-order filter)")
    velocity_cutoff: PerJoint = Field(
        100.0, description="cut-off of the difference velocity's filter in Hz, > 0")

    @model_validator(mode="after")
    def _build(self) -> SensorSpec:
        self.part()
        _unselected(self, "sensor", "velocity", {"velocity_cutoff": "difference"})
        return self

    def part(self):
        from armlab.model.unmodelled import Sensor

        return _part(Sensor, "sensor", self.model_dump())


# --------------------------------------------------------------------------- scenario


class Scenario(BaseModel):
    """One simulation case: plant, controller, reference, disturbance, times, seed.

    Build one with :func:`armlab.scenarios.load_scenario` (file or built-in name) or
    :meth:`from_dict`; every field has the thesis default (slow reference, table 6.2
    controller, no disturbance, 20 s at 10 kHz).
    """

    model_config = _STRICT

    name: str = Field("scenario", description="a short identifier")
    description: str = Field("", description="free text")
    seed: StrictInt = Field(0, ge=0, lt=2**64, description="seed of random disturbances, >= 0")
    torque_limit: Pair | None = Field(
        None, description="actuator limit per joint [N m, N m], > 0; omit for none"
    )
    plant: PlantSpec = Field(default_factory=PlantSpec, description="the simulated arm")
    nominal: PlantSpec = Field(
        default_factory=PlantSpec,
        description="the controller's model of the arm (default: the thesis arm, also "
        "when the plant changes)",
    )
    controller: ControllerSpec = Field(default_factory=ControllerSpec)
    reference: dict[str, Any] = Field(
        default_factory=lambda: {
            "kind": "expression",
            "q1": "0.2 + 0.3*cos(t)",
            "q2": "0.2 - 0.4*sin(t)",
        },  # fmt: skip
        description="a table with `kind` (expression, setpoint, step, quintic, cartesian)",
    )
    disturbance: DisturbanceSpec = Field(default_factory=DisturbanceSpec)
    actuator: ActuatorSpec | None = Field(
        None, description="actuator dynamics and rate limit (omit: none)")
    delay: DelaySpec | None = Field(None, description="transport delays (omit: none)")
    sensor: SensorSpec | None = Field(None, description="sensor model (omit: ideal)")
    initial: InitialSpec = Field(default_factory=InitialSpec)
    sim: SimSpec = Field(default_factory=SimSpec)

    #: Order of the top-level keys in :meth:`to_dict` / TOML output.
    ORDER: ClassVar[tuple[str, ...]] = (
        "name", "description", "seed", "torque_limit", "plant", "nominal", "controller",
        "reference", "disturbance", "actuator", "delay", "sensor", "initial", "sim",
    )  # fmt: skip

    @field_validator("torque_limit", mode="after")
    @classmethod
    def _limit(cls, v: list[float] | None) -> list[float] | None:
        if v is not None and not all(x > 0 for x in v):
            raise _Invalid((), "entries must be > 0 (N m); omit the key for no limit", v, True)
        return v

    @model_validator(mode="after")
    def _build(self) -> Scenario:
        for key in FRICTION_KEYS:
            if getattr(self.nominal, key) is not None:
                raise _Invalid(("nominal", key), "the controller's model has no Stribeck "
                               "friction or regularisation; set it under [plant]",
                               getattr(self.nominal, key), True)  # fmt: skip
        self._friction_selected()
        try:
            self.controller.controller(self.nominal.arm())
        except _Invalid as inv:
            inv.path = ("controller", *inv.path)
            raise
        if self.actuator is not None:
            from armlab.model.unmodelled import step_problem

            part = self.actuator._built or self.actuator.part()  # built when validated
            problem = step_problem(part, self.sim.config().h)
            if problem is not None:
                raise _Invalid(("actuator", problem.field), problem.message(self.sim.dt),
                               getattr(self.actuator, problem.field), True)  # fmt: skip
        um = self.unmodelled()
        if max(um.friction.coulomb_eps) > 0:
            from armlab.model.dynamics import plant_row
            from armlab.model.unmodelled import friction_step_problem

            row = plant_row(self.plant.arm())
            why = friction_step_problem(row, um, self.sim.config().h, self.sim.dt)
            if why:
                raise _Invalid(("plant", "coulomb_eps"), why, um.friction.coulomb_eps, True)
        ref = self.to_reference()
        if self.reference.get("kind") == "cartesian":
            # a tip path may leave the workspace: find out now, on a coarse time grid
            t = np.linspace(0.0, float(self.sim.t_final), 2001)
            try:
                ref.evaluate(t)
            except (ArmlabError, ValueError) as exc:
                raise _Invalid(("reference",), str(exc)) from None
        return self

    def _friction_selected(self) -> None:
        """Refuse a Stribeck key of ``[plant]`` that would do nothing: ``vsN`` without
        ``fsN`` (the Stribeck velocity shapes only the static level), ``coulomb_epsN``
        (or ``coulomb_eps`` for both joints) where neither ``fcN`` nor ``fsN`` was written
        (no sign to regularise).  Writing the level explicitly, even as 0, accepts them
        (a sweep over it)."""
        given = self.plant.model_fields_set
        for jt in (1, 2):
            vs = getattr(self.plant, f"vs{jt}")
            if vs is not None and f"vs{jt}" in given and f"fs{jt}" not in given:
                raise _Invalid(
                    ("plant", f"vs{jt}"),
                    f"set, but `plant.fs{jt}` is not (Stribeck friction is off, so the "
                    f"Stribeck velocity would do nothing); set `plant.fs{jt}` (>= `fc{jt}`), "
                    f"or write `fs{jt} = 0` to keep the key unused",
                    vs, True,
                )  # fmt: skip
        levels = [f"fc{jt}" in given or f"fs{jt}" in given for jt in (1, 2)]
        for key, joints in (("coulomb_eps1", (0,)), ("coulomb_eps2", (1,)),
                            ("coulomb_eps", (0, 1))):  # fmt: skip
            if key in given and getattr(self.plant, key) and not any(levels[j] for j in joints):
                which = ", ".join(f"`plant.f{x}{j + 1}`" for j in joints for x in "cs")
                raise _Invalid(
                    ("plant", key),
                    f"set, but none of {which} is (no Coulomb or Stribeck friction, so no sign "
                    "to regularise: it would do nothing); set the friction level, or write "
                    "it as 0 to keep the key unused",
                    getattr(self.plant, key), True,
                )  # fmt: skip

    # ---------------------------------------------------------------- building

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = "scenario") -> Scenario:
        """Validate ``data``; problems raise ScenarioError prefixed with ``source``."""
        return validate(data, source)

    def to_reference(self) -> Reference:
        """The :class:`~armlab.trajectory.Reference` (kinematics of the plant arm)."""
        from armlab.trajectory import reference_from_dict

        # only the Cartesian kind takes the arm (its inverse kinematics)
        arm = self.plant.arm() if self.reference.get("kind") == "cartesian" else None
        try:
            return reference_from_dict(self.reference, arm=arm)
        except (ArmlabError, ValueError, TypeError) as exc:
            inv = rebase(exc, self.reference)
            inv.path = ("reference", *inv.path)
            raise inv from None

    def unmodelled(self):
        """The :class:`~armlab.model.unmodelled.Unmodelled` of ``[actuator]``, ``[delay]``,
        ``[sensor]`` and the Stribeck keys of ``[plant]`` (all off when omitted)."""
        from armlab.model.unmodelled import Actuator, Delay, Sensor, Unmodelled

        return Unmodelled(
            actuator=self.actuator.part() if self.actuator else Actuator(),
            delay=self.delay.part() if self.delay else Delay(),
            sensor=self.sensor.part() if self.sensor else Sensor(),
            friction=self.plant.friction(),
        )

    def to_run(self) -> Run:
        """The :class:`~armlab.sim.Run` of this scenario."""
        from armlab.sim import Run

        tl = self.torque_limit
        return Run(
            plant=self.plant.arm(),
            controller=self.controller.controller(self.nominal.arm()),
            reference=self.to_reference(),
            disturbance=self.disturbance.disturbance(),
            q0=tuple(self.initial.q),
            qd0=tuple(self.initial.qd),
            seed=int(self.seed),
            torque_limit=(math.inf, math.inf) if tl is None else tuple(tl),
            unmodelled=self.unmodelled(),
        )

    def sim_config(self) -> SimConfig:
        """The :class:`~armlab.sim.SimConfig` of this scenario."""
        return self.sim.config()

    def simulate(self, **kw: Any) -> SimulationResult:
        """Run the scenario with :func:`armlab.sim.simulate`.

        Keyword arguments go to :func:`~armlab.sim.simulate` (e.g. ``warn=False``, a
        different ``config`` or ``raise_on_failure=True``); ``info`` is merged with
        ``{"scenario": name}``; ``record_every`` defaults to ``sim.record_every`` (1 when
        omitted).
        """
        from armlab.sim import simulate

        run = self.to_run()
        info = {"scenario": self.name, **(kw.pop("info", None) or {})}
        config = kw.pop("config", None) or self.sim_config()
        kw.setdefault("record_every", self.sim.record_every or 1)
        try:
            return simulate(
                run.plant, run.controller, run.reference, run.disturbance,
                q0=run.q0, qd0=run.qd0, seed=run.seed, torque_limit=run.torque_limit,
                unmodelled=run.unmodelled, config=config, info=info, **kw,
            )  # fmt: skip
        except ParameterError as exc:  # a reference / disturbance key: say which scenario
            if str(exc).startswith(("`reference.", "`disturbance.")):
                raise ScenarioError(f"{self.name}: {exc}") from None
            raise

    # ---------------------------------------------------------------- output

    def __repr__(self) -> str:
        from armlab.html.notebook import short_repr

        return short_repr(self, "scenario")

    def _repr_html_(self) -> str:
        """Notebook display: controller, reference, disturbance, times, plant."""
        from armlab.html.notebook import scenario_html

        return scenario_html(self)

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dictionary (no ``None`` values), in :data:`ORDER`."""
        data = _drop_none(self.model_dump(mode="python"))
        return {k: data[k] for k in self.ORDER if k in data}

    def to_toml(self, comments: bool = True) -> str:
        """The scenario as TOML text that :func:`~armlab.scenarios.load_scenario` reads back.

        With ``comments``, each key of a fixed section carries its unit and range.
        """
        head = [f"# armlab scenario `{self.name}`"]
        for line in self.description.splitlines():
            head.append(f"# {line}".rstrip())
        head.append("# format: docs/scenarios.md (units: rad, rad/s, s, N m, kg, m)")
        notes: dict[str, list[str]] = {}
        if comments:
            given = self.controller.params
            built = self.to_run().controller
            ctrl = built.to_dict()
            lines = []
            for k, spec in built.params.items():  # from the controller's declaration
                unit = f"{spec.unit}, " if spec.unit else ""
                per = " per joint" if spec.per_joint else ""
                what = f"{unit}{spec.allowed()}{per}" + (f": {spec.doc}" if spec.doc else "")
                if k in given:
                    lines.append(f"# {_toml_key(k)}: {what}")
                elif ctrl.get(k) is not None:
                    lines.append(f"# {_toml_key(k)} = {show(_plain(ctrl[k]))}  "
                                 f"(default in effect; {what})")  # fmt: skip
            notes["controller"] = lines
        body = dumps_toml(self.to_dict(), comments=comments, notes=notes)
        return "\n".join(head) + "\n\n" + body

    def with_overrides(self, overrides: Mapping[str, Any]) -> Scenario:
        """A copy with values changed at dotted key paths, validated again.

        ``{"plant.m1": 1.2, "controller.K": [20, 15], "disturbance.d1.amplitude": 5,
        "initial.q[0]": 0.1, "seed": 3}``.  Setting ``controller.type`` to another
        controller starts its parameter table afresh.  A bad path or value raises
        :class:`~armlab.errors.ScenarioError` naming it.
        """
        data = self.to_dict()
        # the [sim] keys that were never written stay defaults, so that a check between two
        # of them blames the one that was written (SimSpec._blame_written)
        given = self.sim.model_fields_set
        data["sim"] = {k: v for k, v in data.get("sim", {}).items() if k in given}
        # so do the selectors of [actuator], [sensor] and the plant's friction levels: a
        # key of a part that is off stays refused (_unselected, _friction_selected)
        for name in ("plant", "actuator", "sensor"):
            spec = getattr(self, name)
            if spec is not None:
                data[name] = {k: v for k, v in data[name].items() if k in spec.model_fields_set}
        overrides = dict(overrides)
        new_type = overrides.get("controller.type")
        if new_type is not None and new_type != self.controller.type:
            kept = {"file": self.controller.file} if self.controller.file else {}
            data["controller"] = {"type": new_type, **kept}
        for key, value in overrides.items():
            _set_path(data, key, _plain(value), self.name)
        return validate(data, self.name)


_BARE = re.compile(r"[A-Za-z0-9_-]+")


def _toml_key(k: str) -> str:
    return k if _BARE.fullmatch(k) else json.dumps(k)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, Mapping):
        inner = ", ".join(f"{_toml_key(str(k))} = {_toml_value(x)}" for k, x in v.items())
        return "{ " + inner + " }" if inner else "{}"
    raise ScenarioError(f"cannot write {v!r} ({type(v).__name__}) to TOML")


def dumps_toml(
    data: Mapping[str, Any],
    comments: bool = False,
    notes: Mapping[str, list[str]] | None = None,
) -> str:
    """TOML text of a scenario dictionary: top-level tables as ``[sections]``, deeper
    tables inline (``d1 = { kind = "uniform", ... }``), arrays on one line; ``notes``
    are comment lines added at the end of a section."""
    notes = notes or {}
    lines: list[str] = []
    for k, v in data.items():
        if not isinstance(v, Mapping):
            lines.append(f"{_toml_key(k)} = {_toml_value(v)}")
    for k, v in data.items():
        if not isinstance(v, Mapping):
            continue
        lines.append("")
        lines.append(f"[{_toml_key(k)}]")
        model = _model_at((k,)) if comments else None
        for kk, vv in v.items():
            line = f"{_toml_key(str(kk))} = {_toml_value(vv)}"
            f = model.model_fields.get(kk) if model is not None else None
            if f is not None and f.description and k != "disturbance":
                line = f"{line:<28}  # {f.description}"
            lines.append(line)
        lines.extend(notes.get(k, []))
    return "\n".join(lines) + "\n"


def _drop_none(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _drop_none(x) for k, x in v.items() if x is not None}
    if isinstance(v, list):
        return [_drop_none(x) for x in v]
    return v


def _set_path(data: dict[str, Any], key: str, value: Any, source: str) -> None:
    if not isinstance(key, str) or not key or key.startswith(".") or ".." in key:
        raise ScenarioError(f"{source}: override key {key!r} is not a dotted key path")
    parts: list[str | int] = []
    for seg in key.split("."):
        if re.fullmatch(r"\d+", seg):
            parts.append(int(seg))
            continue
        m = re.fullmatch(r"([A-Za-z_]\w*)((?:\[\d+\])*)", seg)
        if not m:
            raise ScenarioError(f"{source}: override key {key!r}: bad segment {seg!r}")
        parts.append(m.group(1))
        parts.extend(int(x) for x in _INDEX.findall(m.group(2)))
    cur: Any = data
    for k, p in enumerate(parts):
        last = k == len(parts) - 1
        where = join_path(parts[: k + 1])
        if isinstance(p, int):
            if not isinstance(cur, list) or not -len(cur) <= p < len(cur):
                raise ScenarioError(
                    f"{source}: `{where}`: cannot set {key!r}: `{join_path(parts[:k])}` is "
                    f"{show(cur)}, which has no entry {p}"
                )
        elif not isinstance(cur, dict):
            raise ScenarioError(
                f"{source}: `{where}`: cannot set {key!r}: `{join_path(parts[:k])}` is "
                f"{show(cur)}, not a table"
            )
        if last:
            cur[p] = value
        elif isinstance(p, str) and p not in cur:
            cur[p] = {}
            cur = cur[p]
        else:
            cur = cur[p]


# --------------------------------------------------------------------------- messages


def _model_at(path: tuple) -> type[BaseModel] | None:
    model: Any = Scenario
    for p in path:
        if not (isinstance(model, type) and issubclass(model, BaseModel)):
            return None
        f = model.model_fields.get(p) if isinstance(p, str) else None
        if f is None:
            return None
        ann = f.annotation
        members = [a for a in getattr(ann, "__args__", ()) if isinstance(a, type)]
        if members and not isinstance(ann, type):  # ``Section | None``
            ann = next((a for a in members if issubclass(a, BaseModel)), ann)
        model = ann if isinstance(ann, type) and issubclass(ann, BaseModel) else None
    return model


def _allowed(loc: tuple) -> str:
    if not loc:
        return ""
    parent = _model_at(loc[:-1])
    if parent is None:
        return ""
    f = parent.model_fields.get(loc[-1]) if isinstance(loc[-1], str) else None
    if f is None:
        return ""
    return f.description or ""


_TYPE_WORDS = {
    "float_type": "a number", "int_type": "an integer", "string_type": "a string",
    "list_type": "a list", "dict_type": "a table", "model_type": "a table",
    "model_attributes_type": "a table", "bool_type": "true or false",
    "int_from_float": "an integer", "finite_number": "a finite number",
}  # fmt: skip


def _one_message(err: dict[str, Any]) -> str:
    loc = tuple(x for x in err["loc"] if not (isinstance(x, str) and "[" in x))
    typ = err["type"]
    ctx = err.get("ctx") or {}
    exc = ctx.get("error")
    if isinstance(exc, _Invalid):
        path = join_path((*loc, *exc.path))
        value = f"value {show(exc.value)} is invalid: " if exc.has_value else ""
        return f"`{path}`: {value}{exc.detail}" if path else f"{value}{exc.detail}"
    path = join_path(loc)
    value = err.get("input")
    if typ == "extra_forbidden":
        parent = _model_at(loc[:-1])
        keys = list(parent.model_fields) if parent is not None else []
        if loc[:-1] == ("nominal",):  # the controller's model has no Stribeck terms
            keys = [k for k in keys if k not in FRICTION_KEYS]
        names = ", ".join(keys)
        return f"`{path}`: unknown key (value {show(value)}); allowed keys: {names}"
    if typ == "missing":
        return f"`{path}`: required key is missing"
    if typ in ("too_short", "too_long"):
        n = ctx.get("min_length") if typ == "too_short" else ctx.get("max_length")
        what = "must have 2 entries (joint 1, joint 2)" if n == 2 else err["msg"].lower()
        return f"`{path}`: value {show(value)} is invalid: {what}"
    allowed = _allowed(loc)
    if typ in _TYPE_WORDS:
        expected = _TYPE_WORDS[typ]
        tail = f"; allowed: {allowed}" if allowed else ""
        return f"`{path}`: value {show(value)} is invalid: expected {expected}{tail}"
    if exc is not None:
        return f"`{path}`: value {show(value)} is invalid: {exc}"
    tail = f"; allowed: {allowed}" if allowed else ""
    msg = err["msg"][:1].lower() + err["msg"][1:]
    return f"`{path}`: value {show(value)} is invalid: {msg}{tail}"


def format_validation_error(error: ValidationError, source: str) -> str:
    """One line: the first problem of ``error``, prefixed with ``source``."""
    errs = error.errors(include_url=False)
    # a union member mismatch repeats one location per member; keep one per location
    seen: dict[tuple, dict[str, Any]] = {}
    for e in errs:
        key = tuple(x for x in e["loc"] if not (isinstance(x, str) and "[" in x))
        seen.setdefault(key, e)
    first = next(iter(seen.values()))
    more = len(seen) - 1
    tail = f" (and {more} more problem{'s' if more > 1 else ''})" if more else ""
    return f"{source}: {_one_message(first)}{tail}"


def validate(data: Mapping[str, Any], source: str = "scenario") -> Scenario:
    """Validate a plain dictionary (e.g. parsed TOML) into a :class:`Scenario`.

    Raises
    ------
    ScenarioError
        One line: ``"<source>: `<key path>`: value <v> is invalid: <what is allowed>"``.
    """
    if not isinstance(data, Mapping):
        raise ScenarioError(f"{source}: a scenario must be a table, got {show(data)}")
    try:
        return Scenario.model_validate(dict(data))
    except ValidationError as exc:
        raise ScenarioError(format_validation_error(exc, source)) from None
    except _Invalid as inv:  # pragma: no cover - raised outside pydantic's validators
        raise ScenarioError(f"{source}: `{join_path(inv.path)}`: {inv.detail}") from None
