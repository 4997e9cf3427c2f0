"""Studies: every (bridge, vehicle, road class) of a :class:`StudySpec` swept over the same speeds.

:func:`paper_study` is the published study, :func:`load_study` reads a study TOML file and
:func:`run_study` runs every work unit (:mod:`engine.study`: one per bridge, vehicle and speed,
all classes in each) and groups the results into one :class:`~engine.study.SweepResult` per
(bridge, vehicle, class).

Units: speeds in km/h at this interface, ``approach`` in m, ``dt`` in s.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from .bridge import Bridge
from .errors import InputError
from .integrators import WILSON_THETA
from .presets import read_toml
from .scenario import DEFAULT_CONTACT, DEFAULT_MODES, RoadSpec
from .study import (SweepResult, WorkUnit, _bridge, _check_modes_fit, _combine_units, _vehicle, execute_units,
                    sweep_units)
from .validation import profile_count, speed_list
from .vehicle import Vehicle

PAPER_SPEEDS = "paper"  # km/h: 10, then the multiples of 1.08 km/h (0.3 m/s) from 10.8 to 119.88, then 120
PAPER_BRIDGES = ("simply-supported-15", "continuous-2x15")
PAPER_VEHICLES = ("2-axle", "5-axle")
PAPER_CLASSES = ("A", "B")

STUDY_KEYS = ("name", "bridges", "vehicles", "classes", "speeds", "profiles", "seed", "approach", "dt",
              "integrator", "theta", "modes", "contact")
STUDY_REQUIRED = ("bridges", "vehicles", "classes")


@dataclass(frozen=True)
class StudySpec:
    """A study: every (bridge, vehicle, class) crossed at every speed with the same profiles.

    ``speeds_kmh`` in km/h, ``approach`` in m, ``dt`` in s. Use :func:`paper_study` for the
    published study and :func:`load_study` for a TOML file.
    """

    bridges: tuple[Bridge, ...]
    vehicles: tuple[Vehicle, ...]
    classes: tuple[str, ...]
    speeds_kmh: tuple[float, ...]
    n_profiles: int = 100
    seed: int = 1
    approach: float = 100.0
    dt: float = 0.002
    integrator: str = "wilson"
    theta: float = WILSON_THETA
    name: str = "study"
    modes: str | int = DEFAULT_MODES
    contact: str = DEFAULT_CONTACT

    def __post_init__(self) -> None:
        object.__setattr__(self, "bridges", tuple(_bridge(b) for b in self.bridges))
        object.__setattr__(self, "vehicles", tuple(_vehicle(v) for v in self.vehicles))
        for key in ("bridges", "vehicles", "classes"):
            items = getattr(self, key)
            if len(items) == 0:
                raise InputError(f"{key}: the study needs at least one")
            names = [getattr(i, "name", i) for i in items]
            duplicate = next((n for n in names if names.count(n) > 1), None)
            if duplicate is not None:
                raise InputError(f"{key}: {duplicate!r} is listed twice")
        object.__setattr__(self, "classes", tuple(RoadSpec(roughness=c).roughness for c in self.classes))
        object.__setattr__(self, "speeds_kmh", tuple(float(v) for v in speed_list(self.speeds_kmh)))
        profile_count(self.n_profiles)
        first = self.units()[0].scenario                                       # validates every setting
        object.__setattr__(self, "modes", first.modes)
        for bridge in self.bridges:        # the cut-off must fit every bridge
            _check_modes_fit(dataclasses.replace(first, bridge=bridge))

    def with_overrides(self, **changes) -> "StudySpec":
        """A copy with some fields replaced (e.g. ``n_profiles=10``)."""
        return dataclasses.replace(self, **{k: v for k, v in changes.items() if v is not None})

    def units(self) -> list[WorkUnit]:
        """Every work unit — one per (bridge, vehicle, speed), all classes in each — grouped by (bridge,
        vehicle), speeds ascending. Formed (and validated) once per spec: the paper's 416 take 40 ms."""
        formed = self.__dict__.get("_units")
        if formed is None or formed[0] != self.modes:        # __post_init__ settles ``modes`` after the first
            formed = (self.modes, [unit for b in self.bridges for v in self.vehicles
                                   for unit in sweep_units(b, v, self.classes, self.speeds_kmh, self.n_profiles,
                                                           self.seed, self.approach, self.dt, self.integrator,
                                                           self.theta, self.modes, self.contact)])
            object.__setattr__(self, "_units", formed)
        return list(formed[1])

    @property
    def n_simulations(self) -> int:
        return len(self.bridges) * len(self.vehicles) * len(self.classes) * len(self.speeds_kmh) * self.n_profiles


def paper_study(n_profiles: int = 100, speeds_kmh=PAPER_SPEEDS, seed: int = 1) -> StudySpec:
    """The published study (docs/model.md §6): both preset bridges and trucks, classes A and B."""
    return StudySpec(bridges=PAPER_BRIDGES, vehicles=PAPER_VEHICLES, classes=PAPER_CLASSES,
                     speeds_kmh=speed_list(speeds_kmh), n_profiles=n_profiles, seed=seed, name="paper")


