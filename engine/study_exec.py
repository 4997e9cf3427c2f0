"""Running work units: in this process, in local worker processes, or on a Dask cluster.

Every unit is computed by the function it is given (:func:`engine.study.run_unit`, passed in so that
this module does not import the study) on the same inputs wherever it runs,
so the results do not depend on where or in which order units run. Local workers run
with single-threaded BLAS (``OPENBLAS_NUM_THREADS`` etc. set to 1, as the command line does for
itself) and are forked by a fork server that has imported the engine and loaded the compiled
kernel once (:mod:`engine.worker_preload`; spawned where there is no fork server); Dask's nanny
starts its workers with the same settings by default. Units are handed out most expensive first (low speeds), which
balances the workers; local workers each get the units of some of the (bridge, vehicle) pairs
(:func:`assign_units`), so that each builds only their models and roads, and take the cheapest
units of another's share when theirs runs out.

Ctrl-C (``KeyboardInterrupt``) stops cleanly: local workers ignore SIGINT and are
terminated by the parent, pending Dask tasks are cancelled, and every unit finished
before the interrupt is already saved in the store.
"""

from __future__ import annotations

import collections
import contextlib
import multiprocessing
import os
import re
import signal
import sys
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Callable

import numpy as np

from .errors import InputError
from .host import avoid_huge_pages
from .study_store import UnitStore

BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
AUTO_WORKERS = "auto"           # the cores this process may use (small jobs stay in this process)
POOL_MIN_COST = 2e7             # step × profile pairs below which "auto" does not start worker processes


