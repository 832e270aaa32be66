"""One compiled loop per controller law, cached on disk.

numba can only cache functions defined at the top level of a real file, and it inlines a
law into the loop only when the law is a compile-time global of the loop's module.  So for
each law this module writes a copy of :mod:`armlab.sim.loop` whose ``CONTROL_LAW`` import
line names that law, into ``$ARMLAB_CACHE_DIR`` (default ``~/.cache/armlab/kernels``), and
imports it.  The file name carries a hash of the loop source and of every module a law
can inline (``armlab.control``, ``armlab.numerics``, ``armlab.model.dynamics``,
``armlab.sim.rk4``): numba's own cache checks only the file of the cached function, so
without this a change to an inlined helper would reuse stale machine code.  A second
process finds the file and numba's cache beside it and does not compile again.
"""

from __future__ import annotations

import hashlib
import importlib.util
import inspect
import os
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

from armlab.sim import loop as _loop

_MARK = "from armlab.control._law import zero_law as control_law  # CONTROL_LAW"
_loaded: dict[tuple[str, str], ModuleType] = {}


def cache_dir() -> Path:
    """Folder for generated loop modules (``$ARMLAB_CACHE_DIR`` or ``~/.cache/armlab``)."""
    root = os.environ.get("ARMLAB_CACHE_DIR")
    base = Path(root) if root else Path.home() / ".cache" / "armlab"
    return base / "kernels"


def _source_of(module_name: str) -> str:
    return inspect.getsource(sys.modules[module_name])


_dep_digest: str | None = None


def _dependencies_digest() -> str:
    """Hash of the sources that compiled loops inline (computed once per process)."""
    global _dep_digest
    if _dep_digest is None:
        root = Path(__file__).resolve().parents[1]
        files = sorted(
            [*root.joinpath("control").glob("*.py"), *root.joinpath("numerics").glob("*.py"),
             root / "model" / "dynamics.py", root / "sim" / "loop.py",
             root / "sim" / "rk4.py"]
        )  # fmt: skip
        h = hashlib.sha1()
        for f in files:
            h.update(f.name.encode())
            h.update(f.read_bytes())
        _dep_digest = h.hexdigest()
    return _dep_digest


def loop_module(law: Callable) -> ModuleType:
    """Return the loop module compiled for ``law`` (a module-level numba function)."""
    mod_name = law.py_func.__module__ if hasattr(law, "py_func") else law.__module__
    fn_name = law.__name__
    key = (mod_name, fn_name)
    if key in _loaded:
        return _loaded[key]
    if key == ("armlab.control._law", "zero_law"):
        _loaded[key] = _loop
        return _loop
    template = _source_of(_loop.__name__)
    if _MARK not in template:  # pragma: no cover - guards the template itself
        raise RuntimeError("armlab.sim.loop lost its CONTROL_LAW marker line")
    src = template.replace(_MARK, f"from {mod_name} import {fn_name} as control_law")
    law_src = _source_of(mod_name)
    digest = hashlib.sha1((src + law_src + _dependencies_digest()).encode()).hexdigest()[:12]
    stem = f"loop_{mod_name.replace('.', '_')}_{fn_name}_{digest}"
    folder = cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{stem}.py"
    if not path.exists() or path.read_text() != src:
        fd, tmp = tempfile.mkstemp(dir=folder, suffix=".tmp")
        with os.fdopen(fd, "w") as fh:
            fh.write(src)
        os.replace(tmp, path)  # atomic: concurrent workers never see half a file
    spec = importlib.util.spec_from_file_location(f"armlab_kernels.{stem}", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    _loaded[key] = module
    return module
