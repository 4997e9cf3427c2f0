"""Writing files so that a reader never sees half of one: write to a temporary name in the same
folder, then rename (atomic on one file system). Every file the project writes goes through here:
resume-store units, histories, reports, figures and rerun recordings."""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import Callable, Iterator


def plain_mode(path: str | os.PathLike, default: int) -> int:
    """The permission bits a plain ``open(path, "w")`` (``default`` 0o666) or ``os.mkdir(path)`` (0o777) would
    leave: an existing ``path``'s own, else ``default`` less the process's umask — not the private 0600/0700
    of the temporary names that :func:`atomic_file` and the figures' folder are first written under."""
    with contextlib.suppress(OSError):
        return os.stat(path).st_mode & 0o7777
    return default & ~_umask()


def _umask() -> int:
    """The process's umask, read without changing it (Linux's ``/proc/self/status``; elsewhere set and
    restored at once)."""
    with contextlib.suppress(OSError, ValueError):
        with open("/proc/self/status", encoding="ascii") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    mask = os.umask(0o022)       # pragma: no cover - not Linux
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_file(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` for the caller to write; rename it to ``path`` when the
    block ends without an exception.

    On any exception (also ``KeyboardInterrupt``) the temporary file is removed and ``path`` is left
    as it was; an ``OSError`` about the temporary file is reported with ``path``'s name (the file the
    user asked for).
    """
    path = Path(path)
    fd, temp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        yield Path(temp)
        os.chmod(temp, plain_mode(path, 0o666))   # mkstemp's file is private (0600)
        os.replace(temp, path)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(temp)
        if isinstance(exc, OSError) and exc.filename != str(path):
            raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from None
        raise


def atomic_write(path: str | os.PathLike, write: Callable, binary: bool = True) -> Path:
    """Write ``path`` via ``write(handle)`` (a binary, or with ``binary=False`` a UTF-8 text, file
    handle) atomically (:func:`atomic_file`). Returns ``path``."""
    with atomic_file(path) as temp:
        with open(temp, "wb" if binary else "w", **({} if binary else {"encoding": "utf-8", "newline": ""})) as handle:
            write(handle)
    return Path(path)
