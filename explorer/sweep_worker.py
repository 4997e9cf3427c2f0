"""The Speed sweep panel's computation: a sweep of the tab's configuration on a worker thread.

:class:`SweepWorker` is the sibling of :class:`explorer.session.Simulator` (one run on a worker
thread): the latest sweep wins, an older one stops at its next progress report and is never shown.
It knows nothing of the GUI: it reports through its callbacks.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

import numpy as np

from engine.errors import InputError
from engine.scenario import run_scenario
from engine.study import SweepResult, combine, sweep
from engine.validation import integer, number, profile_count, shown, speed_kmh, speed_range, within

from . import session as ss

MAX_SWEEP_SPEEDS = 60
MAX_SWEEP_PROFILES = 20
SWEEP_STEP_KMH = (1.0, 50.0)     # km/h, the panel's sweep step


class _Superseded(Exception):
    """Raised from a sweep's progress callback when a newer sweep of the worker has started."""


def sweep_request(v_from, v_to, v_step, n_profiles) -> tuple[np.ndarray, int]:
    """The speeds (km/h) from ``v_from`` to ``v_to`` by ``v_step`` and the profile count of a sweep the panel
    asks for: the rules of ``vbi sweep --speeds FROM:TO:STEP --profiles N`` (the same messages,
    :mod:`engine.validation`) and the panel's own limits — the slider's speeds, a step of
    :data:`SWEEP_STEP_KMH`, at most :data:`MAX_SWEEP_SPEEDS` speeds and :data:`MAX_SWEEP_PROFILES` profiles
    (each field's range before the range's rules, so a field out of range is named). :class:`InputError`
    otherwise."""
    values = [number(name, value) for name, value in
              (("sweep from", v_from), ("sweep to", v_to), ("sweep step", v_step))]
    speed_kmh("speeds", values[0])              # the command line's first rule and message (speeds -3)
    for name, value in (("sweep from", v_from), ("sweep to", v_to)):
        within(name, value, *ss.SPEED_KMH, "km/h")
    within("sweep step", v_step, *SWEEP_STEP_KMH, "km/h")
    speeds = speed_range(":".join(shown(v) for v in values))
    if len(speeds) > MAX_SWEEP_SPEEDS:
        raise InputError(f"sweep step: at most {MAX_SWEEP_SPEEDS} speeds, got {len(speeds)}")
    return speeds, integer("profiles", profile_count(n_profiles), 1, MAX_SWEEP_PROFILES)


class SweepWorker:
    """Speed sweeps on a worker thread, the latest wins.

    ``on_progress(percent)`` is called with 0 when a sweep starts and then on the worker thread as
    its speeds are done (percent of them); ``on_done(result, settings, n_profiles)`` on the worker
    thread with the :class:`SweepResult` of the latest sweep, the settings it swept and the profiles
    it crossed at each speed.
    """

    def __init__(self, on_progress: Callable[[float], None],
                 on_done: Callable[[SweepResult, ss.Settings, int], None]) -> None:
        self.on_progress = on_progress
        self.on_done = on_done
        self.generation = 0         # of the latest sweep started; an older one stops

    def start(self, settings: ss.Settings, speeds: np.ndarray, profiles: int) -> None:
        """Start a sweep of ``settings`` over ``speeds`` (km/h) with ``profiles`` profiles (checked by
        :func:`sweep_request`); any sweep still running is superseded."""
        self.generation += 1
        generation = self.generation
        self.on_progress(0.0)
        threading.Thread(target=self._run, args=(settings, speeds, profiles, generation), daemon=True,
                         name="vbi-sweep").start()

    def stop(self) -> None:
        """Supersede the sweep running, if any (it is never reported)."""
        self.generation += 1

    def _run(self, settings: ss.Settings, speeds: np.ndarray, profiles: int, generation: int) -> None:
        """The sweep of ``settings``: on a random road (smooth included) the engine's sweep
        (:func:`engine.study.sweep`, the same numbers as ``vbi sweep``), stopped when a newer sweep
        starts; a bump or ramp, which the engine's sweeps do not take, one run per speed."""
        scenario = ss.scenario_for(settings)
        random_road = settings.road != "bump"
        n = profiles if random_road and settings.road != "smooth" else 1

        def progress(unit, done: int, total: int) -> None:
            if generation != self.generation:
                raise _Superseded()
            self.on_progress(100.0 * done / total)

        if random_road:
            try:
                result = sweep(scenario.bridge, scenario.vehicle, settings.road, speeds, n, seed=settings.seed,
                               approach=scenario.approach, dt=scenario.dt, integrator=scenario.integrator,
                               theta=scenario.theta, modes=scenario.modes, contact=scenario.contact,
                               progress=progress)
            except _Superseded:
                return
        else:
            rows = []
            for i, v in enumerate(speeds):
                progress(None, i, len(speeds))
                run = run_scenario(ss.scenario_for(settings.replace(speed_kmh=float(v))), histories=False)
                rows.append(dict(run.factors.values, max_sagging_x=run.factors.max_total_sagging_x,
                                 max_hogging_x=run.factors.max_total_hogging_x))
            progress(None, len(speeds), len(speeds))
            result = combine(scenario, n, speeds, rows)
        if generation != self.generation:
            return
        self.on_done(result, settings, n)