def load_study(path: str | Path) -> StudySpec:
    """A :class:`StudySpec` from a TOML file (strict: unknown or missing keys are errors).

    Keys: ``bridges``, ``vehicles`` (lists of preset names or TOML paths, relative to the
    file's folder), ``classes`` (list), and optional ``name``, ``speeds`` (``"start:stop:step"``
    km/h, ``"paper"`` or a list of km/h; default ``"paper"``), ``profiles`` (100), ``seed`` (1),
    ``approach`` (m, 100), ``dt`` (s, 0.002), ``integrator`` (``"wilson"``), ``theta``, ``modes``
    (``"auto"``, ``"all"`` or a number), ``contact`` (``"bilateral"`` or ``"unilateral"``).
    """
    path = Path(path)
    where = f"study {path.name}"
    data = read_toml(where, path)
    unknown = [k for k in data if k not in STUDY_KEYS]
    if unknown:
        raise InputError(f"{where}: unknown key {unknown[0]!r} (allowed: {', '.join(STUDY_KEYS)})")
    missing = [k for k in STUDY_REQUIRED if k not in data]
    if missing:
        raise InputError(f"{where}: missing key {missing[0]!r}")

    def names(key: str) -> list[str]:
        value = data[key]
        if isinstance(value, str):
            value = [value]
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise InputError(f"{where}: {key} must be a list of names, got {value!r}")
        return value

    def located(name: str):
        candidate = path.parent / name
        return candidate if name.endswith(".toml") and candidate.is_file() else name

    def typed(key: str, kind, default):
        value = data.get(key, default)
        if kind is int and (isinstance(value, bool) or not isinstance(value, int)):
            raise InputError(f"{where}: {key} must be an integer, got {value!r}")
        if kind is float:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InputError(f"{where}: {key} must be a number, got {value!r}")
            value = float(value)
        if kind is str and not isinstance(value, str):
            raise InputError(f"{where}: {key} must be a string, got {value!r}")
        return value

    speeds = data.get("speeds", PAPER_SPEEDS)
    if not isinstance(speeds, (str, list)):
        raise InputError(f"{where}: speeds must be \"start:stop:step\", \"paper\" or a list of km/h, got {speeds!r}")
    if "theta" in data and data.get("integrator", "wilson") != "wilson":
        raise InputError(f"{where}: theta applies only with integrator = \"wilson\", got integrator = "
                         f"{data['integrator']!r}")
    modes = data.get("modes", DEFAULT_MODES)
    if isinstance(modes, bool) or not isinstance(modes, (str, int)):
        raise InputError(f"{where}: modes must be \"auto\", \"all\" or a whole number of modes, got {modes!r}")
    return StudySpec(
        bridges=tuple(_bridge(located(n)) for n in names("bridges")),
        vehicles=tuple(_vehicle(located(n)) for n in names("vehicles")),
        classes=tuple(names("classes")), speeds_kmh=speed_list(speeds),
        n_profiles=typed("profiles", int, 100), seed=typed("seed", int, 1),
        approach=typed("approach", float, 100.0), dt=typed("dt", float, 0.002),
        integrator=typed("integrator", str, "wilson"), theta=typed("theta", float, WILSON_THETA),
        name=typed("name", str, path.stem), modes=modes, contact=typed("contact", str, DEFAULT_CONTACT),
    )


@dataclass
class StudyResult:
    """The sweeps of a study: ``sweeps[(bridge name, vehicle name, class)]`` → :class:`SweepResult`.

    ``elapsed_s``: wall time of the whole study (s); ``n_loaded_units``: units taken from a
    resume store instead of being computed.
    """

    spec: StudySpec
    sweeps: dict[tuple[str, str, str], SweepResult]
    elapsed_s: float = 0.0
    n_loaded_units: int = 0

    @property
    def n_simulations(self) -> int:
        return sum(s.n_simulations for s in self.sweeps.values())



def run_study(spec: StudySpec, *, workers: int = 1, scheduler=None, store=None, resume: bool = False,
              progress: Callable | None = None) -> StudyResult:
    """Run every work unit of ``spec`` (see :func:`sweep` for the options) and group them into sweeps."""
    start = time.perf_counter()
    units = spec.units()
    loaded: list[WorkUnit] = []
    rows = execute_units(units, workers=workers, scheduler=scheduler, store=store, resume=resume,
                         progress=progress, loaded=loaded)
    sweeps = {}
    for b in spec.bridges:
        for v in spec.vehicles:
            indices = [i for i, u in enumerate(units) if u.bridge is b and u.vehicle is v]
            for c in spec.classes:
                sweeps[(b.name, v.name, c)] = _combine_units([units[i] for i in indices], [rows[i] for i in indices], c,
                                                             spec.speeds_kmh)
    elapsed = time.perf_counter() - start
    for result in sweeps.values():
        result.elapsed_s = elapsed
    return StudyResult(spec, sweeps, elapsed, len(loaded))
