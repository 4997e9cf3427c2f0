"""Ending a command's process at once: :func:`exit_now`.

A short command's interpreter teardown — freeing every module and numba's compiled code — took
0.4–0.7 s after its work was done; ``vbi`` (:func:`explorer.launch.console`) and ``python -m
explorer.cli`` skip it. Standard library only: :mod:`explorer.launch` imports it before anything else.
"""

from __future__ import annotations

import atexit
import os
import sys
from typing import NoReturn


def exit_now(status: int) -> NoReturn:
    """End the process with exit ``status`` at once: run the exit handlers (:mod:`atexit`: worker pools,
    logging, a Dask client …), flush standard output and error, then :func:`os._exit`, without the
    interpreter's teardown. Every file a command writes is closed (and renamed into place) before it
    returns, so nothing is lost."""
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):    # a closed pipe or stream: nothing more can be written there
            pass
    os._exit(status)