def available_cores() -> int:
    """Cores this process may run on (its CPU affinity), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):      # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)
DEFAULT_SCHEDULER_TIMEOUT = 10.0  # s, to connect to a Dask scheduler
SCHEDULER_ADDRESS = re.compile(r"^(?:(?:tcp|tls|ws|wss|ucx)://)?(?:\[[0-9A-Fa-f:]+\]|[^\s/:\[\]]+):\d{1,5}$")


def check_workers(workers) -> int:
    """``workers`` as an integer >= 1 (``"auto"``: :func:`available_cores`) or :class:`InputError` naming ``workers``."""
    if isinstance(workers, str) and workers.strip().lower() == AUTO_WORKERS:
        return available_cores()
    if isinstance(workers, str):
        try:
            workers = int(workers)
        except ValueError:
            raise InputError(f"workers: must be an integer >= 1 or auto, got {workers!r}") from None
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise InputError(f"workers: must be an integer >= 1 or auto, got {workers!r}")
    return int(workers)


def connect(address: str, timeout: float = DEFAULT_SCHEDULER_TIMEOUT):
    """A ``distributed.Client`` connected to the scheduler at ``address``, or :class:`InputError`.

    ``timeout`` (s) bounds the wait for an unreachable scheduler.
    """
    if not isinstance(address, str) or not SCHEDULER_ADDRESS.match(address):
        raise InputError(f"scheduler: expected an address such as tcp://127.0.0.1:8786, got {address!r}")
    try:
        import logging

        from distributed import Client
    except ImportError:
        raise InputError("scheduler: needs dask.distributed (pip install 'vbi-explorer[distributed]')") from None
    quiet = [logging.getLogger(name) for name in ("distributed", "distributed.client", "distributed.comm")]
    levels = [logger.level for logger in quiet]
    for logger in quiet:
        logger.setLevel(logging.CRITICAL)
    try:
        return Client(address, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError(f"scheduler: cannot reach {address!r} within {timeout:g} s ({reason})") from None
    finally:
        for logger, level in zip(quiet, levels):
            logger.setLevel(level)


def execute(units, run: Callable, *, workers: int = 1, scheduler=None, store=None, resume: bool = False,
            progress: Callable | None = None, loaded: list | None = None,
            scheduler_timeout: float = DEFAULT_SCHEDULER_TIMEOUT) -> list[dict[str, np.ndarray]]:
    """Results of every unit (in the order of ``units``).

    Parameters
    ----------
    units : list of :class:`~engine.study.WorkUnit`.
    run : the function that computes one unit (:func:`engine.study.run_unit`): a module-level function,
        so that worker processes and Dask can unpickle it.
    workers : local processes (1 = this process), or ``"auto"``: the available cores, except for a job
        too small to repay starting processes (below :data:`POOL_MIN_COST` steps × profiles), which
        runs here. Ignored with ``scheduler``. The numbers do not depend on it.
    scheduler : a ``distributed.Client`` or a scheduler address (connected with ``scheduler_timeout`` s).
    store : folder or :class:`UnitStore`; every finished unit is saved there at once.
    resume : take units already in ``store`` (same settings) instead of computing them.
    progress : a callable ``(unit, units done, units total)`` called after every unit; if it has a
        ``start(units, done)`` method, that is called first (``done``: one flag per unit, True for the
        units taken from the store), and ``close()`` at the end if it has one. The command line's
        tqdm bar is :class:`explorer.progress.ProgressBar`; the engine prints nothing.
    loaded : if a list, the units taken from the store are appended to it.
    """
    automatic = isinstance(workers, str) and workers.strip().lower() == AUTO_WORKERS
    workers = check_workers(workers)
    if automatic and (scheduler is not None or sum(u.cost for u in units) < POOL_MIN_COST):
        workers = 1
    if scheduler is not None and workers > 1:
        raise InputError("workers: choose either --workers or --scheduler")
    if resume and store is None:
        raise InputError("resume: needs a store (the output folder) to resume from")
    store = UnitStore(store) if store is not None and not isinstance(store, UnitStore) else store
    client, own_client = None, False
    if scheduler is not None:
        if isinstance(scheduler, str):
            client, own_client = connect(scheduler, scheduler_timeout), True
        else:
            client = scheduler
    try:
        results: list = [None] * len(units)
        if resume:
            for i, unit in enumerate(units):
                results[i] = store.load(unit)
                if results[i] is not None and loaded is not None:
                    loaded.append(unit)
        done = [r is not None for r in results]
        if progress is not None and not callable(progress):
            raise InputError(f"progress: expected a callable (unit, done, total), got {progress!r}")
        if hasattr(progress, "start"):
            progress.start(units, done)
        todo = sorted((i for i, d in enumerate(done) if not d), key=lambda i: -units[i].cost)
        n_done = sum(done)

        def finished(i: int, row: dict) -> None:
            nonlocal n_done
            if store is not None:
                store.save(units[i], row)
            results[i] = row
            n_done += 1
            if progress is not None:
                progress(units[i], n_done, len(units))

        try:
            if client is not None:
                _run_dask(client, run, units, todo, finished)
            elif workers > 1 and len(todo) > 1:
                _run_local_pool(run, units, todo, min(workers, len(todo)), finished)
            else:
                for i in todo:
                    finished(i, run(units[i]))
        finally:
            if hasattr(progress, "close"):
                progress.close()
        return results
    finally:
        if own_client:
            with contextlib.suppress(Exception):
                client.close()


# ---------------------------------------------------------------------------
# local processes
# ---------------------------------------------------------------------------
def _worker_init() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C and terminates workers
    avoid_huge_pages()                            # a worker's roads and buffers grow by hundreds of MB


@contextlib.contextmanager
def _single_threaded_blas():
    saved = {name: os.environ.get(name) for name in BLAS_THREAD_VARIABLES}
    os.environ.update({name: "1" for name in BLAS_THREAD_VARIABLES})
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


UNITS_AHEAD = 2   # units sent to a worker at a time: the next is waiting in its queue when one ends


WORKER_PRELOAD = "engine.worker_preload"   # imported by the fork server before it forks a worker


def _context():
    """The workers' start method: ``forkserver`` on Linux, its server preloaded with
    :mod:`engine.worker_preload` (measured on 2 cores: a study's two workers ready 0.7 s sooner than
    two spawned workers that each import the engine and load the kernel); ``spawn`` elsewhere."""
    if sys.platform.startswith("linux") and "forkserver" in multiprocessing.get_all_start_methods():
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload([WORKER_PRELOAD])
        return context
    return multiprocessing.get_context("spawn")


def _new_pool(workers: int) -> list[ProcessPoolExecutor]:
    """``workers`` worker processes, each its own single-process pool, so that a unit can be sent
    to a chosen one (:func:`_run_local_pool`); they start as work is submitted (submit under
    :func:`_single_threaded_blas`)."""
    context = _context()
    return [ProcessPoolExecutor(max_workers=1, mp_context=context, initializer=_worker_init) for _ in range(workers)]


def _start_server() -> bool:
    """Start the fork server (if the workers are forked by one) without waiting for its preload;
    returns whether it did. Its environment, and so every worker's, has single-threaded BLAS."""
    if _context().get_start_method() != "forkserver":
        return False
    from multiprocessing import forkserver

    with _single_threaded_blas():
        forkserver.ensure_running()
    return True


def _stop_server() -> None:
    """End the fork server, also while it is still loading (a later job starts a new one). The
    standard library has no public call for this: its server's pid and ``_stop``, where present."""
    from multiprocessing import forkserver

    server = getattr(forkserver, "_forkserver", None)
    pid = getattr(server, "_forkserver_pid", None)
    if pid is None or not hasattr(server, "_stop"):
        return
    with contextlib.suppress(OSError):
        os.kill(pid, signal.SIGTERM)
    with contextlib.suppress(OSError):
        server._stop()


