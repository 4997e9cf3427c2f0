"""Writing files so that a reader never sees half of one: write to a temporary name in the same
folder, then rename (atomic on one file system). Every file the project writes goes through here:
resume-store units, histories, reports, figures and rerun recordings."""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import Callable, Iterator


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
