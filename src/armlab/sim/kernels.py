"""Compiled laws and loops, cached on disk and keyed on every source they use.

For a controller class (and each value of its static parameters) this module writes two
files into ``$ARMLAB_CACHE_DIR`` (default ``~/.cache/armlab``, folder ``kernels``):

* ``law_<class>_<digest>.py``: the law rewritten by :mod:`armlab.sim.lawgen`, as an
  inlinable numba function ``law`` and a stand-alone compiled ``law_fn``;
* ``loop_<class>_<digest>.py``: a copy of :mod:`armlab.sim.loop` whose ``CONTROL_LAW`` line
  imports that ``law``, so that numba inlines the law into the loop and vectorises both.

Beside them sits one *generic* loop, ``loop_generic_<digest>.py``, compiled once for all
laws: it calls the law through a first-class function argument (``law_fn``) instead of
inlining it.  A new law then costs only its own compilation (well under a second) instead
of the whole inlined loop (15-20 s); the generic loop runs the same arithmetic in the same
order, so its results equal the inlined loop's.  Which loop runs is :func:`kernel`'s choice
(``ARMLAB_INLINE``: ``auto``, ``always``, ``never``).

The digest of a law covers the rewritten source and, recursively, the source of every
numba function it calls and the value of every number it reads from its module; the digest
of a loop covers the loop's own sources.  A changed helper in another file therefore gives
a new file name (numba's own cache checks only the file of the cached function), and a
change in one law's file never recompiles another law.
"""

from __future__ import annotations

import hashlib
import importlib.util
import inspect
import os
import sys
import tempfile
import types as pytypes
from collections.abc import Callable
from pathlib import Path
from typing import Any

from armlab.sim import loop as _loop

_MARK = "control_law = _open_loop  # CONTROL_LAW"
_GENERIC_MARK = "GENERIC = False  # GENERIC"
_EXT_MARK = "UNMODELLED = False  # UNMODELLED"
_EXT_LINE = "UNMODELLED = True  # generated: extended loop (unmodelled dynamics)"
_laws: dict[Any, pytypes.ModuleType] = {}
_loops: dict[Any, pytypes.ModuleType] = {}
_generic: dict[bool, pytypes.ModuleType] = {}
#: Arms up to which ``ARMLAB_INLINE=auto`` runs the generic loop when the inlined loop of
#: the law is not compiled yet in this process or on disk.
GENERIC_MAX_ARMS = 64


def cache_dir() -> Path:
    """Folder for generated modules (``$ARMLAB_CACHE_DIR/kernels`` or
    ``~/.cache/armlab/kernels``)."""
    from armlab.numerics.cache import cache_root

    return cache_root() / "kernels"


# ---- digests ------------------------------------------------------------------------
def _digest_value(name: str, value: Any, seen: set[int], h: Any) -> None:
    """Add what compiled code depends on in ``value`` (a global of a law) to ``h``."""
    from numba.core.registry import CPUDispatcher

    h.update(name.encode())
    if isinstance(value, pytypes.ModuleType):
        h.update(b"module:" + value.__name__.encode())
    elif isinstance(value, CPUDispatcher):
        _digest_function(value.py_func, seen, h)
    elif isinstance(value, bool | int | float | complex | str | bytes | type(None)):
        h.update(repr(value).encode())
    elif isinstance(value, tuple) and all(isinstance(v, int | float | bool) for v in value):
        h.update(repr(value).encode())
    else:
        h.update(b"object:" + type(value).__qualname__.encode())


def _digest_function(fn: Callable, seen: set[int], h: Any) -> None:
    """Source of ``fn`` and, recursively, of the numba functions and numbers it uses."""
    if id(fn) in seen:
        return
    seen.add(id(fn))
    try:
        h.update(inspect.getsource(fn).encode())
    except (OSError, TypeError):
        h.update(repr(fn).encode())
    g = getattr(fn, "__globals__", {})
    for name in sorted(fn.__code__.co_names):
        if name in g:
            _digest_value(name, g[name], seen, h)


_loop_digest: str | None = None


def _loop_sources_digest() -> str:
    """Hash of the loop's own sources (computed once per process)."""
    global _loop_digest
    if _loop_digest is None:
        from armlab.numerics.cache import digest_files

        root = Path(__file__).resolve().parents[1]
        files = [root / "sim" / "loop.py", root / "sim" / "rk4.py", root / "sim" / "workspace.py",
                 root / "sim" / "plant_step.py", root / "model" / "dynamics.py",
                 root / "model" / "unmodelled.py", root / "model" / "sensing.py",
                 root / "disturbance" / "layout.py",
                 *sorted(root.joinpath("numerics").glob("*.py"))]  # fmt: skip
        _loop_digest = digest_files(files, root)
    return _loop_digest


# ---- writing and loading generated modules --------------------------------------------
def _write(path: Path, src: str) -> None:
    if path.exists() and path.read_text() == src:
        return
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(src)
        os.replace(tmp, path)  # atomic: concurrent workers never see half a file
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _load(path: Path, name: str, preset: dict[str, Any] | None = None) -> pytypes.ModuleType:
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    if preset:
        module.__dict__.update(preset)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    return module


