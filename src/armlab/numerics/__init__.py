"""Scalar numerics for compiled loops: vectorisable sin/cos, counter-based random numbers.

:data:`inline_jit` is the decorator for every function the loop calls per arm (controller
laws, dynamics, math): numba inlines it into the loop, and ``error_model="numpy"`` drops the
Python-style zero-division checks whose branches would stop the loop from vectorising
(a division by zero gives inf/NaN, which the loop's divergence check catches).
"""

from numba import njit

from armlab.numerics import cache
from armlab.numerics.target import prefer_wide_vectors

prefer_wide_vectors()  # before numba compiles anything of armlab; see armlab.numerics.target
cache.install()  # before any of armlab's functions is decorated; see armlab.numerics.cache

inline_jit = njit(cache=True, inline="always", error_model="numpy")
