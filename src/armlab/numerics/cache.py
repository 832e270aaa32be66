"""Where numba keeps the machine code of armlab's own compiled functions.

armlab has two kinds of compiled code.  The simulation loops are generated per controller
law into ``$ARMLAB_CACHE_DIR/kernels`` (:mod:`armlab.sim.kernels`), and numba caches them
beside those files.  The fixed functions (the plant's RK4 step, the environments' kernel,
the random numbers, ...) are ordinary ``@njit(cache=True)`` functions of the package, and
numba's own rule would put their cache in a ``__pycache__`` folder beside the installed
source (or in its user-wide folder when that is not writable).  :func:`install` puts a
numba cache locator in front of numba's own, for the package's source files only, so that
their cache lies in ``<root>/numba/<digest>/<module folder>`` under the same :func:`cache_root` as
the kernels: one folder to move (``ARMLAB_CACHE_DIR``), copy or delete.  Functions outside
the package (the user's own) keep numba's rules, and so does everything when
``NUMBA_CACHE_DIR`` is set.

numba checks a cached function against the time stamp and size of its own source file
only, not against the functions it calls or the numbers it reads from other modules.  An
edit of ``numerics/fastmath.py`` alone (a ``git pull`` of a clone) would then leave the
plant step's cached machine code, built from the old ``sincos``, in use.  The locator
therefore puts the cache in a folder named by :func:`sources_digest`, a hash of every
source file of the sub-packages that compiled code is built from (:data:`COMPILED_FROM`):
a change to any of them starts a new folder, and the functions compile afresh.  The
kernels' digests (:mod:`armlab.sim.kernels`) cover what the loops import.
"""

from __future__ import annotations

import functools
import hashlib
import os
from collections.abc import Iterable
from pathlib import Path

#: The folder of the armlab package (the source files whose cache :func:`install` moves).
PACKAGE = Path(__file__).resolve().parents[1]


def cache_root() -> Path:
    """``$ARMLAB_CACHE_DIR``, or ``~/.cache/armlab``: the root of armlab's compile cache."""
    root = os.environ.get("ARMLAB_CACHE_DIR")
    return Path(root) if root else Path.home() / ".cache" / "armlab"


#: The sub-packages whose files the package's compiled functions are built from: their own
#: source, the numba functions they call and the module numbers (row offsets, coefficients)
#: they read.
COMPILED_FROM = ("control", "disturbance", "gym", "model", "numerics", "sim")


def digest_files(files: Iterable[Path], package: Path) -> str:
    """SHA-1 (hex) of the paths relative to ``package`` and the bytes of ``files``, in the
    order given: the digest of compiled code's sources (here and in
    :mod:`armlab.sim.kernels`)."""
    h = hashlib.sha1()
    for f in files:
        h.update(f.relative_to(package).as_posix().encode())
        h.update(f.read_bytes())
    return h.hexdigest()


def digest_sources(package: Path) -> str:
    """A hash (16 hex digits) of every ``.py`` file in the :data:`COMPILED_FROM`
    sub-packages of the folder ``package`` (:func:`digest_files`).

    Parameters
    ----------
    package : Path
        The folder of an ``armlab`` package.

    Returns
    -------
    str
    """
    files = [f for sub in COMPILED_FROM for f in sorted(package.joinpath(sub).rglob("*.py"))]
    return digest_files(files, package)[:16]


@functools.cache
def sources_digest() -> str:
    """:func:`digest_sources` of this package (read once per process): the name of the
    folder that holds the cache of its compiled functions."""
    return digest_sources(PACKAGE)


def install() -> bool:
    """Put :class:`ArmlabCacheLocator` first among numba's cache locators (once).

    Returns
    -------
    bool
        True if the locator is installed (now or before), False where ``NUMBA_CACHE_DIR``
        is set (numba's own locator then decides for every function).
    """
    from numba.core import caching, config

    if config.CACHE_DIR:
        return False
    classes = caching.CacheImpl._locator_classes
    if ArmlabCacheLocator not in classes:
        classes.insert(0, ArmlabCacheLocator)
    return True


def _locator_base():
    from numba.core import caching

    return caching._SourceFileBackedLocatorMixin, caching._CacheLocator


class ArmlabCacheLocator(*_locator_base()):
    """numba cache locator: a source file of the armlab package has its cache in
    ``cache_root()/numba/<sources_digest()>/armlab/<sub-package>`` (the root read when the
    function is decorated, i.e. when its module is imported)."""

    def __init__(self, py_func, py_file: str) -> None:
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        rel = Path(py_file).resolve().parent.relative_to(PACKAGE.parent)
        self._cache_path = str(cache_root() / "numba" / sources_digest() / rel)

    def get_cache_path(self) -> str:
        return self._cache_path

    @classmethod
    def from_function(cls, py_func, py_file: str):
        """The locator for ``py_func``, or None when its file is not armlab's own."""
        try:
            Path(py_file).resolve().relative_to(PACKAGE)
        except (ValueError, OSError):
            return None
        return super().from_function(py_func, py_file)