_LAW_TEMPLATE = '''"""Law of {qualname}{static}, rewritten by armlab.sim.lawgen from
{filename}:{line}.  Generated; edit the original law instead.  The names it reads
from its own module are set on this module before it runs."""
import math

from numba import njit

from armlab.numerics import inline_jit
from armlab.sim.law_helpers import (nominal_friction, nominal_gravity, nominal_mass_times,
                                    nominal_regressor, nominal_solve, nominal_torque)
from armlab.sim.loop import LAW_SIGNATURE

{body}

law = inline_jit(law)


@njit(LAW_SIGNATURE, cache=True, error_model="numpy", fastmath={{"contract"}})
def law_fn(W, i, t, Tc):
    law(W, i, t, Tc)
'''


def law_module(compiled: Any) -> pytypes.ModuleType:
    """The generated module of a :class:`~armlab.control.base.CompiledLaw`: ``law`` (to
    inline) and ``law_fn`` (compiled alone, for the generic loop)."""
    if compiled in _laws:
        return _laws[compiled]
    from armlab.sim import lawgen

    cls = compiled.cls
    static = dict(compiled.static)
    fn = cls.law
    gen = lawgen.generate(fn, cls.params, cls.states, cls.layout, static=static)
    h = hashlib.sha1(gen.source.encode())
    h.update(repr(sorted(static.items())).encode())
    seen: set[int] = set()
    for name, value in sorted(gen.globals.items()):
        _digest_value(name, value, seen, h)
    import armlab.sim.law_helpers as helpers

    for name in sorted(vars(helpers)):  # every helper the template imports, and theirs
        if name.startswith("nominal_"):
            _digest_function(getattr(helpers, name).py_func, seen, h)
    h.update(_loop_sources_digest().encode())
    digest = h.hexdigest()[:16]
    stem = f"law_{cls.__name__}_{digest}"
    folder = cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{stem}.py"
    static_txt = " (" + ", ".join(f"{k}={v!r}" for k, v in static.items()) + ")" if static else ""
    src = _LAW_TEMPLATE.format(
        qualname=f"{cls.__module__}.{cls.__qualname__}", static=static_txt,
        filename=gen.filename, line=fn.__code__.co_firstlineno, body=gen.source,
    )  # fmt: skip
    _write(path, src)
    if f"armlab_kernels.{stem}" not in sys.modules and not _cached(stem, "law_fn"):
        _announce(f"the law of `{cls.name}`")
    try:
        module = _load(path, f"armlab_kernels.{stem}", gen.globals)
    except Exception as exc:  # numba's typing errors: one line naming the law's line
        from numba.core.errors import NumbaError

        if not isinstance(exc, NumbaError):
            raise
        raise lawgen.LawError(_numba_message(str(exc), gen.filename, path)) from None
    module.__armlab_info__ = gen.info  # type: ignore[attr-defined]
    _laws[compiled] = module
    return module


def _numba_message(msg: str, law_file: str, generated: Path) -> str:
    """numba's message about a generated law as one line: the law's file and line and
    the reason (``Unknown attribute 'x' of type float64``, ...)."""
    import re

    from armlab.sim import lawgen

    parts = [m.strip() for m in msg.splitlines() if m.strip()]
    reason = next((m for m in parts[1:] if not m.startswith(("File ", "During:"))), parts[0])
    found = re.search(re.escape(generated.name) + r'", line (\d+)', msg)
    line = lawgen.law_line(str(generated), int(found.group(1))) if found else None
    where = f"{law_file}:{line}" if line else law_file
    return f"{where}: numba cannot compile the law: {reason}"


def _template(extended: bool) -> str:
    """The loop's source, with the UNMODELLED marker set for the extended variant."""
    template = inspect.getsource(_loop)
    if _MARK not in template or _EXT_MARK not in template:  # pragma: no cover
        raise RuntimeError("armlab.sim.loop lost its CONTROL_LAW or UNMODELLED marker line")
    return template.replace(_EXT_MARK, _EXT_LINE) if extended else template


def _loop_stem(law_mod: pytypes.ModuleType, extended: bool) -> str:
    return ("loopx_" if extended else "loop_") + law_mod.__name__.split(".")[-1][4:]


def _loop_for(law_mod: pytypes.ModuleType, extended: bool = False) -> pytypes.ModuleType:
    """The loop module with ``law_mod.law`` inlined (``extended``: the variant with the
    unmodelled dynamics of :mod:`armlab.model.unmodelled`, its own file and cache)."""
    key = (law_mod.__name__, extended)
    if key in _loops:
        return _loops[key]
    template = _template(extended)
    src = template.replace(_MARK, f"from {law_mod.__name__} import law as control_law")
    stem = _loop_stem(law_mod, extended)
    path = cache_dir() / f"{stem}.py"
    _write(path, src)
    module = _load(path, f"armlab_kernels.{stem}")
    _loops[key] = module
    return module


