"""The :class:`Reference` base class, the registry of kinds and :func:`reference_from_dict`.

A reference gives the desired joint motion of the two-link arm: for a 1-D array of times
``t`` (s) it returns ``(q, qd, qdd)``, the joint angles (rad), rates (rad/s) and
accelerations (rad/s^2), each of shape ``(len(t), 2)`` with joint 1 in column 0 and joint 2
in column 1 (the convention of ``docs/architecture.md``).  Controllers use all three (the
computed-torque part of docs/model.md section 2 needs ``qdd_ref``), so every implementation gives
exact derivatives, never numerical ones.

Rules for implementers
----------------------
* Set the class attribute ``kind`` (the scenario-file name, e.g. ``"quintic"``); the class
  is then registered automatically and :func:`reference_from_dict` can build it.
* Validate every argument in ``__init__`` and raise
  :class:`~armlab.errors.ParameterError` whose message names the argument in backticks
  (the same name as the dictionary key) and quotes the value.
* Implement :meth:`Reference._evaluate` for a validated 1-D float array and
  :meth:`Reference.to_dict`; ``cls(**{k: v for k, v in d.items() if k != "kind"})`` must
  rebuild the reference from ``d = ref.to_dict()``, or override :meth:`Reference.from_dict`.
* Be immutable and picklable (batches ship references to worker processes): set the
  attributes in ``__init__`` through :meth:`Reference._set`.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from armlab.errors import ExpressionError, ParameterError
from armlab.expr import Expression, parse_expression

__all__ = ["REFERENCE_KINDS", "Reference", "reference_from_dict"]

#: Registered reference classes by ``kind``.
REFERENCE_KINDS: dict[str, type[Reference]] = {}


class Reference:
    """Base class of joint references ``t -> (q, qd, qdd)``.

    Subclasses set :attr:`kind` and implement :meth:`_evaluate` and :meth:`to_dict`; see
    the module docstring for the rules.
    """

    #: Name of the kind in scenario files; set by each subclass.
    kind: ClassVar[str] = ""
    __slots__ = ()

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.kind:
            REFERENCE_KINDS[cls.kind] = cls

    def evaluate(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Reference angles, rates and accelerations at times ``t``.

        Parameters
        ----------
        t : array_like, shape (n,)
            Times in s; a scalar is treated as one time.

        Returns
        -------
        q : numpy.ndarray, shape (n, 2)
            Joint angles in rad.
        qd : numpy.ndarray, shape (n, 2)
            Joint rates in rad/s.
        qdd : numpy.ndarray, shape (n, 2)
            Joint accelerations in rad/s^2.

        Raises
        ------
        ParameterError
            If ``t`` is not a 1-D array of finite numbers.
        """
        try:
            tt = np.atleast_1d(np.asarray(t, dtype=float))
        except (TypeError, ValueError):
            raise ParameterError(f"`t` must be an array of times in s, got {t!r}") from None
        if tt.ndim != 1:
            raise ParameterError(f"`t` must be 1-D, got an array of shape {tt.shape}")
        if not np.all(np.isfinite(tt)):
            raise ParameterError("`t` must contain only finite times")
        return self._evaluate(tt)

    __call__ = evaluate

    def source_key(self, joint: int) -> str:
        """The key (of :meth:`to_dict`, and of a scenario's ``reference`` table) that sets
        joint ``joint`` (0 or 1): ``"q1"`` / ``"q2"`` unless a kind says otherwise.  Error
        messages about a joint's reference name it."""
        return f"q{joint + 1}"

    def _evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Implementation of :meth:`evaluate` for a validated 1-D float array ``t`` (s)."""
        raise NotImplementedError

    def to_dict(self) -> dict[str, Any]:
        """Scenario-file description: ``{"kind": ..., <constructor arguments>}``.

        Values are plain ``str`` / ``float`` / ``list`` so that the dictionary can be
        written to TOML or JSON; :func:`reference_from_dict` inverts it.
        """
        raise NotImplementedError

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], **options: Any) -> Reference:
        """Build an instance from its :meth:`to_dict` description (without ``kind``).

        Parameters
        ----------
        d : mapping
            Constructor arguments by name.
        **options
            Extra keyword arguments some kinds accept (``arm`` for ``"cartesian"``).
        """
        return cls(**d, **options)

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(f"{type(self).__name__} is immutable; cannot set `{name}`")

    def __delattr__(self, name: str) -> None:
        raise AttributeError(f"{type(self).__name__} is immutable; cannot delete `{name}`")

    def _set(self, **values: Any) -> None:
        """Set attributes once, in ``__init__`` (the instance is immutable afterwards)."""
        for name, value in values.items():
            object.__setattr__(self, name, value)

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.to_dict().items() if k != "kind")
        return f"{type(self).__name__}({args})"

    def _key(self) -> Any:
        """Hashable identity used by ``==`` and ``hash``; by default the ``to_dict`` items."""
        return repr(sorted(self.to_dict().items()))

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return self._key() == other._key()  # type: ignore[attr-defined]

    def __hash__(self) -> int:
        return hash((type(self).__name__, self._key()))


def reference_from_dict(d: Mapping[str, Any], *, arm: Any = None) -> Reference:
    """Build a reference from its scenario-file description (the inverse of ``to_dict``).

    Parameters
    ----------
    d : mapping
        ``{"kind": <kind>, ...}`` with the constructor arguments of that kind; kinds are
        ``"expression"``, ``"setpoint"``, ``"step"``, ``"quintic"`` and ``"cartesian"``
        (see :data:`REFERENCE_KINDS`).
    arm : object with ``l1``, ``l2`` (m), optional
        For ``"cartesian"``: the arm whose inverse kinematics map the tip path.  If the
        dictionary also gives ``l1`` / ``l2`` they must agree with the arm.

    Returns
    -------
    Reference

    Raises
    ------
    ParameterError
        If ``d`` is not a mapping, ``kind`` is missing or unknown, a required key is
        missing, a key is not known for the kind, or a value is invalid; the message names
        the key.
    ExpressionError
        If an expression string is invalid (the message names the key and quotes it).
    """
    if not isinstance(d, Mapping):
        raise ParameterError(f"a reference must be a table (dict), got {d!r}")
    kinds = ", ".join(repr(k) for k in sorted(REFERENCE_KINDS))
    if "kind" not in d:
        raise ParameterError(f"`kind` is required in a reference; one of {kinds}")
    kind = d["kind"]
    cls = REFERENCE_KINDS.get(kind) if isinstance(kind, str) else None
    if cls is None:
        raise ParameterError(f"`kind` must be one of {kinds}, got {kind!r}")
    args = {k: v for k, v in d.items() if k != "kind"}
    for key in args:
        if not isinstance(key, str):
            raise ParameterError(f"keys of a reference must be strings, got {key!r}")
    _check_keys(cls, args)
    options = {"arm": arm} if arm is not None else {}
    return cls.from_dict(args, **options)


def _check_keys(cls: type[Reference], args: Mapping[str, Any]) -> None:
    """Keys of ``args`` must be ``__init__`` arguments (less ``cls._not_in_dict``)."""
    params = inspect.signature(cls.__init__).parameters
    names = [n for n in params if n != "self"]
    required = [
        n
        for n, p in params.items()
        if n != "self" and p.default is inspect.Parameter.empty and p.kind != p.VAR_KEYWORD
    ]
    allowed = [n for n in names if n not in getattr(cls, "_not_in_dict", ())]
    for key in args:
        if key not in allowed:
            raise ParameterError(
                f"unknown key `{key}` for a reference of kind {cls.kind!r}; "
                f"allowed keys are {', '.join(f'`{k}`' for k in allowed)}"
            )
    for key in required:
        if key not in args:
            raise ParameterError(f"`{key}` is required for a reference of kind {cls.kind!r}")


# ---- validation helpers for implementations ----------------------------------------


def finite(name: str, value: Any, unit: str = "") -> float:
    """``float(value)`` or :class:`ParameterError` naming ``name`` (``unit`` for the message)."""
    suffix = f" ({unit})" if unit else ""
    if isinstance(value, bool):
        raise ParameterError(f"`{name}` must be a number{suffix}, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"`{name}` must be a number{suffix}, got {value!r}") from None
    if not math.isfinite(v):
        raise ParameterError(f"`{name}` must be finite{suffix}, got {value!r}")
    return v


def joint_pair(name: str, value: Any, unit: str = "rad") -> tuple[float, float]:
    """A pair of finite numbers ``(joint 1, joint 2)`` or :class:`ParameterError`."""
    if isinstance(value, str | bytes) or not hasattr(value, "__len__"):
        raise ParameterError(
            f"`{name}` must be a pair of numbers (joint 1, joint 2) in {unit}, got {value!r}"
        )
    if len(value) != 2:
        raise ParameterError(
            f"`{name}` must be a pair of numbers (joint 1, joint 2) in {unit}, "
            f"got {len(value)} values {value!r}"
        )
    return (finite(f"{name}[0]", value[0], unit), finite(f"{name}[1]", value[1], unit))


def stack(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Two per-joint arrays of shape ``(n,)`` as one array of shape ``(n, 2)``."""
    return np.stack([a, b], axis=-1)


def expression_in_t(name: str, value: str | float | Expression) -> Expression:
    """Parse ``value`` as an expression in ``t``; errors start with ``name`` in backticks."""
    if isinstance(value, Expression):
        if value.variables != ("t",):
            raise ExpressionError(
                f"`{name}`: the expression must be in the variable `t` only, "
                f"got variables {value.variables!r}"
            )
        return value
    try:
        return parse_expression(value)
    except ExpressionError as exc:
        raise ExpressionError(f"`{name}`: {exc}") from None
