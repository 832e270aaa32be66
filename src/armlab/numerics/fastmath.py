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

from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic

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


# ---- exp of a non-positive argument, tanh, log on (0, 1] (branch-free, vectorisable) ----
# Cody-Waite reduction by ln 2 (Cephes exp.c's split of ln 2), then the Taylor series of
# exp(r) to r^13 on |r| <= ln2 / 2: no division (a quotient costs as much as a dozen fused
# multiply-adds in a vector loop); the first omitted term r^14 / 14! is below 5e-18.
_LOG2E = 1.4426950408889634073599
_EC1 = 6.93145751953125e-1
_EC2 = 1.42860682030941723212e-6
_E2, _E3, _E4, _E5, _E6, _E7 = (1.0 / math.factorial(k) for k in range(2, 8))
_E8, _E9, _E10, _E11, _E12, _E13 = (1.0 / math.factorial(k) for k in range(8, 14))
#: Arguments below this give exp_neg's result of exp(EXP_MIN) = 4e-18 (instead of less).
EXP_MIN = -40.0


@intrinsic
def _double_from_bits(typingctx, bits):
    """The float64 whose IEEE 754 bit pattern is the int64 ``bits`` (an LLVM bitcast:
    one instruction, vectorisable)."""
    sig = types.float64(types.int64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return sig, codegen


@inline_jit
def _pow2_neg(m: int) -> float:
    """``2**-m`` for an integer ``0 <= m <= 1022``, exactly (its exponent field)."""
    return _double_from_bits((1023 - m) << 52)


@inline_jit
def _exp_parts(x: float) -> tuple[float, float]:
    """``(s, p)`` with ``exp(x) = s (1 + p)`` for ``x <= 0``: ``s = 2**-n`` and
    ``p = exp(r) - 1`` for the reduced ``|r| <= ln2 / 2`` (``x`` clamped to
    ``[EXP_MIN, 0]``)."""
    x = x if x > EXP_MIN else EXP_MIN
    x = x if x < 0.0 else 0.0
    n = math.floor(_LOG2E * x + 0.5)
    r = (x - n * _EC1) - n * _EC2
    p = ((((((_E13 * r + _E12) * r + _E11) * r + _E10) * r + _E9) * r + _E8) * r + _E7) * r
    p = r * (1.0 + r * (0.5 + r * (_E3 + r * (_E4 + r * (_E5 + r * (_E6 + p))))))
    return _pow2_neg(int(-n)), p


@inline_jit
def exp_neg(x: float) -> float:
    """``exp(x)`` for ``x <= 0``, relative error below 4e-16 on ``[EXP_MIN, 0]``;
    ``exp(EXP_MIN)`` (4.2e-18) below it and 1 above 0.  Branch-free and vectorisable
    (``math.exp`` is a libm call that keeps a loop scalar)."""
    s, p = _exp_parts(x)
    return s + s * p


@inline_jit
def tanh(y: float) -> float:
    """``tanh(y)``, absolute error below 3e-16 and relative error below 4e-16:
    ``(1 - t) / (1 + t)`` for ``t = exp(-2|y|) = s (1 + p)`` (:func:`_exp_parts`), written
    ``((1 - s) - s p) / ((1 + s) + s p)``, where ``1 - s`` and ``1 + s`` are exact (``s``
    is a power of two), so that the numerator has no cancellation for small ``|y|``
    (``s = 1``: it is ``-p``) and one formula serves every ``y``."""
    a = abs(y)
    s, p = _exp_parts(-2.0 * a)
    v = ((1.0 - s) - s * p) / ((1.0 + s) + s * p)
    return v if y >= 0.0 else -v


# Cephes log.c on [sqrt(1/2), sqrt(2)): log(1 + z) = z - z^2/2 + z^3 P(z) / Q(z).
_LP = (1.01875663804580931796e-4, 4.97494994976747001425e-1, 4.70579119878881725854e0,
       1.44989225341610930846e1, 1.79368678507819816313e1, 7.70838733755885391666e0)  # fmt: skip
_LQ = (1.12873587189167450590e1, 4.52279145837532221105e1, 8.29875266912776603211e1,
       7.11544750618563894466e1, 2.31251620126765340583e1)  # fmt: skip
_LN2 = 0.693147180559945309417


@inline_jit
def log_unit(x: float) -> float:
    """``log(x)`` (rad-free) for ``2**-63 <= x <= 1``, relative error a few 1e-16:
    the exponent found by comparisons with powers of two (exact scalings), then Cephes's
    rational form.  Branch-free and vectorisable."""
    m = 0  # x = f 2^-m: scale f up by 2^32, 2^16, ..., 2 while it is small
    f = x
    c = f < 2.3283064365386963e-10
    f = f * 4294967296.0 if c else f
    m += 32 if c else 0
    c = f < 1.52587890625e-05
    f = f * 65536.0 if c else f
    m += 16 if c else 0
    c = f < 0.00390625
    f = f * 256.0 if c else f
    m += 8 if c else 0
    c = f < 0.0625
    f = f * 16.0 if c else f
    m += 4 if c else 0
    c = f < 0.25
    f = f * 4.0 if c else f
    m += 2 if c else 0
    c = f < 0.5
    f = f * 2.0 if c else f
    m += 1 if c else 0
    # now x = f 2^-m, f in [1/2, 1]; move to [sqrt(1/2), sqrt(2))
    c = f < 0.7071067811865476
    f = f * 2.0 if c else f
    m += 1 if c else 0
    z = f - 1.0
    zz = z * z
    p = ((((_LP[0] * z + _LP[1]) * z + _LP[2]) * z + _LP[3]) * z + _LP[4]) * z + _LP[5]
    q = ((((z + _LQ[0]) * z + _LQ[1]) * z + _LQ[2]) * z + _LQ[3]) * z + _LQ[4]
    y = z * zz * p / q - 0.5 * zz + z
    return y - m * _LN2
