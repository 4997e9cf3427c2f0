"""Speed sweeps: the same random road profiles crossed at a series of speeds.

:func:`sweep` runs one (bridge, vehicle, road class) over a list of speeds with
``n_profiles`` profiles that depend only on ``(seed, profile index)``, so profile
``k`` is the same road at every speed and in every batch. :class:`SweepResult`
holds every factor of docs/model.md §5 per speed and profile, with their means, standard
deviations and critical speeds. Studies — lists of bridges, vehicles and classes, the
published one included — are :mod:`engine.study_spec`'s.

Work units
----------
One :class:`WorkUnit` is a :class:`~engine.scenario.Scenario` and *all* its profiles, for every road
class of the sweep or study, integrated as one batch (the classes share one march:
:func:`engine.batch.class_factors`). Every unit is computed by the same function on the same
inputs wherever it runs (this process, local worker processes, a Dask cluster), so the
numbers are bit-identical for any number of workers, any scheduler and any order. Units
can be saved to a :class:`~engine.study_store.UnitStore` as they complete and skipped
on a resumed run.

Units: speeds in km/h at this interface (m/s inside the engine), x in m from the
bridge's left end, factors dimensionless.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from .batch import SHEAR_PREFIX, class_factors
from .bridge import Bridge
from .errors import InputError, check_finite_result
from .integrators import WILSON_THETA
from .march import crossing_steps
from .scenario import DEFAULT_CONTACT, DEFAULT_MODES, KMH, RoadSpec, Scenario, ScenarioRun, run_scenario
from .study_exec import execute
from .validation import paper_speeds, profile_count, speed_list, speed_range  # noqa: F401 (the study API names its speed grids too)
from .vehicle import Vehicle

STD_DDOF = 1  # standard deviations over profiles are sample standard deviations (n - 1)
LOCATION_KEYS = ("max_sagging_x", "max_hogging_x")  # per-unit arrays that are not factors
UNIT_RESULTS = "factors, shear factors, locations"  # what a unit holds: part of its settings, so that a store
#                                                    written before the shear factors is recomputed, not misread


@dataclass(frozen=True)
class Critical:
    """The speed at which a factor's mean over profiles is highest.

    ``speed_kmh`` (km/h), ``index`` into the sweep's speeds, ``mean`` and ``std`` of the
    factor there, and ``worst_profile``: the profile index with the largest value at that speed.
    """

    speed_kmh: float
    index: int
    mean: float
    std: float
    worst_profile: int


@dataclass
class SweepResult:
    """Factors of one (bridge, vehicle, road class) over speeds and profiles.

    Attributes
    ----------
    scenario : every setting the crossings share (bridge, vehicle, road class and seed, approach,
        time scheme, modes, contact), as the :class:`Scenario` at the first speed.
    n_profiles : number of profiles (indices ``0 .. n_profiles - 1``).
    speeds_kmh : (n_speeds,) speeds in km/h.
    values : factor name → (n_speeds, n_profiles) factor (dimensionless), in report order.
    shear : shear section name (``"V0R"``, ``"V1L"``, …: the node right of support 0, left of support 1, …;
        :func:`engine.factors.shear_sections`) → (n_speeds, n_profiles) shear amplification factor, the
        largest total |V| over the crossing / the largest static |V| there (dimensionless).
    max_sagging_x, max_hogging_x : (n_speeds, n_profiles) x (m from the bridge's left end) of the
        largest total sagging / hogging moment of each crossing.
    elapsed_s : wall time of the whole sweep (s).

    ``bridge``, ``vehicle``, ``roughness`` (the class, or ``"bump"``/``"ramp"`` for the explorer's
    deterministic roads), ``seed``, ``approach``, ``dt``, ``integrator``, ``theta``, ``modes`` and
    ``contact`` read the scenario's.
    """

    scenario_at_first_speed: Scenario
    n_profiles: int
    speeds_kmh: np.ndarray
    values: dict[str, np.ndarray]
    max_sagging_x: np.ndarray
    max_hogging_x: np.ndarray
    shear: dict[str, np.ndarray] = field(default_factory=dict)
    elapsed_s: float = 0.0
    meta: dict = field(default_factory=dict)

    bridge = property(lambda self: self.scenario_at_first_speed.bridge)
    vehicle = property(lambda self: self.scenario_at_first_speed.vehicle)
    roughness = property(lambda self: _road_name(self.scenario_at_first_speed.road))
    seed = property(lambda self: self.scenario_at_first_speed.road.seed)
    approach = property(lambda self: self.scenario_at_first_speed.approach)
    dt = property(lambda self: self.scenario_at_first_speed.dt)
    integrator = property(lambda self: self.scenario_at_first_speed.integrator)
    theta = property(lambda self: self.scenario_at_first_speed.theta)
    modes = property(lambda self: self.scenario_at_first_speed.modes)
    contact = property(lambda self: self.scenario_at_first_speed.contact)

    @property
    def factor_names(self) -> list[str]:
        return list(self.values)

    @property
    def shear_names(self) -> list[str]:
        """The shear sections next to the supports (keys of :attr:`shear`), left to right."""
        return list(self.shear)

    @property
    def n_simulations(self) -> int:
        """Number of crossings in the sweep (speeds × profiles)."""
        return len(self.speeds_kmh) * self.n_profiles

    def mean(self, name: str) -> np.ndarray:
        """(n_speeds,) mean over the profiles of factor ``name``, of a shear factor (a name of :attr:`shear_names`)
        or of ``"max_sagging_x"``/``"max_hogging_x"`` (m)."""
        return self.array(name).mean(axis=1)

    def std(self, name: str) -> np.ndarray:
        """(n_speeds,) sample standard deviation (ddof = :data:`STD_DDOF`) over the profiles (0 for one profile)."""
        if self.n_profiles <= STD_DDOF:
            return np.zeros(len(self.speeds_kmh))
        return self.array(name).std(axis=1, ddof=STD_DDOF)

    def array(self, name: str) -> np.ndarray:
        """(n_speeds, n_profiles) values of factor ``name``, of a shear factor or of a location (m)."""
        if name in LOCATION_KEYS:
            return getattr(self, name)
        if name in self.shear:
            return self.shear[name]
        try:
            return self.values[name]
        except KeyError:
            raise InputError(f"factor: {name!r} is not a factor of this sweep "
                             f"(choose from {', '.join([*self.values, *self.shear])})") from None

    def critical(self, name: str) -> Critical:
        """The speed of the highest mean of factor ``name`` (first one on ties)."""
        mean, std = self.mean(name), self.std(name)
        i = int(np.argmax(mean))
        return Critical(float(self.speeds_kmh[i]), i, float(mean[i]), float(std[i]),
                        int(np.argmax(self.array(name)[i])))

    def scenario(self, speed_kmh: float) -> Scenario:
        """The :class:`Scenario` of this sweep at ``speed_kmh`` (run profile k with ``first_profile=k``)."""
        return dataclasses.replace(self.scenario_at_first_speed, speed=speed_kmh * KMH)

def _road_name(road: RoadSpec) -> str:
    return road.roughness if road.kind == "iso8608" else road.kind


def critical_runs(sweep: SweepResult) -> dict[str, ScenarioRun]:
    """For every factor of ``sweep``, its worst crossing at its critical speed, with full histories.

    The critical speed is the speed of the factor's largest mean over the profiles, the worst profile
    the one with the largest value there (:meth:`SweepResult.critical`); it is run alone
    (``first_profile`` = its index: the same road, so its factor equals the sweep's value). Factors
    sharing a (speed, profile) share one run. Returns factor name → :class:`~engine.scenario.ScenarioRun`.
    """
    runs, shared = {}, {}
    for name in sweep.factor_names:
        crit = sweep.critical(name)
        key = (crit.index, crit.worst_profile)
        if key not in shared:
            shared[key] = run_scenario(sweep.scenario(crit.speed_kmh), n_profiles=1, histories=True,
                                       first_profile=crit.worst_profile)
        runs[name] = shared[key]
    return runs


# ---------------------------------------------------------------------------
# inputs
# ---------------------------------------------------------------------------
def _bridge(bridge: Bridge | str | Path) -> Bridge:
    from .presets import load_bridge

    return bridge if isinstance(bridge, Bridge) else load_bridge(bridge)


def _vehicle(vehicle: Vehicle | str | Path) -> Vehicle:
    from .presets import load_vehicle

    return vehicle if isinstance(vehicle, Vehicle) else load_vehicle(vehicle)


# ---------------------------------------------------------------------------
# work units
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class WorkUnit:
    """Profiles ``0 .. n_profiles - 1`` of the crossing ``scenario``, for every road class of ``classes``.

    ``scenario`` holds every setting; its road is ``classes[0]`` with the unit's seed. The classes share
    the seed's random phases, so with bilateral tyres they are crossed in one march
    (:func:`engine.batch.class_factors`). Picklable: it is what local worker processes and Dask
    workers receive.
    """

    scenario: Scenario
    n_profiles: int
    classes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        road = self.scenario.road
        if road.kind != "iso8608":
            raise InputError(f"road: a sweep crosses random ISO 8608 roads, not a {road.kind} road")
        classes = tuple(RoadSpec(roughness=c).roughness for c in (self.classes or (road.roughness,)))
        object.__setattr__(self, "n_profiles", profile_count(self.n_profiles))
        object.__setattr__(self, "classes", classes)
        if road.roughness != classes[0]:
            object.__setattr__(self, "scenario", dataclasses.replace(self.scenario,
                                                                     road=RoadSpec(roughness=classes[0], seed=road.seed)))

    @property
    def bridge(self) -> Bridge:
        return self.scenario.bridge

    @property
    def vehicle(self) -> Vehicle:
        return self.scenario.vehicle

    @property
    def speed_kmh(self) -> float:
        return self.scenario.speed_kmh

    @property
    def affinity(self) -> tuple[Bridge, Vehicle]:
        """Units with the same affinity share what a worker process builds once and keeps (the bridge's model
        and static envelope, the vehicle's tables, the roads over their extent): local workers are given
        them together (:func:`engine.study_exec.assign_units`)."""
        return self.scenario.bridge, self.scenario.vehicle

    def settings(self) -> dict:
        """Every input of the unit as a JSON-ready dict (what its results depend on)."""
        data = dataclasses.asdict(self.scenario)
        data["theta"] = data["theta"] if data["integrator"] == "wilson" else None
        return dict(data, classes=list(self.classes), n_profiles=self.n_profiles, results=UNIT_RESULTS)

    @functools.cached_property
    def settings_json(self) -> str:
        """:meth:`settings` as JSON with sorted keys, formed once (the resume store writes and checks it)."""
        return json.dumps(self.settings(), sort_keys=True)

    @functools.cached_property
    def digest(self) -> str:
        """A short hash of :meth:`settings` (changes whenever any input changes)."""
        return hashlib.sha256(self.settings_json.encode()).hexdigest()[:16]

    @property
    def groups(self) -> list[tuple[str, str, str]]:
        """``(bridge name, vehicle name, road class)`` of every sweep this unit belongs to."""
        return [(self.bridge.name, self.vehicle.name, c) for c in self.classes]

    @property
    def n_steps(self) -> int:
        """Time steps of one crossing (those of :func:`engine.march.crossing_grid`)."""
        s = self.scenario
        return crossing_steps(s.bridge.length, s.vehicle.length, s.speed, s.approach, s.dt)

    @property
    def n_simulations(self) -> int:
        """Crossings of the unit (profiles × classes)."""
        return self.n_profiles * len(self.classes)

    @property
    def cost(self) -> float:
        """Relative cost (steps × profiles: the classes share the march), for ordering and the progress estimate."""
        return float(self.n_steps * self.n_profiles)


def run_unit(unit: WorkUnit) -> dict[str, np.ndarray]:
    """Compute one work unit: ``"<class>/<factor>"`` → (n_profiles,) for every class, the factors and
    ``max_sagging_x``/``max_hogging_x`` (m)."""
    rows = class_factors(unit.scenario, unit.classes, unit.n_profiles)
    return {f"{c}/{name}": values for c, row in rows.items() for name, values in row.items()}


def class_row(row: dict[str, np.ndarray], roughness: str) -> dict[str, np.ndarray]:
    """The results of class ``roughness`` in a unit's result ``row`` (:func:`run_unit`)."""
    prefix = f"{roughness}/"
    return {k.removeprefix(prefix): v for k, v in row.items() if k.startswith(prefix)}


def sweep_units(bridge: Bridge, vehicle: Vehicle, roughness: str | tuple[str, ...], speeds_kmh, n_profiles: int = 100,
                seed: int = 1, approach: float = 100.0, dt: float = 0.002, integrator: str = "wilson",
                theta: float = WILSON_THETA, modes: str | int = DEFAULT_MODES,
                contact: str = DEFAULT_CONTACT) -> list[WorkUnit]:
    """The validated work units of one sweep (or of several classes: ``roughness`` a tuple), one per
    speed, in speed order."""
    speeds = speed_list(speeds_kmh)
    classes = (roughness,) if isinstance(roughness, str) else tuple(roughness)
    first = Scenario(bridge=bridge, vehicle=vehicle, speed=float(speeds[0]) * KMH,
                     road=RoadSpec(roughness=classes[0], seed=seed), approach=approach, integrator=integrator,
                     dt=dt, theta=theta, modes=modes, contact=contact)       # validates every setting
    _check_modes_fit(first)
    return [WorkUnit(dataclasses.replace(first, speed=float(v) * KMH), n_profiles, classes) for v in speeds]


def _check_modes_fit(scenario: Scenario) -> None:
    """The ``modes`` setting against the bridge (more modes than it has is an error, before anything runs)."""
    from .modal import mode_count
    from .reuse import shared_model

    mode_count(shared_model(scenario.bridge), scenario.modes, scenario.dt)


def sweep(bridge: Bridge | str, vehicle: Vehicle | str, roughness: str, speeds_kmh, n_profiles: int = 100,
          seed: int = 1, approach: float = 100.0, dt: float = 0.002, integrator: str = "wilson",
          theta: float = WILSON_THETA, modes: str | int = DEFAULT_MODES, contact: str = DEFAULT_CONTACT, *,
          workers: int = 1, scheduler=None, store=None, resume: bool = False,
          progress: Callable | None = None) -> SweepResult:
    """Cross ``n_profiles`` random profiles of class ``roughness`` at every speed.

    Parameters
    ----------
    bridge, vehicle : :class:`Bridge` / :class:`Vehicle`, or a preset name or TOML path.
    roughness : ISO 8608 class ``"smooth"``, ``"A"`` .. ``"E"``.
    speeds_kmh : speeds in km/h: a sequence of numbers or a ``"start:stop:step"`` string.
    n_profiles : profiles per speed (the same profiles ``0 .. n_profiles - 1`` at every speed).
    seed : random seed of the profiles (profile ``k`` depends only on ``(seed, k)``).
    approach : road before the bridge (m); dt : time step (s); integrator, theta : time scheme.
    modes : bridge modes integrated (``"all"``, ``"auto"`` or a number); contact : ``"bilateral"`` or
        ``"unilateral"`` tyres.
    workers : local worker processes (1 = this process).
    scheduler : a Dask ``distributed.Client`` or a scheduler address (``"tcp://host:8786"``).
    store : a folder (or :class:`~engine.study_store.UnitStore`) where every finished unit is saved.
    resume : skip units already saved in ``store`` with identical settings.
    progress : ``None``, or a callable ``(unit, done, total)`` (see :func:`engine.study_exec.execute`;
        ``explorer.progress.ProgressBar()`` is the command line's tqdm bar).

    Every speed is one batch of all the profiles (one work unit), so the numbers do not depend
    on ``workers``, ``scheduler`` or a resumed run: they are bit-identical.
    """
    start = time.perf_counter()
    bridge, vehicle = _bridge(bridge), _vehicle(vehicle)
    units = sweep_units(bridge, vehicle, roughness, speeds_kmh, n_profiles, seed, approach, dt, integrator, theta,
                        modes, contact)
    rows = execute_units(units, workers=workers, scheduler=scheduler, store=store, resume=resume, progress=progress)
    result = _combine_units(units, rows, units[0].classes[0], speed_list(speeds_kmh))
    result.elapsed_s = time.perf_counter() - start
    return result


def combine(scenario: Scenario, n_profiles: int, speeds_kmh, rows: list[dict[str, np.ndarray]]) -> SweepResult:
    """A :class:`SweepResult` of ``scenario`` (any of its speeds) from one row per speed of ``speeds_kmh`` (km/h):
    factor name → (n_profiles,), the shear factors (``shear_<name>``) and ``max_sagging_x``/``max_hogging_x``
    (:func:`class_row` of :func:`run_unit`)."""
    names = [n for n in rows[0] if n not in LOCATION_KEYS and not n.startswith(SHEAR_PREFIX)]
    values = {n: np.stack([r[n] for r in rows]) for n in names}
    shear = {n.removeprefix(SHEAR_PREFIX): np.stack([r[n] for r in rows]) for n in rows[0] if n.startswith(SHEAR_PREFIX)}
    check_finite_result("sweep", *values.values(), *shear.values())
    speeds = np.asarray(speeds_kmh, dtype=float)
    return SweepResult(scenario_at_first_speed=dataclasses.replace(scenario, speed=float(speeds[0]) * KMH),
                       n_profiles=n_profiles, speeds_kmh=speeds, values=values,
                       max_sagging_x=np.stack([r["max_sagging_x"] for r in rows]),
                       max_hogging_x=np.stack([r["max_hogging_x"] for r in rows]), shear=shear)


def _combine_units(units: list[WorkUnit], rows: list[dict[str, np.ndarray]], roughness: str,
                   speeds_kmh) -> SweepResult:
    """The :class:`SweepResult` of class ``roughness`` from the units of one (bridge, vehicle), one per speed of
    ``speeds_kmh`` (km/h, in that order), and their rows."""
    order = np.argsort(speeds_kmh, kind="stable")
    units, rows = [units[i] for i in order], [class_row(rows[i], roughness) for i in order]
    s = units[0].scenario
    return combine(dataclasses.replace(s, road=RoadSpec(roughness=roughness, seed=s.road.seed)), units[0].n_profiles,
                   np.asarray(speeds_kmh, dtype=float)[order], rows)


def execute_units(units: list[WorkUnit], *, workers: int = 1, scheduler=None, store=None, resume: bool = False,
                  progress: Callable | None = None, loaded: list | None = None) -> list[dict[str, np.ndarray]]:
    """Results of ``units`` (same order), computed here, in local processes or on Dask.

    See :func:`engine.study_exec.execute` (Ctrl-C stops the workers; finished units stay in ``store``).
    """
    return execute(units, run_unit, workers=workers, scheduler=scheduler, store=store, resume=resume, progress=progress,
                   loaded=loaded)