def _generic_loop(extended: bool = False) -> pytypes.ModuleType:
    """The loop compiled once for every law (the law as a first-class function);
    ``extended``: its variant with the unmodelled dynamics."""
    if extended not in _generic:
        template = _template(extended)
        if _GENERIC_MARK not in template:  # pragma: no cover
            raise RuntimeError("armlab.sim.loop lost its GENERIC marker line")
        src = template.replace(_GENERIC_MARK, "GENERIC = True  # generated: generic loop")
        kind = "generic_ext" if extended else "generic"
        stem = f"loop_{kind}_{_loop_sources_digest()[:16]}"
        folder = cache_dir()
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / f"{stem}.py"
        _write(path, src)
        _generic[extended] = _load(path, f"armlab_kernels.{stem}")
    return _generic[extended]


def _is_cached(dispatcher: Any) -> bool:
    """Whether numba has machine code of ``dispatcher`` in memory or in its disk cache."""
    if dispatcher.signatures:
        return True
    cache = getattr(dispatcher, "_cache", None)
    path = getattr(cache, "_cache_path", None)
    if not path:
        return False
    qual = dispatcher.py_func.__qualname__
    return any(p.name.startswith(qual) and p.suffix == ".nbi" for p in Path(path).glob("*.nbi"))


#: Called with a one-line message before armlab compiles something that is not cached
#: (the CLI prints it; a library user may set it).  Each message is given once per process.
on_compile: Callable[[str], None] | None = None
_announced: set[str] = set()


def _announce(what: str) -> None:
    if on_compile is not None and what not in _announced:
        _announced.add(what)
        on_compile(f"compiling {what} (first use; cached for next time)")


def _cached(stem: str, func: str) -> bool:
    """Whether numba's disk cache holds ``func`` of the generated module ``stem``."""
    index = cache_dir() / "__pycache__"
    return index.is_dir() and any(index.glob(f"{stem}.{func}-*.nbi"))


def kernel(compiled: Any, n_arms: int, extended: bool = False) -> Callable[..., None]:
    """A callable ``run(*loop_args)`` running :func:`armlab.sim.loop.run_batch` for
    ``n_arms`` arms with the law of ``compiled`` (``extended``: the loop's variant with
    the unmodelled dynamics, ``UNMODELLED`` in :mod:`armlab.sim.loop`).

    With ``ARMLAB_INLINE=auto`` (the default) the inlined loop runs when it is compiled
    already (in memory or on disk) or the batch is larger than :data:`GENERIC_MAX_ARMS`;
    otherwise the generic loop runs, so that a newly written law gives its first result
    within a second or two.  ``always`` / ``never`` force one of them.
    """
    law_mod = law_module(compiled)
    mode = os.environ.get("ARMLAB_INLINE", "auto")
    if mode not in ("auto", "always", "never"):
        from armlab.errors import ParameterError

        raise ParameterError(f"`ARMLAB_INLINE` must be auto, always or never, got {mode!r}")
    inline = mode == "always" or (
        mode == "auto" and (n_arms > GENERIC_MAX_ARMS or _inlined_ready(law_mod, extended))
    )
    name = compiled.cls.name
    what = " (with unmodelled dynamics)" if extended else ""
    if inline:
        loop = _loop_for(law_mod, extended)

        def run_inline(*args: Any) -> None:
            if not loop.run_batch.signatures and not _cached(loop.__name__.split(".")[-1],
                                                             "run_batch"):  # fmt: skip
                _announce(f"the batch loop of `{name}`{what}")
            loop.run_batch(*args, 0)

        return run_inline
    generic = _generic_loop(extended)

    def run_generic(*args: Any) -> None:
        _compile_generic(generic, args)
        generic.run_batch(*args, law_mod.law_fn)

    return run_generic


def _inlined_ready(law_mod: pytypes.ModuleType, extended: bool = False) -> bool:
    """Whether the inlined loop of this law is compiled (in this process or on disk)."""
    key = (law_mod.__name__, extended)
    return key in _loops or _cached(_loop_stem(law_mod, extended), "run_batch")


def _compile_generic(generic: pytypes.ModuleType, args: tuple) -> None:
    """Compile (or load from the disk cache) the generic loop for these argument types,
    with the law argument typed as a first-class function."""
    import numba
    from numba import types

    sig = (*(numba.typeof(a) for a in args), types.FunctionType(_loop.LAW_SIGNATURE))
    dispatcher = generic.run_batch
    if sig not in [tuple(s) for s in dispatcher.signatures]:
        if not _cached(generic.__name__.split(".")[-1], "run_batch"):
            ext = " (with unmodelled dynamics)" if "generic_ext" in generic.__name__ else ""
            _announce(f"the loop shared by all laws{ext}")
        dispatcher.disable_compile(False)
        dispatcher.compile(sig)
    # no further specialisations: a law passed in must convert to the function type,
    # not compile the loop again for its own dispatcher type
    dispatcher.disable_compile(True)
