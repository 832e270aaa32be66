"""External disturbance torques per joint (N m), reproducible from a seed.

A joint's disturbance is one term or a :class:`Sum` of terms:

* :class:`Constant` ``value``;
* :class:`Step` ``value`` from ``time`` on (0 before);
* :class:`Sine` ``amplitude * sin(omega t + phase)``;
* :class:`Expression` any allow-listed expression in ``t`` (e.g. ``"8*sin(t)"``);
* :class:`UniformHeld` uniform in ``(low, high)``, a new value every ``hold`` s (thesis
  disturbance set 3: ``rand(-10, 10)``, ``Ts = 0.5 s``);
* :class:`Gaussian` ``N(mean, std^2)``, a new value every ``hold`` s.

:func:`compile_disturbances` turns one :class:`Disturbance` (a pair of joint terms) per
arm into the flat arrays of the compiled loop: the per-arm parametric kinds fill rows of
``dpar`` (so sweeps over amplitudes and frequencies cost no memory per arm), expressions
are tabulated once on the half-step grid and shared by every arm that uses them.
Random values come from ``(seed, joint, hold index)`` alone (:mod:`armlab.numerics.rng`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from armlab.errors import ParameterError, check_finite_positive
from armlab.expr import parse_expression


@dataclass(frozen=True)
class Term:
    """Base class of one disturbance term (N m)."""

    def terms(self) -> tuple[Term, ...]:
        return (self,)

    def to_dict(self) -> dict[str, Any]:
        raise NotImplementedError


def _finite(name: str, v: float) -> float:
    v = float(v)
    if not np.isfinite(v):
        raise ParameterError(f"`{name}` must be finite, got {v!r}")
    return v


@dataclass(frozen=True)
class Constant(Term):
    """A constant torque ``value`` (N m)."""

    value: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "value", _finite("value", self.value))

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "constant", "value": self.value}


@dataclass(frozen=True)
class Step(Term):
    """``value`` (N m) from ``time`` (s) on, 0 before."""

    time: float = 0.0
    value: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "time", _finite("time", self.time))
        object.__setattr__(self, "value", _finite("value", self.value))

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "step", "time": self.time, "value": self.value}


@dataclass(frozen=True)
class Sine(Term):
    """``amplitude * sin(omega t + phase)``: amplitude in N m, omega in rad/s, phase in rad."""

    amplitude: float = 0.0
    omega: float = 1.0
    phase: float = 0.0

    def __post_init__(self) -> None:
        for n in ("amplitude", "omega", "phase"):
            object.__setattr__(self, n, _finite(n, getattr(self, n)))

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "sine", "amplitude": self.amplitude, "omega": self.omega,
                "phase": self.phase}  # fmt: skip


@dataclass(frozen=True)
class Expression(Term):
    """An allow-listed expression in ``t`` (s) giving N m, e.g. ``"8*sin(t)"``."""

    expr: str = "0"

    def __post_init__(self) -> None:
        parse_expression(self.expr)  # raises ExpressionError naming the problem

    def evaluate(self, t: np.ndarray) -> np.ndarray:
        """Values (N m) at times ``t`` (s)."""
        return np.broadcast_to(parse_expression(self.expr).evaluate(t), np.shape(t))

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "expression", "expr": self.expr}


@dataclass(frozen=True)
class UniformHeld(Term):
    """Uniform in ``(low, high)`` N m, held for ``hold`` s (thesis disturbance set 3)."""

    low: float = -10.0
    high: float = 10.0
    hold: float = 0.5

    def __post_init__(self) -> None:
        object.__setattr__(self, "low", _finite("low", self.low))
        object.__setattr__(self, "high", _finite("high", self.high))
        object.__setattr__(self, "hold", check_finite_positive("hold", self.hold))
        if self.high < self.low:
            raise ParameterError(f"`high` must be >= `low`, got low={self.low}, high={self.high}")

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "uniform", "low": self.low, "high": self.high, "hold": self.hold}


@dataclass(frozen=True)
class Gaussian(Term):
    """Normal with ``mean`` and ``std`` (N m), a new value every ``hold`` s."""

    mean: float = 0.0
    std: float = 1.0
    hold: float = 0.01

    def __post_init__(self) -> None:
        object.__setattr__(self, "mean", _finite("mean", self.mean))
        object.__setattr__(self, "std", check_finite_positive("std", self.std, allow_zero=True))
        object.__setattr__(self, "hold", check_finite_positive("hold", self.hold))

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "gaussian", "mean": self.mean, "std": self.std, "hold": self.hold}


@dataclass(frozen=True)
class Sum(Term):
    """The sum of several terms."""

    parts: tuple[Term, ...] = ()

    def terms(self) -> tuple[Term, ...]:
        return tuple(t for p in self.parts for t in p.terms())

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "sum", "terms": [p.to_dict() for p in self.parts]}


_KINDS: dict[str, type[Term]] = {
    "constant": Constant, "step": Step, "sine": Sine, "expression": Expression,
    "uniform": UniformHeld, "gaussian": Gaussian,
}  # fmt: skip


def term_from_dict(d: Any, where: str = "disturbance") -> Term:
    """Build a term from its scenario-file table (``kind`` plus fields), or a number."""
    if isinstance(d, int | float) and not isinstance(d, bool):
        return Constant(float(d))
    if isinstance(d, str):
        return Expression(d)
    if not isinstance(d, dict):
        raise ParameterError(f"`{where}` must be a number, an expression or a table, got {d!r}")
    d = dict(d)
    kind = d.pop("kind", None)
    if kind == "sum":
        items = d.pop("terms", [])
        if d:
            raise ParameterError(f"unknown key `{where}.{next(iter(d))}`; allowed: kind, terms")
        return Sum(tuple(term_from_dict(x, f"{where}.terms[{k}]") for k, x in enumerate(items)))
    if kind not in _KINDS:
        raise ParameterError(
            f"`{where}.kind` must be one of {', '.join([*_KINDS, 'sum'])}, got {kind!r}"
        )
    cls = _KINDS[kind]
    allowed = set(cls.__dataclass_fields__)
    for key in d:
        if key not in allowed:
            raise ParameterError(
                f"unknown key `{where}.{key}` for kind {kind!r}; "
                f"allowed: {', '.join(sorted(allowed))}"
            )
    return cls(**d)


@dataclass(frozen=True)
class Disturbance:
    """The disturbance torques of both joints.

    Parameters
    ----------
    d1, d2 : Term
        Joint 1 and joint 2 disturbance (N m).
    """

    d1: Term = field(default_factory=Constant)
    d2: Term = field(default_factory=Constant)

    def to_dict(self) -> dict[str, Any]:
        return {"d1": self.d1.to_dict(), "d2": self.d2.to_dict()}

    def has_tables(self) -> bool:
        """True when a joint has expression terms (tabulated on the half-step grid)."""
        return any(isinstance(t, Expression) for j in (self.d1, self.d2) for t in j.terms())

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Disturbance:
        extra = set(d) - {"d1", "d2"}
        if extra:
            raise ParameterError(f"unknown key `disturbance.{sorted(extra)[0]}`; allowed: d1, d2")
        return cls(
            term_from_dict(d.get("d1", 0.0), "disturbance.d1"),
            term_from_dict(d.get("d2", 0.0), "disturbance.d2"),
        )


NONE = Disturbance()
THESIS_SET_1 = Disturbance(Expression("8*sin(t)"), Constant(8.0))
THESIS_SET_2 = Disturbance(Expression("10*sin(t)"), Expression("-10*sin(2*t)"))
THESIS_SET_3 = Disturbance(UniformHeld(-10.0, 10.0, 0.5), UniformHeld(-10.0, 10.0, 0.5))


class NonFiniteDisturbance(ParameterError):
    """A joint's disturbance is not finite somewhere in the run (found before the loop).

    Attributes ``arm`` (index in the list given to :func:`compile_disturbances`), ``joint``
    (0 or 1), ``time`` (s) and ``value`` (N m) say where; the message names the key
    ``<prefix>disturbance.d1`` / ``d2``.
    """

    def __init__(self, arm: int, joint: int, time: float, value: float, prefix: str = "") -> None:
        self.arm, self.joint, self.time, self.value = int(arm), int(joint), float(time), value
        super().__init__(
            f"`{prefix}disturbance.d{joint + 1}` is not finite over the run: at t = {time:.6g} s "
            f"it is {value:g} N m; a disturbance must be finite on the whole run"
        )


@dataclass
class CompiledDisturbances:
    """Flat arrays for the compiled loop (see :mod:`armlab.sim.loop`)."""

    dpar: np.ndarray  # (13, 2, N)
    dtab: np.ndarray  # (n_tables, n_half + 1, 2)
    dtab_idx: np.ndarray  # (N,) int64
    dflags: np.ndarray  # (5,) int64


def compile_disturbances(
    dists: Sequence[Disturbance], *, h: float, n_steps: int
) -> CompiledDisturbances:
    """Compile one :class:`Disturbance` per arm for a run of ``n_steps`` RK4 steps of ``h`` s."""
    from armlab.disturbance import layout as L

    first: dict[int, int] = {}
    index = np.empty(len(dists), dtype=np.int64)
    for k, d in enumerate(dists):
        index[k] = first.setdefault(id(d), len(first))
    if len(first) < len(dists):  # arms sharing a Disturbance object: compile it once
        distinct = list({id(d): d for d in dists}.values())
        try:
            one = compile_disturbances(distinct, h=h, n_steps=n_steps)
        except NonFiniteDisturbance as exc:  # report the first arm that uses it
            arm = int(np.argmax(index == exc.arm))
            raise NonFiniteDisturbance(arm, exc.joint, exc.time, exc.value) from None
        dpar = np.ascontiguousarray(one.dpar[:, :, index])
        return CompiledDisturbances(dpar, one.dtab, one.dtab_idx[index].copy(), one.dflags)
    n = len(dists)
    dpar = np.zeros((len(L.DIST_FIELDS), 2, n))
    dpar[L.D_UNI_HOLD] = 1.0
    dpar[L.D_GAU_HOLD] = 1.0
    dpar[L.D_STEP_T] = np.inf
    flags = np.zeros(5, dtype=np.int64)
    tables: dict[tuple, int] = {}
    tab_terms: list[tuple[list[Term], list[Term]]] = []
    tab_idx = np.zeros(n, dtype=np.int64)
    for i, dist in enumerate(dists):
        leftovers: tuple[list[Term], list[Term]] = ([], [])
        for jt, joint in enumerate((dist.d1, dist.d2)):
            used: set[type] = set()
            for term in joint.terms():
                kind = type(term)
                if isinstance(term, Constant):
                    dpar[L.D_CONST, jt, i] += term.value
                    continue
                if kind in used or isinstance(term, Expression):
                    if isinstance(term, UniformHeld | Gaussian):
                        raise ParameterError(
                            f"joint {jt + 1}: at most one `{kind.__name__}` term per joint"
                        )
                    leftovers[jt].append(term)
                    continue
                used.add(kind)
                if isinstance(term, Step):
                    dpar[L.D_STEP_T, jt, i] = term.time
                    dpar[L.D_STEP_V, jt, i] = term.value
                    flags[L.F_STEP] = 1
                elif isinstance(term, Sine):
                    dpar[L.D_SIN_A, jt, i] = term.amplitude
                    dpar[L.D_SIN_W, jt, i] = term.omega
                    dpar[L.D_SIN_P, jt, i] = term.phase
                    flags[L.F_SIN] = 1
                elif isinstance(term, UniformHeld):
                    dpar[L.D_UNI_LO, jt, i] = term.low
                    dpar[L.D_UNI_HI, jt, i] = term.high
                    dpar[L.D_UNI_HOLD, jt, i] = term.hold
                    flags[L.F_UNI] = 1
                elif isinstance(term, Gaussian):
                    dpar[L.D_GAU_MU, jt, i] = term.mean
                    dpar[L.D_GAU_SD, jt, i] = term.std
                    dpar[L.D_GAU_HOLD, jt, i] = term.hold
                    flags[L.F_GAU] = 1
                else:  # pragma: no cover
                    raise TypeError(f"unknown disturbance term {term!r}")
        if leftovers[0] or leftovers[1]:
            key = (tuple(leftovers[0]), tuple(leftovers[1]))
            if key not in tables:
                tables[key] = len(tab_terms)
                tab_terms.append(leftovers)
            tab_idx[i] = tables[key]
            dpar[L.D_TAB, :, i] = 1.0
            flags[L.F_TAB] = 1
    bad_const = ~np.isfinite(dpar[L.D_CONST])  # (2, N): constants summing to inf
    if bad_const.any():
        jt, i = (int(x[0]) for x in np.nonzero(bad_const))
        raise NonFiniteDisturbance(i, jt, 0.0, float(dpar[L.D_CONST, jt, i]))
    if tab_terms:
        t_half = 0.5 * h * np.arange(2 * n_steps + 1)
        dtab = np.zeros((len(tab_terms), t_half.size, 2))
        for k, joints in enumerate(tab_terms):
            for jt in range(2):
                with np.errstate(all="ignore"):  # a non-finite value is reported by name
                    for term in joints[jt]:
                        dtab[k, :, jt] += evaluate_term(term, t_half)
                bad = ~np.isfinite(dtab[k, :, jt])
                if bad.any():
                    m = int(np.argmax(bad))
                    uses = (tab_idx == k) & (dpar[L.D_TAB, 0] == 1.0)  # 0 is also "none"
                    arm = int(np.argmax(uses))
                    raise NonFiniteDisturbance(arm, jt, float(t_half[m]), float(dtab[k, m, jt]))
    else:
        dtab = np.zeros((1, 1, 2))
    return CompiledDisturbances(dpar, dtab, tab_idx, flags)


def evaluate_term(term: Term, t: np.ndarray, seed: int = 0, joint: int = 0) -> np.ndarray:
    """Values (N m) of a deterministic or seeded term at times ``t`` (s), in NumPy.

    The random kinds use the same counter-based generator as the loop, so this is the
    reference implementation the tests compare the loop against.
    """
    t = np.asarray(t, dtype=float)
    out = np.zeros_like(t)
    for term_ in term.terms():
        if isinstance(term_, Constant):
            out += term_.value
        elif isinstance(term_, Step):
            out += term_.value * (t >= term_.time)
        elif isinstance(term_, Sine):
            out += term_.amplitude * np.sin(term_.omega * t + term_.phase)
        elif isinstance(term_, Expression):
            out += term_.evaluate(t)
        elif isinstance(term_, UniformHeld | Gaussian):
            from armlab.numerics.rng import hash_normal, hash_uniform

            idx = np.floor(t / term_.hold).astype(np.int64)
            s = np.uint64(seed)
            if isinstance(term_, UniformHeld):
                u = np.array([hash_uniform(s, joint, int(n)) for n in idx])
                out += term_.low + (term_.high - term_.low) * u
            else:
                z = np.array([hash_normal(s, 2 + joint, int(n)) for n in idx])
                out += term_.mean + term_.std * z
    return out
