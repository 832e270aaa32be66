"""The loop's scalar numerics: polynomial sin/cos and counter-based random numbers."""

from __future__ import annotations

import numpy as np
from numba import njit

from armlab.numerics.fastmath import sincos
from armlab.numerics.rng import hash_normal, hash_uniform


@njit
def _sincos_many(x):
    s = np.empty_like(x)
    c = np.empty_like(x)
    for i in range(x.size):
        s[i], c[i] = sincos(x[i])
    return s, c


def test_polynomial_sincos_matches_libm_to_a_few_ulp():
    rng = np.random.default_rng(0)
    special = np.array([0.0, np.pi / 4, -np.pi / 4, np.pi / 2, np.pi, 1e-300])
    x = np.concatenate([rng.uniform(-4, 4, 200_000), rng.uniform(-1e4, 1e4, 50_000), special])
    s, c = _sincos_many(x)
    assert np.abs(s - np.sin(x)).max() < 2.5e-16
    assert np.abs(c - np.cos(x)).max() < 2.5e-16
    big = np.abs(x) > 100
    assert np.abs(s[big] - np.sin(x[big])).max() < 1e-12  # range reduction stays accurate


def test_hash_uniform_is_uniform_and_depends_only_on_its_counters():
    seed = np.uint64(12345)
    u = np.array([hash_uniform(seed, 0, n) for n in range(20_000)])
    assert u.min() >= 0.0 and u.max() < 1.0
    assert abs(u.mean() - 0.5) < 0.01 and abs(u.var() - 1 / 12) < 0.003
    # the same counters give the same value; another stream or seed gives another
    assert hash_uniform(seed, 0, 17) == u[17]
    assert hash_uniform(seed, 1, 17) != u[17]
    assert hash_uniform(np.uint64(12346), 0, 17) != u[17]
    # neighbouring indices are uncorrelated
    assert abs(np.corrcoef(u[:-1], u[1:])[0, 1]) < 0.03


def test_hash_normal_has_unit_variance():
    z = np.array([hash_normal(np.uint64(9), 0, n) for n in range(20_000)])
    assert abs(z.mean()) < 0.03 and abs(z.std() - 1.0) < 0.03
