"""The ``vbi`` console script: :func:`explorer.cli.main`, but a study's worker processes start first.

``vbi study`` with local workers (not ``--workers 1``, ``--scheduler`` or ``--help``) gets them ready
before this process imports the command line (:func:`engine.study_exec.start_workers`): their fork
server imports the engine and loads the compiled kernel (about 1 s) while this process imports the
command line and reads the study, and the workers forked from it take the first work units as soon
as they are handed out. Workers that the study does not use (it was resumed from its store, or it
is small enough to run in this process) are ended, with their server, when the command ends. Every
other command runs as it would without this.

The script ends its process with :func:`explorer.fast_exit.exit_now` once the command has returned:
its exit handlers run and its output is flushed, but the interpreter's own teardown — freeing every
module and the compiled kernel's code, about 0.4–0.7 s that nobody waits for in a short command —
is skipped.
"""

from __future__ import annotations

import os
import sys
from typing import NoReturn

from explorer.fast_exit import exit_now

for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):   # as explorer.cli does
    os.environ.setdefault(_variable, "1")

EARLY_WORKERS_COMMANDS = ("study",)


def early_workers(argv: list[str]) -> str | None:
    """The ``--workers`` value (``"auto"`` when not given) of a command whose workers start early, None for
    any other command line (another command, ``--help``, ``--scheduler``, one worker or a value that the
    command line will reject)."""
    if not argv or argv[0] not in EARLY_WORKERS_COMMANDS:
        return None
    workers = "auto"
    for k, arg in enumerate(argv[1:], start=1):
        if arg in ("-h", "--help") or arg == "--scheduler" or arg.startswith("--scheduler="):
            return None
        if arg == "--workers":
            workers = argv[k + 1] if k + 1 < len(argv) else ""
        elif arg.startswith("--workers="):
            workers = arg.split("=", 1)[1]
    if workers.strip().lower() == "auto":
        return "auto"
    return workers if workers.isdigit() and int(workers) > 1 else None


def main() -> int:
    argv = sys.argv[1:]
    workers = early_workers(argv)
    started = 0
    if workers is not None:
        from engine.host import avoid_huge_pages
        from engine.study_exec import start_workers

        avoid_huge_pages()                   # before the workers start: they inherit it
        started = start_workers(workers)
    try:
        from explorer.cli import main as cli_main

        return cli_main(argv)
    finally:
        if started:
            from engine.study_exec import stop_workers

            stop_workers()


def console() -> NoReturn:
    """The ``vbi`` console script: :func:`main`, then :func:`~explorer.fast_exit.exit_now` with its status
    (an argument error's status too; an unexpected exception ends the process as Python does)."""
    try:
        status = main()
    except SystemExit as exc:            # argparse: a bad argument or --help
        if exc.code is not None and not isinstance(exc.code, int):
            raise
        status = exc.code or 0
    exit_now(status)


if __name__ == "__main__":
    console()
