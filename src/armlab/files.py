"""Writing output files so that nothing is ever half-written."""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any


class Terminated(BaseException):
    """Raised in the main thread by SIGTERM while :func:`atomic_write` writes (so that its
    clean-up runs); the command then ends as if interrupted."""


def _raise_terminated(signum: int, frame: Any) -> None:
    raise Terminated(f"terminated by signal {signum}")


@contextlib.contextmanager
def _terminate_as_exception() -> Iterator[None]:
    """While inside, SIGTERM raises :class:`Terminated` (SIGINT already raises
    ``KeyboardInterrupt``); outside the main thread nothing changes."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    try:
        previous = signal.signal(signal.SIGTERM, _raise_terminated)
    except (ValueError, OSError):  # pragma: no cover - no signals here
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # pragma: no cover - another user's process
        return True
    return True


def _remove_stale(path: Path) -> None:
    """Remove temporary files of ``path`` left by processes that no longer exist (a
    ``kill -9`` cannot be caught)."""
    prefix, suffix = f".{path.stem}.", f".tmp{path.suffix}"
    try:
        entries = list(path.parent.iterdir())
    except OSError:
        return
    for p in entries:
        name = p.name
        if name.startswith(prefix) and name.endswith(suffix):
            pid = name[len(prefix) : len(name) - len(suffix)]
            if pid.isdigit() and int(pid) != os.getpid() and not _pid_alive(int(pid)):
                with contextlib.suppress(OSError):
                    p.unlink()


def atomic_write(path: str | Path, write: Callable[[Path], Any], *, fsync: bool = False) -> Path:
    """Call ``write(tmp)`` for a temporary file beside ``path``, then rename it to ``path``.

    The rename is atomic on POSIX file systems: readers see the old file or the whole new
    one.  With ``fsync`` the data is flushed to disk before the rename (for files that a
    resumed run trusts, such as sweep chunks).  The temporary file is removed on error and
    on interruption: SIGINT (``KeyboardInterrupt``) and SIGTERM (raised as
    :class:`Terminated` while writing, in the main thread).  A process killed outright
    (SIGKILL) cannot clean up; its temporary file is removed by the next write of ``path``.
    """
    path = Path(path)
    _remove_stale(path)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp{path.suffix}")
    try:
        with _terminate_as_exception():
            write(tmp)
            if fsync:
                with open(tmp, "rb") as fh:
                    os.fsync(fh.fileno())
            os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def atomic_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically (:func:`atomic_write`)."""
    return atomic_write(path, lambda p: p.write_text(text, encoding="utf-8"))
