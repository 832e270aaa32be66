"""Scalar functions for laws (numba, inlined and vectorised with the loop).

Import them into the file of a law: ``from armlab.control.functions import sat, sign``.
Python's ``math`` module works too (``math.tanh``, ``math.sqrt``); builtin ``min`` /
``max`` compile to calls that keep the loop scalar, so use :func:`fmin` / :func:`fmax` /
:func:`clip` instead.
"""

from __future__ import annotations

import math

from armlab.model.dynamics import sgn as sign
from armlab.numerics import inline_jit
from armlab.numerics.fastmath import clip, fmax, fmin

__all__ = ["clip", "fmax", "fmin", "sat", "sig", "sig_lin", "sign"]


@inline_jit
def sat(x: float) -> float:
    """``x`` clipped to [-1, 1] (the boundary-layer switch, Slotine 1984)."""
    return clip(x, -1.0, 1.0)


@inline_jit
def sig(x: float, p: float) -> float:
    """``|x|^p sign(x)`` (the odd power of terminal and super-twisting sliding modes)."""
    return math.copysign(math.pow(abs(x), p), x)


@inline_jit
def sig_lin(x: float, p: float, delta: float) -> float:
    """``sig(x)^p`` for ``|x| >= delta``, the chord ``x delta^(p-1)`` inside (continuous).

    For ``p < 1`` this caps the slope at ``delta^(p-1)`` (the slope of ``sig`` is infinite
    at 0, which makes a sampled loop chatter).
    """
    return x * math.pow(fmax(abs(x), delta), p - 1.0)
