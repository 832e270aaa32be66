"""The loop's scalar numerics: polynomial sin/cos and counter-based random numbers."""

from __future__ import annotations

import numpy as np
from numba import njit

from armlab.numerics.fastmath import (
    ROT_MAX,
    clip,
    exp_neg,
    fmax,
    fmin,
    log_unit,
    rotate,
    sincos,
    tanh,
)
from armlab.numerics.rng import hash_normal, hash_normal_pair_fast, hash_uniform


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


@njit
def _rotate_many(s0, c0, d):
    s = np.empty_like(d)
    c = np.empty_like(d)
    for i in range(d.size):
        s[i], c[i] = rotate(s0[i], c0[i], d[i])
    return s, c


def test_rotation_by_small_increments_matches_libm():
    rng = np.random.default_rng(1)
    x = rng.uniform(-7, 7, 100_000)
    d = rng.uniform(-ROT_MAX, ROT_MAX, x.size)
    s, c = _rotate_many(np.sin(x), np.cos(x), d)
    # the sin/cos of x + d, not of the rounded sum: compare in extended precision
    xl = x.astype(np.longdouble) + d.astype(np.longdouble)
    assert np.abs(s - np.sin(xl)).max() < 6e-16
    assert np.abs(c - np.cos(xl)).max() < 6e-16


@njit
def _minmax(a, b):
    return fmin(a, b), fmax(a, b), clip(a, -1.0, 1.0)


def test_select_min_max_follow_python_builtins():
    values = [-2.0, -1.0, -0.0, 0.0, 0.5, 1.0, 3.0, np.inf, -np.inf, np.nan]
    for a in values:
        for b in values:
            lo, hi, cl = _minmax(a, b)
            for got, want in ((lo, min(a, b)), (hi, max(a, b)), (cl, min(max(a, -1.0), 1.0))):
                assert (np.isnan(got) and np.isnan(want)) or (
                    got == want and np.signbit(got) == np.signbit(want)
                )


def test_wide_vectors_respect_the_opt_out_and_user_settings():
    import subprocess
    import sys

    code = (
        "import armlab; from armlab.numerics.target import vector_width_bits; "
        "from numba.core import config; print(vector_width_bits(), config.CPU_FEATURES)"
    )

    def run(**env):
        import os

        e = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_CPU")}
        e.pop("ARMLAB_WIDE_VECTORS", None)
        e.update(env)
        out = subprocess.run([sys.executable, "-c", code], env=e, capture_output=True,
                             text=True, check=True)  # fmt: skip
        return out.stdout.split()

    from numba.core.codegen import get_host_cpu_features

    has_512 = "+avx512f" in get_host_cpu_features().split(",")
    width, features = run()
    if has_512:
        assert int(width) == 512 and features.endswith(",-prefer-256-bit")
    else:
        assert int(width) <= 256 and features == "None"
    width, features = run(ARMLAB_WIDE_VECTORS="0")
    assert int(width) <= 256 and features == "None"
    width, features = run(NUMBA_CPU_FEATURES="+avx2")
    assert features == "+avx2"  # the user's setting wins


@njit
def _fast_many(x, seed):
    e = np.empty_like(x)
    t = np.empty_like(x)
    lg = np.empty_like(x)
    z0 = np.empty(x.size)
    pair = np.empty((x.size, 2))
    for i in range(x.size):
        e[i] = exp_neg(-abs(x[i]))
        t[i] = tanh(x[i])
        lg[i] = log_unit(min(abs(x[i]) / 100.0, 1.0) + 2.0**-53)
        z0[i] = hash_normal(seed, 3, i)
        pair[i, 0], pair[i, 1] = hash_normal_pair_fast(seed, 3, i)
    return e, t, lg, z0, pair


def test_polynomial_exp_tanh_log_and_fast_normals_match_libm():
    rng = np.random.default_rng(1)
    x = np.concatenate([rng.uniform(-60, 60, 100_000), rng.uniform(-0.02, 0.02, 50_000),
                        np.logspace(-15, 2, 2000), [0.0, 40.0, -40.0, 1e-300]])  # fmt: skip
    e, t, lg, z0, pair = _fast_many(x, np.uint64(99))
    ref = np.exp(-np.abs(x))
    inside = np.abs(x) <= 40.0
    assert np.max(np.abs(e[inside] - ref[inside]) / ref[inside]) < 4e-16
    assert np.max(np.abs(e - ref)) < 5e-18 + 4e-16 * ref.max()  # clamped below exp(-40)
    assert np.max(np.abs(t - np.tanh(x))) < 3e-16
    assert np.all(np.abs(t) <= 1.0) and np.array_equal(np.sign(t), np.sign(np.tanh(x)))
    y = np.minimum(np.abs(x) / 100.0, 1.0) + 2.0**-53
    assert np.max(np.abs(lg - np.log(y)) / np.maximum(np.abs(np.log(y)), 1e-300)) < 4e-16
    # the pair's first: the same normal numbers as hash_normal
    assert np.max(np.abs(pair[:, 0] - z0)) < 1e-14
    # the pair's second: the sine of the same uniforms (recomputed here with libm); the
    # two are uncorrelated standard normals
    u1 = np.array([hash_uniform(np.uint64(99), 6, i) for i in range(x.size)])
    u2 = np.array([hash_uniform(np.uint64(99), 7, i) for i in range(x.size)])
    sine = np.sqrt(-2.0 * np.log(1.0 - u1)) * np.sin(2.0 * np.pi * u2)
    assert np.max(np.abs(pair[:, 1] - sine)) < 1e-14
    n = x.size  # 152,004 draws: the sample moments are within 5 standard errors
    assert abs(pair[:, 1].mean()) < 5 / np.sqrt(n)
    assert abs(pair[:, 1].std() - 1) < 5 / np.sqrt(2 * n)
    assert abs(np.corrcoef(pair[:, 0], pair[:, 1])[0, 1]) < 5 / np.sqrt(n)
