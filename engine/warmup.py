"""Loading — or, the first time after installing, compiling — the numba kernel ahead of use.

numba compiles :mod:`engine.kernel` on first call and caches the machine code beside the sources
(or in numba's user cache folder when that is read-only); later processes load it in a fraction
of a second. :func:`warm_up` runs tiny crossings that reach every compiled function (each has a single
specialisation) so that no user-facing call pays for compilation — or, with ``scope="run"`` (``vbi run``),
only those a single crossing with full histories and the run's contact model reaches: the first run after
installing then does not also compile the sweeps' and studies' batch march, envelope and entry-map passes,
nor, for bilateral tyres, the march that iterates lift-offs (their first use does, once). A failure to
compile becomes :class:`KernelError`, one line.

When nothing is cached yet and the process may use two or more cores, the compile is shared out: two
helper processes build and cache, at the same time, the step (:func:`engine.kernel.coupled_step` and what
it calls: the longest chain of the compile) and every other function except the marches around the step;
then, for ``scope="all"``, two more the one-profile and the batch march; then this process loads them all
(``"run"`` has one march: this process compiles it). The helpers only compile: each runs the
warm-up's crossings with the marches replaced — by one step, or by the step's geometry alone — so they
reach the same functions with the same argument types; what they build is numba's own cache, which this
process then reads as it would read a later process's. If a helper fails, this process compiles what it
did not.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from contextlib import contextmanager
from pathlib import Path


class KernelError(RuntimeError):
    """The compiled kernel could not be built or loaded (the message is one line)."""


SCOPES = ("all", "run")


def warm_up(scope: str = "all", contact: str = "bilateral") -> float:
    """Compile or load every kernel specialisation (``scope="all"``), or those of a single crossing with full
    histories and ``contact`` tyres (``"run"``: its march, the histories' residual steps and extremes, the static
    passes); returns the seconds it took."""
    if scope not in SCOPES:
        raise ValueError(f"warm_up: scope must be one of {SCOPES}, got {scope!r}")
    if contact not in ("bilateral", "unilateral"):
        raise ValueError(f"warm_up: contact must be 'bilateral' or 'unilateral', got {contact!r}")
    start = time.perf_counter()
    try:
        from numba.core.errors import NumbaError
    except ImportError as exc:        # pragma: no cover - numba is a dependency
        raise KernelError(f"kernel: numba is not installed ({exc})") from None
    try:
        if _parallel_compile_helps(scope, contact):
            try:
                _compile_in_helpers(scope, contact)
            except OSError:                     # no helper could start: this process compiles everything
                pass
        _reach_every_function(scope, contact)
    except NumbaError as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise KernelError(f"kernel: the compiled time-stepping kernel could not be built ({first})") from None
    return time.perf_counter() - start


def _reach_every_function(scope: str, contact: str) -> None:
    """The warm-up's tiny crossings: they reach every kernel function of ``scope`` (compiling or loading each)."""
    from .bridge import Bridge, start_bridge_model
    from .factors import static_envelope
    from .integrators import wilson
    from .road import iso8608_profiles
    from .simulation import Envelope, moment_envelope, path_extent, simulate
    from .vehicle import sprung_mass

    # started as a crossing starts it: the background thread of the modes is running afterwards
    model = start_bridge_model(Bridge(spans=(2.0, 2.0), element_length=1.0, name="warm-up")).result()
    integrator, vehicle = wilson(0.005), sprung_mass(1000.0, 1.0e6, 1.0e3)
    road = iso8608_profiles("B", *path_extent(model.length, vehicle, 10.0, 0.5, integrator.dt),
                            n_profiles=2, seed=1)
    # every kernel function has one specialisation (tests/test_warmup.py checks that these
    # calls reach them all): histories of one profile (its own march with bilateral tyres), of a
    # batch with unilateral tyres, and the study's envelope with a static correction (whose residual
    # step keeps the extremes) and without one
    one = road.select(0)
    runs = [simulate(model, vehicle, 10.0, one, 0.5, integrator, 2, contact)]
    if scope == "all":
        runs.append(simulate(model, vehicle, 10.0, road, 0.5, integrator, 2, "unilateral"))
        runs.append(simulate(model, vehicle, 10.0, one, 0.5, integrator, 2, "bilateral"))
    for run in runs:
        Envelope.from_run(run)
        run.static_moments                           # the static histories are formed when first read
    static_envelope(model, vehicle)
    if scope == "all":
        for modes in (2, "all"):
            moment_envelope(model, vehicle, 10.0, road, 0.5, integrator, modes)


