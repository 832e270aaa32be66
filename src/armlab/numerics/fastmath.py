"""Scalar math for the compiled loop that the compiler can vectorise.

numba has no vector math library on every machine, so ``math.sin`` / ``math.cos`` stay
scalar libm calls inside a loop over arms.  :func:`sincos` is a branch-free polynomial
(Cody-Waite range reduction by pi/2 in three parts, then the Cephes minimax polynomials
on [-pi/4, pi/4]) that LLVM turns into SIMD code.  Its error is below 2.5e-16 absolute for
``|x| < 1e5`` rad, checked against ``math.sin`` in the tests.  :func:`rotate` gives the sine
and cosine of ``x + d`` from those of ``x`` for a small ``d`` (``|d| <= ROT_MAX``) at a
third of the cost (the angle-sum identity and short Taylor series, no range reduction).

:func:`fmin`, :func:`fmax` and :func:`clip` are Python's ``min`` / ``max`` on two floats,
written as selects: numba compiles the builtins to calls of a separate function, and a call
that LLVM inlines only after its loop vectoriser has run keeps the whole loop scalar.
"""

from __future__ import annotations

import math

from armlab.numerics import inline_jit

# pi/2 split in three parts (Cephes DP1..DP3 doubled); the first two have short mantissas
# so that n * PIO2_1 and n * PIO2_2 are exact for the n that occur.
_PIO2_1 = 1.57079625129699707031e0
_PIO2_2 = 7.54978941586159635336e-8
_PIO2_3 = 5.39030285815811905290e-15
_TWO_OVER_PI = 0.636619772367581343076

# Cephes sin.c coefficients, valid on |z| <= pi/4.
_S0 = 1.58962301576546568060e-10
_S1 = -2.50507477628578072866e-8
_S2 = 2.75573136213857245213e-6
_S3 = -1.98412698295895385996e-4
_S4 = 8.33333333332211858878e-3
_S5 = -1.66666666666666307295e-1
_C0 = -1.13585365213876817300e-11
_C1 = 2.08757008419747316778e-9
_C2 = -2.75573141792967388112e-7
_C3 = 2.48015872888517045348e-5
_C4 = -1.38888888888730564116e-3
_C5 = 4.16666666666665929218e-2


@inline_jit
def sincos(x: float) -> tuple[float, float]:
    """Return ``(sin x, cos x)`` for ``x`` in rad, branch-free and vectorisable."""
    n = math.floor(x * _TWO_OVER_PI + 0.5)
    z = ((x - n * _PIO2_1) - n * _PIO2_2) - n * _PIO2_3
    zz = z * z
    sp = z + z * zz * (((((_S0 * zz + _S1) * zz + _S2) * zz + _S3) * zz + _S4) * zz + _S5)
    cp = (
        1.0
        - 0.5 * zz
        + zz * zz * (((((_C0 * zz + _C1) * zz + _C2) * zz + _C3) * zz + _C4) * zz + _C5)
    )
    k = int(n) & 3
    odd = (k & 1) == 1
    s = cp if odd else sp
    c = -sp if odd else cp
    neg = (k & 2) == 2
    s = -s if neg else s
    c = -c if neg else c
    return s, c


# |d| <= ROT_MAX: the Taylor series below, to d^9 for sin and d^10 for cos, are then
# exact to 1.2e-18 (the first omitted terms, d^11 / 11! and d^12 / 12!).
ROT_MAX = 0.125
_T3, _T5, _T7, _T9 = -1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362880.0
_T4, _T6, _T8, _T10 = 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40320.0, -1.0 / 3628800.0


@inline_jit
def rotate(s: float, c: float, d: float) -> tuple[float, float]:
    """Return ``(sin(x + d), cos(x + d))`` from ``s = sin x``, ``c = cos x``; ``d`` in rad.

    Valid for ``|d| <= ROT_MAX`` (the caller checks); error a few 1e-16 absolute.
    """
    dd = d * d
    sd = d + d * dd * (_T3 + dd * (_T5 + dd * (_T7 + dd * _T9)))
    cd = 1.0 - 0.5 * dd + dd * dd * (_T4 + dd * (_T6 + dd * (_T8 + dd * _T10)))
    return s * cd + c * sd, c * cd - s * sd


@inline_jit
def fmax(a: float, b: float) -> float:
    """``max(a, b)`` with Python's rule (``a`` unless ``b > a``)."""
    return b if b > a else a


@inline_jit
def fmin(a: float, b: float) -> float:
    """``min(a, b)`` with Python's rule (``a`` unless ``b < a``)."""
    return b if b < a else a


@inline_jit
def clip(x: float, lo: float, hi: float) -> float:
    """``min(max(x, lo), hi)``."""
    return fmin(fmax(x, lo), hi)
