"""The linear stability region of the classical fourth-order Runge-Kutta method.

The plant's fixed-step RK4 (:mod:`armlab.sim.rk4`) applied to ``x' = lambda x`` gives
``x_{k+1} = R(h lambda) x_k`` with the stability function

    R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24

(the Taylor polynomial of ``exp z``; Hairer and Wanner, *Solving Ordinary Differential
Equations II*, 2nd ed., Springer 1996, section IV.2, eq. 2.10 and fig. 2.1).  The step is
stable for that mode iff ``|R(h lambda)| <= 1``.  On the negative real axis the region
ends where ``R(z) = 1``, i.e. at the real root of ``z^3 + 4 z^2 + 12 z + 24 = 0``:
``z = -2.7853`` (:data:`RK4_REAL_LIMIT`); on the imaginary axis at ``|z| = 2 sqrt 2``.
A ray ``r e^{i theta}`` into the left half-plane leaves the region once, at
:func:`rk4_ray_limit`.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["RK4_REAL_LIMIT", "rk4_factor", "rk4_ray_limit", "rk4_stable"]

#: Coefficients ``1 / k!`` of ``R(z)``, lowest power first.
_A = np.array([1.0 / math.factorial(k) for k in range(5)])


def _real_limit() -> float:
    roots = np.roots([1.0, 4.0, 12.0, 24.0])  # (R(z) - 1) / (z / 24)
    real = roots[np.abs(roots.imag) < 1e-12].real
    return float(-real[0])


#: ``|h lambda|`` at which RK4 turns unstable on the negative real axis: 2.785293563...
RK4_REAL_LIMIT: float = _real_limit()


def rk4_factor(z: complex | np.ndarray) -> np.ndarray:
    """``|R(z)|``: the factor by which one RK4 step of ``x' = lambda x`` scales ``x``,
    ``z = h lambda`` (Hairer and Wanner II, section IV.2)."""
    z = np.asarray(z, dtype=complex)
    return np.abs(1.0 + z * (1.0 + z * (0.5 + z * (1.0 / 6.0 + z * (1.0 / 24.0)))))


def rk4_stable(z: complex | np.ndarray, tol: float = 1e-12) -> np.ndarray:
    """Whether ``|R(z)| <= 1`` (to ``tol``) for each ``z = h lambda``."""
    return rk4_factor(z) <= 1.0 + tol


def rk4_ray_limit(angle: float) -> float:
    """Where the ray ``r e^{i angle}`` leaves RK4's stability region: the smallest
    ``r > 0`` with ``|R(r e^{i angle})| = 1``.

    Parameters
    ----------
    angle : float
        rad, in ``(pi/2, pi]`` (the left half-plane; ``pi`` is the negative real axis).

    Returns
    -------
    float
        The limit of ``|h lambda|`` along that ray (:data:`RK4_REAL_LIMIT` at ``pi``).

    Notes
    -----
    ``|R(r w)|^2 - 1 = sum_n c_n r^n`` with ``c_n = sum_{j+k=n} a_j a_k cos((j-k) angle)``
    and ``a_k = 1/k!``; its smallest positive real root is the limit (the polynomial is
    ``2 r cos(angle) < 0`` near 0, inside the region).
    """
    if not (math.pi / 2 < angle <= math.pi):
        raise ValueError(f"`angle` must be in (pi/2, pi] rad, got {angle!r}")
    c = np.zeros(9)
    for j in range(5):
        for k in range(5):
            c[j + k] += _A[j] * _A[k] * math.cos((j - k) * angle)
    roots = np.roots(c[1:][::-1])  # divided by r: c_0 = 1 - 1 = 0
    real = roots[(np.abs(roots.imag) < 1e-9 * np.maximum(1.0, np.abs(roots))) & (roots.real > 0)]
    return float(np.min(real.real))