# what the helper processes compile, phase by phase (the parts of a phase at the same time): first the step and
# everything but the marches around it, then — when the scope has both — the two marches
HELPER_PHASES = {"run": (("step", "all but the marches"),),
                 "all": (("step", "all but the marches"), ("one-profile march", "batch march"))}
HELPER_PARTS = ("step", "all but the marches", "one-profile march", "batch march")


def _parallel_compile_helps(scope: str, contact: str) -> bool:
    """Whether to share the compile with helper processes: two or more usable cores and a march that ``scope`` and
    ``contact`` reach not cached for these sources (numba's cache index read as numba reads it; on any doubt, no
    helpers)."""
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):           # pragma: no cover - not Linux
        cores = os.cpu_count() or 1
    if cores < 2:
        return False
    try:
        from . import kernel
        if scope == "run":
            marches = (kernel.advance_one,) if contact == "bilateral" else (kernel.advance,)
        else:
            marches = (kernel.advance_one, kernel.advance)
        return any(not march._cache._cache_file._load_index() for march in marches)
    except Exception:                           # pragma: no cover - another numba's internals, or no JIT
        return False


def _compile_in_helpers(scope: str, contact: str) -> None:
    """Compile the kernel into numba's cache in helper processes, two at a time (:data:`HELPER_PHASES`)."""
    # the helpers import this very engine package, wherever it was found (an installed copy, a checkout, or an
    # unrelated "engine" folder in the working directory, which python -c would otherwise find first)
    package_root = str(Path(__file__).resolve().parent.parent)
    for parts in HELPER_PHASES[scope]:
        helpers = []
        try:
            with _interrupts_held():            # a Ctrl-C between a helper's fork and its Popen would lose it
                for part in parts:
                    code = (f"import sys; sys.path.insert(0, {package_root!r}); from engine.warmup import compile_part; "
                            f"compile_part({part!r}, {scope!r}, {contact!r})")
                    helpers.append(subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.DEVNULL,
                                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
            for helper in helpers:
                helper.wait()
        finally:                                # interrupted (Ctrl-C): no helper outlives the compile
            for helper in helpers:
                if helper.poll() is None:
                    helper.kill()
                    helper.wait()


@contextmanager
def _interrupts_held():
    """Hold SIGINT (Ctrl-C) back while the block runs — in the main thread, where Python handles it — and deliver it
    after. The helpers inherit the held signal; :func:`compile_part` lets it through again."""
    hold = threading.current_thread() is threading.main_thread() and hasattr(signal, "pthread_sigmask")
    if hold:
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        if hold:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


class _StepCompiled(Exception):
    """Raised by the one-step stand-in march: the step is compiled, nothing more is needed."""


def compile_part(part: str, scope: str, contact: str) -> None:
    """A helper process's work (:func:`_compile_in_helpers`): the warm-up's crossings with the compiled marches
    replaced, so that only ``part`` is compiled and cached — ``"step"``: the marches take one step,
    :func:`engine.kernel.coupled_step` with the arguments they give it; ``"all but the marches"``: they only
    form the step's geometry (:func:`engine.kernel.step_geometry`) and leave their outputs zero, which the
    reducers and the static passes then read; ``"one-profile march"``/``"batch march"``: that march, the
    other one only forms the geometry. For helper processes only: it replaces marches in :mod:`engine.kernel`
    for the rest of the process."""
    if hasattr(signal, "pthread_sigmask"):       # held back while this helper was started
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    import numpy as np

    from . import kernel

    if part not in HELPER_PARTS:
        raise ValueError(f"compile_part: part must be one of {HELPER_PARTS}, got {part!r}")

    def one_step(t0, t1, scheme, deck, axles, path, heights, slopes, state, spare_bridge, spare_vehicle, out, *flags):
        g, w = flags[-2], flags[-1]
        kernel.coupled_step(np.uint64(0), np.uint64(1), t0, True, scheme, deck, axles, path, heights, slopes, state,
                            spare_bridge, spare_vehicle, g, w, out, 0)
        raise _StepCompiled

    def geometry_only(t0, t1, scheme, deck, axles, path, heights, slopes, state, spare_bridge, spare_vehicle, out,
                      *flags):
        kernel.step_geometry(path.X[t0 + 1], scheme, deck, axles, flags[-2])

    if part == "step":
        kernel.advance, kernel.advance_one = one_step, one_step
    if part in ("all but the marches", "batch march"):
        kernel.advance_one = geometry_only
    if part in ("all but the marches", "one-profile march"):
        kernel.advance = geometry_only
    try:
        _reach_every_function(scope, contact)
    except _StepCompiled:
        pass
