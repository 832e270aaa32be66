"""Exception hierarchy of armlab.

Every error raised for bad user input subclasses :class:`ArmlabError` and one of the
built-in ``ValueError`` / ``TypeError``, so callers may catch either.  Messages name the
field in backticks, quote the value and say what is allowed.
"""

from __future__ import annotations


class ArmlabError(Exception):
    """Base class of all armlab errors."""


class ParameterError(ArmlabError, ValueError):
    """A physical or controller parameter is invalid (e.g. a non-positive mass)."""


class ExpressionError(ArmlabError, ValueError):
    """An expression string uses syntax or names outside the allow-list."""


class WorkspaceError(ArmlabError, ValueError):
    """A Cartesian target lies outside the arm's workspace."""


class ScenarioError(ArmlabError, ValueError):
    """A scenario or study file is invalid; the message names the key path."""


class SimulationError(ArmlabError, RuntimeError):
    """A single simulation diverged; the message names the time (s) and the state."""


def check_finite_positive(name: str, value: float, *, allow_zero: bool = False) -> float:
    """Return ``float(value)`` or raise :class:`ParameterError` naming ``name``.

    Parameters
    ----------
    name : str
        Field name used in the message.
    value : float
        Value to check.
    allow_zero : bool
        Accept 0 as well as positive values.
    """
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"`{name}` must be a number, got {value!r}") from None
    if v != v or v in (float("inf"), float("-inf")):
        raise ParameterError(f"`{name}` must be finite, got {value!r}")
    if allow_zero:
        if v < 0:
            raise ParameterError(f"`{name}` must be >= 0, got {value!r}")
    elif v <= 0:
        raise ParameterError(f"`{name}` must be > 0, got {value!r}")
    return v


class SamplingWarning(UserWarning):
    """The control period is too long for the controller's gains (docs/model.md section 4)."""


class CompileNote(UserWarning):
    """A compiled function is being built for the first time (minutes on a small machine);
    it is cached for later runs (``$ARMLAB_CACHE_DIR``)."""
