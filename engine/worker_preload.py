"""What the local workers' fork server imports before it forks any worker (:mod:`engine.study_exec`).

Importing this module imports the engine's modules that a work unit runs and loads every
specialisation of the compiled kernel (:func:`engine.warmup.warm_up`), once, in that server; every
worker forked from it starts with them, instead of each importing and loading them itself (about
1 s of CPU each, while the command line's own process imports too). On a fresh install the kernel
is compiled and cached here, once.

A failure is left to the workers: one that finds no kernel loaded builds it on its first unit and
reports any error there, as a worker would without this module.
"""

from __future__ import annotations

import contextlib

from . import study  # noqa: F401  (the work units' code)
from .bridge import stop_solver_thread
from .warmup import warm_up

with contextlib.suppress(Exception):
    warm_up("all")
stop_solver_thread()      # the warm-up's crossing started it: the server forks with no other thread
