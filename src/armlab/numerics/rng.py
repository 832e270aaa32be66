"""Counter-based random numbers for the compiled loop.

A value depends only on ``(seed, stream, index)`` (SplitMix64 finaliser, Steele et al.,
"Fast splittable pseudorandom number generators", OOPSLA 2014), so a random disturbance
repeats from its seed whatever the batch size, block layout or worker that computes it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from armlab.numerics import inline_jit
from armlab.numerics.fastmath import log_unit, sincos

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX_N = np.uint64(0xD1B54A32D192ED03)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S11 = np.uint64(11)
_INV53 = 1.0 / 9007199254740992.0  # 2**-53


@njit(cache=True, error_model="numpy")
def hash_uniform(seed: np.uint64, stream: int, index: int) -> float:
    """Uniform number in [0, 1) for ``(seed, stream, index)``."""
    x = seed + np.uint64(stream + 1) * _GOLDEN + np.uint64(index) * _MIX_N
    x = (x ^ (x >> _S30)) * _M1
    x = (x ^ (x >> _S27)) * _M2
    x = x ^ (x >> _S31)
    return float(x >> _S11) * _INV53


@njit(cache=True, error_model="numpy")
def hash_normal(seed: np.uint64, stream: int, index: int) -> float:
    """Standard normal number for ``(seed, stream, index)`` (Box-Muller, first output)."""
    u1 = hash_uniform(seed, 2 * stream, index)
    u2 = hash_uniform(seed, 2 * stream + 1, index)
    return math.sqrt(-2.0 * math.log(1.0 - u1)) * math.cos(2.0 * math.pi * u2)


@inline_jit
def _uniform_inline(seed: np.uint64, stream: int, index: int) -> float:
    """:func:`hash_uniform`, inlined (the same integer steps, so the same number)."""
    x = seed + np.uint64(stream + 1) * _GOLDEN + np.uint64(index) * _MIX_N
    x = (x ^ (x >> _S30)) * _M1
    x = (x ^ (x >> _S27)) * _M2
    x = x ^ (x >> _S31)
    return float(x >> _S11) * _INV53


@inline_jit
def hash_normal_pair_fast(seed: np.uint64, stream: int, index: int) -> tuple[float, float]:
    """Both outputs ``(r cos(2 pi u2), r sin(2 pi u2))``, ``r = sqrt(-2 log(1 - u1))``, of
    the Box-Muller transform of :func:`hash_normal`'s uniforms ``u1``, ``u2``: two
    independent standard normal numbers (Box and Muller, Ann. Math. Statist. 29(2), 1958)
    for the cost of one, the first :func:`hash_normal`'s.  For vectorised loops: the
    polynomial ``log`` and ``sincos`` of :mod:`armlab.numerics.fastmath` (each within a
    few 1e-16 of libm's, so the first agrees with :func:`hash_normal` to about 1e-15)."""
    u1 = _uniform_inline(seed, 2 * stream, index)
    u2 = _uniform_inline(seed, 2 * stream + 1, index)
    s, c = sincos(2.0 * math.pi * u2)
    r = math.sqrt(-2.0 * log_unit(1.0 - u1))
    return r * c, r * s
