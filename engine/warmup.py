"""Loading — or, the first time after installing, compiling — the numba kernel ahead of use.

numba compiles :mod:`engine.kernel` on first call and caches the machine code beside the sources
(or in numba's user cache folder when that is read-only); later processes load it in a fraction
of a second. :func:`warm_up` runs tiny crossings that reach every compiled function (each has a single
specialisation) so that no user-facing call pays for compilation — or, with ``scope="run"`` (``vbi run``),
only those a single crossing with full histories and the run's contact model reaches: the first run after
installing then does not also compile the sweeps' and studies' batch march, envelope and entry-map passes,
nor, for bilateral tyres, the march that iterates lift-offs (their first use does, once). A failure to
compile becomes :class:`KernelError`, one line.
"""

from __future__ import annotations

import time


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
        from .bridge import Bridge, start_bridge_model
        from .factors import static_envelope
        from .integrators import wilson
        from .road import iso8608_profiles
        from .simulate import Envelope, moment_envelope, path_extent, simulate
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
    except NumbaError as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise KernelError(f"kernel: the compiled time-stepping kernel could not be built ({first})") from None
    return time.perf_counter() - start
