"""Input checks of the Gymnasium environments: their parameters, reset arguments, actions.

Each check raises :class:`~armlab.errors.ParameterError` naming the field in backticks,
quoting the value and saying what is allowed (``docs/gym.md``, *Parameters*).  Booleans
are not numbers here (``True`` is refused where a number or an integer is asked for),
nor are strings that look like numbers.  The action check of the vector environment is
one vectorised numpy pass over the whole batch (no Python per arm).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from numbers import Integral, Real
from typing import Any

import numpy as np

from armlab.errors import ParameterError

#: How many bad arms an action error lists (then "... and k more").
MAX_LISTED = 5

#: What the environments do with an action, said in every action error.
ACTION_RULE = (
    "finite (nan and inf are refused; each finite entry is then clipped to [-1, 1], so "
    "finite values outside it are accepted and act as -1 or 1)"
)


def is_number(value: Any) -> bool:
    """True for a real number that is not a boolean (``int``, ``float``, numpy scalars)."""
    return isinstance(value, Real) and not isinstance(value, bool | np.bool_)


def _bound_text(allow_zero: bool) -> str:
    return ">= 0" if allow_zero else "> 0"


def number(name: str, value: Any, *, allow_zero: bool, unit: str = "") -> float:
    """``float(value)``, or :class:`ParameterError` unless ``value`` is a finite real
    number ``> 0`` (``>= 0`` with ``allow_zero``), not a boolean or a string."""
    unit_text = f" ({unit})" if unit else ""
    want = f"a finite number {_bound_text(allow_zero)}{unit_text}"
    if not is_number(value):
        raise ParameterError(f"`{name}` must be {want}, got {value!r}")
    v = float(value)
    if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise ParameterError(f"`{name}` must be {want}, got {value!r}")
    return v


def pair(name: str, value: Any, *, allow_zero: bool, scalar: bool, unit: str = "") -> np.ndarray:
    """The (2,) float array of a per-joint value, or :class:`ParameterError`.

    Parameters
    ----------
    name : str
        Field name used in the message.
    value : number or sequence of 2 numbers
        A pair (joint 1, joint 2) of finite real numbers (not booleans, not strings),
        ``> 0``, or ``>= 0`` with ``allow_zero``; with ``scalar`` one number for both
        joints is allowed too.
    allow_zero : bool
        Accept 0.
    scalar : bool
        Accept one number (used for both joints).
    unit : str
        Unit named in the message.
    """
    unit_text = f", {unit}" if unit else ""
    bound = _bound_text(allow_zero)
    if scalar:
        want = f"a finite number {bound} or a pair of them (joint 1, 2{unit_text})"
    else:
        want = f"a pair of finite numbers {bound} (joint 1, 2{unit_text})"
    entries: list[Any] | None = None
    if scalar and is_number(value):
        entries = [value, value]
    elif isinstance(value, np.ndarray):
        if scalar and value.shape == ():
            entries = [value.item()] * 2
        elif value.shape == (2,):
            entries = list(value)
    elif isinstance(value, list | tuple) and len(value) == 2:
        entries = list(value)
    if entries is None or not all(is_number(v) for v in entries):
        raise ParameterError(f"`{name}` must be {want}, got {value!r}")
    arr = np.array([float(v) for v in entries])
    if not np.all(np.isfinite(arr)) or np.any(arr < 0) or (not allow_zero and np.any(arr == 0)):
        raise ParameterError(f"`{name}` must be {want}, got {value!r}")
    return arr


def integer(name: str, value: Any, low: int = 1, *, none_ok: bool = False) -> int | None:
    """``int(value)`` for an integer ``>= low`` (not a boolean), ``None`` for ``None``
    where ``none_ok``; else :class:`ParameterError`."""
    if value is None and none_ok:
        return None
    if not isinstance(value, Integral) or isinstance(value, bool | np.bool_) or value < low:
        also = " or None" if none_ok else ""
        raise ParameterError(f"`{name}` must be an integer >= {low}{also}, got {value!r}")
    return int(value)


def check_render_mode(mode: Any, allowed: list[str]) -> None:
    """:class:`ParameterError` unless ``mode`` is None or one of ``allowed``."""
    if mode is not None and not (isinstance(mode, str) and mode in allowed):
        raise ParameterError(f"`render_mode` must be None or one of {allowed}, got {mode!r}")


def check_options(options: Any, allowed: tuple[str, ...]) -> dict[str, Any]:
    """A copy of the ``reset`` options (None: none), refusing a non-mapping and unknown
    keys."""
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise ParameterError(
            f"`options` must be None or a dict with keys among {', '.join(allowed)}, got "
            f"{options!r}"
        )
    for key in options:
        if key not in allowed:
            raise ParameterError(f"unknown reset option `{key}`; allowed: {', '.join(allowed)}")
    return dict(options)


def check_seed(name: str, seed: Any) -> int | None:
    """``None`` or an integer ``>= 0`` (not a boolean), Gymnasium's seeds; else
    :class:`ParameterError`."""
    if seed is None:
        return None
    if not isinstance(seed, Integral) or isinstance(seed, bool | np.bool_) or seed < 0:
        raise ParameterError(f"`{name}` must be None or an integer >= 0, got {seed!r}")
    return int(seed)


def as_actions(name: str, actions: Any, shape: tuple[int, ...]) -> np.ndarray:
    """``actions`` as a float64 array of ``shape``, or :class:`ParameterError` (not
    numbers, booleans, or another shape); the values are checked by :func:`check_finite`."""
    a = np.asarray(actions)
    if a.dtype.kind not in "iuf":
        raise ParameterError(
            f"`{name}` must be an array of real numbers (not booleans or strings), got dtype "
            f"{a.dtype} ({actions!r})"
        )
    if a.shape != shape:
        raise ParameterError(f"`{name}` must have shape {shape}, got shape {a.shape}")
    return np.asarray(a, dtype=np.float64)


def check_finite(name: str, actions: np.ndarray, ignored: np.ndarray | None = None) -> None:
    """:class:`ParameterError` if an action the step uses is not finite (nan, inf).

    Parameters
    ----------
    name : str
        ``"action"`` (single environment, shape (2,)) or ``"actions"`` (vector, (n, 2)).
    actions : float64 array
        The actions (unitless, torque over ``tau_max``).
    ignored : (n,) bool array, optional
        Arms whose action the step ignores (next-step autoreset): not checked.

    Notes
    -----
    A batch is checked with one vectorised pass, ``np.isfinite(actions).all()`` (18 us at
    16,384 arms, 0.6 % of the step there; ``benchmarks/gym.py --only-action-check``); only
    a batch with a non-finite entry is looked at again, still vectorised, to name its
    arms.  The single environment's two entries go through :func:`math.isfinite` (0.4 us
    against 2.3 us for the numpy call on two numbers).
    """
    if actions.ndim == 1:
        if not all(map(math.isfinite, actions.tolist())):
            raise ParameterError(f"`{name}` must be {ACTION_RULE}, got {actions!r}")
        return
    if np.isfinite(actions).all():
        return
    bad = ~np.isfinite(actions).all(axis=1)
    if ignored is not None:
        bad &= ~ignored
    idx = np.flatnonzero(bad)
    if idx.size == 0:
        return
    listed = ", ".join(f"env {i} {actions[i].tolist()}" for i in idx[:MAX_LISTED])
    more = f" and {idx.size - MAX_LISTED} more" if idx.size > MAX_LISTED else ""
    raise ParameterError(
        f"`{name}` must be {ACTION_RULE}; got a non-finite action at {idx.size} env(s): "
        f"{listed}{more}"
    )