def _terminate(pools: list[ProcessPoolExecutor]) -> None:
    for pool in pools:
        for process in list((getattr(pool, "_processes", None) or {}).values()):
            with contextlib.suppress(Exception):
                process.terminate()
    for pool in pools:
        pool.shutdown(wait=True, cancel_futures=True)


_started: list = []   # [pools, workers] of start_workers, until execute takes them or stop_workers ends them


def start_workers(workers="auto") -> int:
    """Get ``workers`` local worker processes (``"auto"``: the available cores) ready ahead of a job: the
    engine is imported and the compiled kernel loaded while the caller is still preparing the job (the
    command line starts them before its own imports, :mod:`explorer.launch`). With a fork server this
    starts the server, which loads them once, and returns at once; the workers are forked from it when
    the job submits its first units. Otherwise the workers are spawned now and each loads them. The
    next :func:`execute` with as many local workers uses them; :func:`stop_workers` ends them
    otherwise. Returns the number prepared (0 for fewer than 2, or if some are already waiting)."""
    n = check_workers(workers)
    if n < 2 or _started:
        return 0
    pools = _new_pool(n)
    if not _start_server():
        from .warmup import warm_up

        with _single_threaded_blas():   # inherited by the spawned workers before they import numpy
            for pool in pools:          # every worker is spawned and loads the kernel now
                pool.submit(warm_up, "all")
    _started[:] = [pools, n]
    return n


def stop_workers() -> None:
    """End the workers of :func:`start_workers` that no job has taken, and their fork server (at once:
    they hold no results)."""
    if _started:
        pools = _started[0]
        _started.clear()
        _terminate(pools)
        _stop_server()


def _pool(workers: int) -> list[ProcessPoolExecutor]:
    """The workers started ahead if there are as many, else new ones (the others are ended)."""
    if _started and _started[1] == workers:
        pools = _started[0]
        _started.clear()
        return pools
    stop_workers()
    return _new_pool(workers)


def assign_units(units, todo: list[int], workers: int) -> list[list[int]]:
    """Each worker's share of the units ``todo`` (indices into ``units``), most expensive first.

    Units with the same ``affinity`` (a study's: its bridge and vehicle, whose model, roads and
    tables a worker builds once) go to one worker: the groups, largest total ``cost`` first, each to
    the worker with the least cost so far. A worker that runs out takes the cheapest units left to
    another (:func:`_run_local_pool`), so the shares need not balance exactly.
    """
    groups: dict = {}
    for i in todo:
        groups.setdefault(getattr(units[i], "affinity", None), []).append(i)
    shares: list[list[int]] = [[] for _ in range(workers)]
    load = [0.0] * workers
    for group in sorted(groups.values(), key=lambda g: -sum(units[i].cost for i in g)):
        k = load.index(min(load))
        shares[k].extend(group)
        load[k] += sum(units[i].cost for i in group)
    return [sorted(share, key=lambda i: -units[i].cost) for share in shares]


def _run_local_pool(run: Callable, units, todo: list[int], workers: int, finished: Callable) -> None:
    pools = _pool(workers)
    shares = [collections.deque(share) for share in assign_units(units, todo, len(pools))]
    running: dict = {}                       # future → (worker, unit index)

    def send(k: int) -> None:
        """The next unit of worker ``k``'s share, or else the cheapest left in the largest other share."""
        share = shares[k]
        if share:
            i = share.popleft()
        else:
            largest = max(shares, key=lambda other: sum(units[j].cost for j in other))
            if not largest:
                return
            i = largest.pop()
        with _single_threaded_blas():        # inherited by a worker spawned now, before it imports numpy
            running[pools[k].submit(run, units[i])] = (k, i)

    try:
        for k in range(len(pools)):
            for _ in range(UNITS_AHEAD):
                send(k)
        while running:
            complete, _ = wait(running, return_when=FIRST_COMPLETED)
            for future in sorted(complete, key=lambda f: running[f][1]):
                k, i = running.pop(future)
                row = future.result()
                send(k)                      # before the result is saved: the worker does not wait for it
                finished(i, row)
    except BaseException:
        for future in running:
            future.cancel()
        _terminate(pools)
        raise
    _terminate(pools)   # every result is in: a worker's own exit (its interpreter's teardown) took 0.4-0.8 s


# ---------------------------------------------------------------------------
# Dask
# ---------------------------------------------------------------------------
def _run_dask(client, run: Callable, units, todo: list[int], finished: Callable) -> None:
    from distributed import as_completed

    futures = [client.submit(run, units[i], key=f"vbi-unit-{units[i].digest}-{i}", pure=False,
                             priority=len(todo) - rank) for rank, i in enumerate(todo)]
    index = {future.key: i for future, i in zip(futures, todo)}
    try:
        for future, row in as_completed(futures, with_results=True, loop=client.loop):
            finished(index[future.key], row)
    except BaseException:
        with contextlib.suppress(Exception):
            client.cancel(futures)
        raise
