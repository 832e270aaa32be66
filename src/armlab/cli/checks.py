"""Checks that every command makes before its first side effect.

A command first checks its inputs (names, files, numbers) and its output path, and only then
simulates, creates a folder or writes a file: a mistake costs no run time and leaves nothing
behind.  Every failure is an :class:`~armlab.errors.ArmlabError` whose one-line message names
the option or the name, the value and what is allowed; a misspelt name gets a "did you mean"
from :func:`difflib.get_close_matches`.
"""

from __future__ import annotations

import difflib
import os
from collections.abc import Sequence
from pathlib import Path

from armlab.errors import ArmlabError

__all__ = [
    "check_controllers",
    "check_out_dir",
    "check_out_file",
    "check_scenario_name",
    "did_you_mean",
]


def did_you_mean(name: str, choices: Sequence[str]) -> str:
    """``"did you mean `x`?"`` for the closest of ``choices``, or ``""`` if none is close."""
    close = difflib.get_close_matches(name, list(choices), n=3, cutoff=0.6)
    if not close:
        return ""
    return "did you mean " + " or ".join(f"`{c}`" for c in close) + "?"


def _unknown(what: str, name: str, choices: Sequence[str], listed: str) -> ArmlabError:
    hint = did_you_mean(name, choices)
    head = f"{what}; {hint}" if hint else f"{what};"
    return ArmlabError(f"{head} {listed}: {', '.join(choices)}")


def _existing_ancestor(path: Path) -> Path:
    p = path.absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def check_out_dir(out: Path, option: str = "--out") -> Path:
    """Check that the output folder ``out`` exists or can be created; creates nothing.

    Raises
    ------
    ArmlabError
        ``out`` is an existing file, lies below a file, or cannot be written.
    """
    out = Path(out)
    if out.exists():
        if not out.is_dir():
            raise ArmlabError(f"{option} {out}: exists and is not a folder")
        if not os.access(out, os.W_OK | os.X_OK):
            raise ArmlabError(f"{option} {out}: the folder is not writable")
        return out
    base = _existing_ancestor(out)
    if not base.is_dir():
        raise ArmlabError(f"{option} {out}: {base} is a file, not a folder")
    if not os.access(base, os.W_OK | os.X_OK):
        raise ArmlabError(f"{option} {out}: cannot create it, {base} is not writable")
    return out


def check_out_file(out: Path, suffix: str, option: str = "--out") -> Path:
    """Check that the file ``out`` (ending in ``suffix``) can be written; creates nothing.

    An existing file is replaced when the command succeeds; an existing folder is an error.
    """
    out = Path(out)
    if out.suffix.lower() != suffix:
        raise ArmlabError(f"{option} {out}: the file name must end in {suffix}")
    if out.is_dir():
        raise ArmlabError(f"{option} {out}: is a folder; expected a {suffix} file name")
    if out.exists() and not os.access(out, os.W_OK):
        raise ArmlabError(f"{option} {out}: the file is not writable")
    base = _existing_ancestor(out.parent)
    if not base.is_dir():
        raise ArmlabError(f"{option} {out}: {base} is a file, not a folder")
    if not os.access(base, os.W_OK | os.X_OK):
        raise ArmlabError(f"{option} {out}: cannot write there, {base} is not writable")
    return out


def check_scenario_name(name: str, builtins: Sequence[str]) -> None:
    """A scenario argument must be a built-in name or an existing file.

    Raises
    ------
    ArmlabError
        Neither; with the closest built-in names when the argument looks like a name.
    """
    if name in builtins:
        return
    path = Path(name)
    if path.is_file():
        return
    if path.suffix or len(path.parts) > 1:
        raise ArmlabError(f"{path}: no such scenario file")
    raise _unknown(
        f"unknown scenario `{name}`: not a built-in name nor a file", name, builtins, "built-ins"
    )


def check_controllers(names: Sequence[str], known: Sequence[str]) -> None:
    """Every name must be a registered controller; the first unknown one is reported."""
    for n in names:
        if n not in known:
            raise _unknown(f"unknown controller `{n}`", n, known, "available")
