"""The SIMD width numba compiles for: 512-bit vectors where the CPU has AVX-512.

LLVM's cost model for recent Intel cores (Ice Lake and later) carries the tuning flag
``prefer-256-bit``: even with AVX-512 it vectorises loops 4 doubles wide, to avoid the
clock drop that 512-bit instructions cost on the first AVX-512 parts.  armlab's batch loop
is pure arithmetic over arms, and on this project's machines 8 doubles a vector runs it
1.1-1.4x faster (``benchmarks/batch.py`` prints both).  :func:`prefer_wide_vectors`
therefore sets numba's ``CPU_FEATURES`` to the host's features minus that flag.

This is process-wide: it applies to every function numba compiles afterwards, the
user's own included (the arithmetic is the same, lane for lane; only the vector width
changes).  It is skipped when the host has no AVX-512, when the user has set
``NUMBA_CPU_FEATURES`` or ``NUMBA_CPU_NAME``, when numba's config already names features,
and when ``ARMLAB_WIDE_VECTORS=0``.  It must run before numba compiles anything, so
``armlab.numerics`` calls it on import (every compiled module of armlab imports it).
"""

from __future__ import annotations

import os

ENV = "ARMLAB_WIDE_VECTORS"
_OFF = ("0", "false", "no", "off")


def prefer_wide_vectors() -> bool:
    """Let LLVM vectorise with 512-bit registers on an AVX-512 host.

    Returns
    -------
    bool
        True if this call (or an earlier one) set the features, False if it left them.
    """
    from numba.core import config

    if os.environ.get(ENV, "1").strip().lower() in _OFF:
        return False
    if config.CPU_FEATURES is not None:
        return config.CPU_FEATURES.endswith(",-prefer-256-bit")
    if "NUMBA_CPU_FEATURES" in os.environ or "NUMBA_CPU_NAME" in os.environ:
        return False
    from numba.core.codegen import get_host_cpu_features

    features = get_host_cpu_features()
    if "+avx512f" not in features.split(","):
        return False
    config.CPU_FEATURES = features + ",-prefer-256-bit"
    return True


def vector_width_bits() -> int:
    """The widest vectors (bits) LLVM will pick for doubles in this process."""
    from numba.core import config
    from numba.core.codegen import get_host_cpu_features

    features = (config.CPU_FEATURES or get_host_cpu_features()).split(",")
    if "+avx512f" in features and "-prefer-256-bit" in features:
        return 512
    if "+avx" in features or "+avx2" in features:
        return 256
    return 128
