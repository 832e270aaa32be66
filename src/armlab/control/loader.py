"""Controllers from a user's own Python file (``controller.file``, ``--controller-file``).

A controller file is an ordinary Python file, anywhere, that defines one or more
:class:`~armlab.control.Controller` subclasses (see ``docs/controllers.md``).  Loading it
runs the file once per content (a file edited since is loaded afresh) and registers every
controller class it defines under its ``name``, so that scenario files, sweeps and the CLI
find it exactly as they find a built-in.  A scenario keeps the file's absolute path
(``controller.file``), so Dask workers and replays of a run load the file too.
"""

from __future__ import annotations

import hashlib
import importlib.util
import sys
import traceback
from pathlib import Path

from armlab.control.base import Controller, register
from armlab.errors import ParameterError

_loaded: dict[tuple[str, str], list[type[Controller]]] = {}


def load_controller_file(path: str | Path) -> list[type[Controller]]:
    """Run the file at ``path`` and register the controllers it defines.

    Parameters
    ----------
    path : str or Path
        A Python file defining one or more ``Controller`` subclasses with a ``name``.

    Returns
    -------
    list of type
        The controller classes of the file, in definition order.

    Raises
    ------
    ParameterError
        The file is missing, does not run (the message names its line), defines no
        controller, or defines one whose name a controller of another file has.
    """
    p = Path(path).expanduser()
    if not p.is_file():
        raise ParameterError(f"controller file `{path}` does not exist")
    p = p.resolve()
    try:
        source = p.read_bytes()
    except OSError as exc:
        raise ParameterError(f"controller file `{p}`: cannot read it ({exc})") from None
    digest = hashlib.sha1(source).hexdigest()[:12]
    key = (str(p), digest)
    if key in _loaded:
        return _loaded[key]
    stem = "".join(ch if ch.isalnum() else "_" for ch in p.stem)
    mod_name = f"armlab_user.{stem}_{digest}"
    spec = importlib.util.spec_from_file_location(mod_name, p)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[mod_name] = module
    try:
        spec.loader.exec_module(module)
    except ParameterError as exc:
        del sys.modules[mod_name]
        raise ParameterError(f"controller file `{p}`: {exc}") from None
    except Exception as exc:  # the user's code: report where it failed, in one line
        del sys.modules[mod_name]
        frames = [f for f in traceback.extract_tb(exc.__traceback__) if f.filename == str(p)]
        where = f" at line {frames[-1].lineno}" if frames else ""
        if isinstance(exc, SyntaxError):
            where = f" at line {exc.lineno}"
        raise ParameterError(
            f"controller file `{p}` does not run{where}: {type(exc).__name__}: {exc}"
        ) from None
    classes = [
        v for v in vars(module).values()
        if isinstance(v, type) and issubclass(v, Controller) and v.__module__ == mod_name
        and v.name
    ]  # fmt: skip
    if not classes:
        raise ParameterError(
            f"controller file `{p}` defines no controller (a subclass of "
            f"armlab.control.Controller with a `name`)"
        )
    for cls in classes:
        register(cls)  # a name registered from another file is an error
    _loaded[key] = classes
    return classes
