"""Scenario files of several vehicles (``vbi run --scenario``): a TOML file or a shipped preset
(``assets/scenarios``) → :class:`engine.traffic.Event`.

Keys (every one checked; an unknown key is an error, never ignored)::

    name = "meeting-pair"          # optional, default: the file's name
    bridge = "continuous-2x15"     # a bridge preset or TOML file
    approach = 100                 # m of road before the bridge, on each side (default 100)
    dt = 0.002                     # s (default 0.002)
    integrator = "wilson"          # or "newmark"; theta = 1.420815 (Wilson only)
    modes = "auto"                 # "all", "auto" or a number
    contact = "bilateral"          # or "unilateral"
    duration = 0                   # s: run at least this long (default: until the last vehicle has left)

    [road]                         # optional: default ISO 8608 class B, seed 1
    kind = "iso8608"               # "iso8608" (roughness, seed), "bump"/"ramp" (height, length, position m)
    roughness = "B"                # or "file" (file = "profile.csv")
    seed = 1

    [[vehicles]]                   # one table per vehicle
    preset = "5-axle"              # or file = "truck.toml"
    name = "truck 1"               # optional
    speed_kmh = 80
    direction = "left-to-right"    # or "right-to-left"
    entry_position = -100          # m, front axle at t = 0; or time_offset = 0 (s): the front axle at the
    acceleration = 0               #   start of its approach at that time; m/s², negative: braking

Relative file names are relative to the scenario file. Every message names the file and the field.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .errors import InputError, check_input_file
from .presets import _assets_dir, load_bridge, load_vehicle, read_toml
from .scenario import KMH, RoadSpec
from .traffic import Event, EventVehicle
from .validation import integer, number
from .validation import speed_kmh as speed_kmh_rule

SCENARIO_KEYS = ("bridge", "vehicles")
SCENARIO_OPTIONAL = ("name", "approach", "dt", "integrator", "theta", "modes", "contact", "road", "duration")
VEHICLE_KEYS = ("speed_kmh",)
VEHICLE_OPTIONAL = ("preset", "file", "name", "direction", "entry_position", "time_offset", "acceleration")
ROAD_OPTIONAL = ("kind", "roughness", "seed", "file", "height", "length", "position")


def scenario_names() -> list[str]:
    """Names of the shipped scenario presets."""
    return sorted(p.stem for p in (_assets_dir() / "scenarios").glob("*.toml"))


def scenario_path(name_or_path: str | Path) -> Path:
    """The file of a scenario preset name or a path to a scenario TOML file."""
    text = str(name_or_path)
    preset = _assets_dir() / "scenarios" / f"{text}.toml"
    if preset.is_file():
        return preset
    if text.endswith(".toml") or "/" in text or "\\" in text:
        return check_input_file("scenario", text)
    raise InputError(f"scenario: unknown preset {text!r} (choose from {', '.join(scenario_names())}, "
                     f"or give a .toml file)")


def load_event(name_or_path: str | Path) -> Event:
    """A scenario preset name or TOML file → :class:`engine.traffic.Event`; :class:`InputError` naming the
    file and the field for anything wrong in it."""
    path = scenario_path(name_or_path)
    where = f"scenario {path.name}"
    data = read_toml(where, path)
    try:
        return event_from_dict(data, path.parent, default_name=path.stem)
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None


def _relative(folder: Path, text: Any, field: str) -> str:
    if not isinstance(text, str) or not text:
        raise InputError(f"{field}: must be a preset name or a file name, got {text!r}")
    candidate = folder / text
    return str(candidate) if (text.endswith((".toml", ".csv")) or "/" in text) and candidate.exists() else text


def event_from_dict(data: dict[str, Any], folder: Path = Path("."), default_name: str = "event") -> Event:
    """Build an :class:`Event` from a scenario TOML table (keys of the module docstring); ``folder`` resolves
    relative file names."""
    _keys(data, SCENARIO_KEYS, SCENARIO_OPTIONAL)
    bridge = load_bridge(_relative(folder, data["bridge"], "bridge"))
    tables = data["vehicles"]
    if not isinstance(tables, list) or not tables or not all(isinstance(t, dict) for t in tables):
        raise InputError(f"vehicles: must be one or more [[vehicles]] tables, got {tables!r}")
    vehicles = []
    for k, table in enumerate(tables):
        try:
            vehicles.append(_event_vehicle(table, folder))
        except InputError as exc:
            raise InputError(f"vehicle {k + 1}: {exc}") from None
    settings = {}
    for key in ("approach", "dt", "theta", "duration"):
        if key in data:
            settings[key] = number(key, data[key])
    for key in ("integrator", "contact"):
        if key in data:
            if not isinstance(data[key], str):
                raise InputError(f"{key}: must be a string, got {data[key]!r}")
            settings[key] = data[key]
    if "modes" in data:
        settings["modes"] = data["modes"]
    return Event(bridge=bridge, vehicles=tuple(vehicles), road=_road(data.get("road", {}), folder),
                 name=str(data.get("name", default_name)), **settings)


def _keys(table: dict[str, Any], required: tuple[str, ...], optional: tuple[str, ...]) -> None:
    """An unknown or a missing key of ``table`` is an :class:`InputError`, worded as
    :func:`engine.presets.load_bridge`'s (the caller prefixes where it is)."""
    unknown = [k for k in table if k not in required and k not in optional]
    missing = [k for k in required if k not in table]
    if unknown:
        raise InputError(f"unknown key {unknown[0]!r} (allowed: {', '.join(required + optional)})")
    if missing:
        raise InputError(f"missing key {missing[0]!r}")


def _event_vehicle(table: dict[str, Any], folder: Path) -> EventVehicle:
    _keys(table, VEHICLE_KEYS, VEHICLE_OPTIONAL)
    if ("preset" in table) == ("file" in table):
        raise InputError("preset: give either preset or file (a vehicle TOML file), not both or neither")
    source = table.get("preset", table.get("file"))
    vehicle = load_vehicle(_relative(folder, source, "file") if "file" in table else source)
    speed = speed_kmh_rule("speed_kmh", number("speed_kmh", table["speed_kmh"]))
    direction = table.get("direction", "left-to-right")
    entry = number("entry_position", table["entry_position"]) if "entry_position" in table else None
    offset = number("time_offset", table["time_offset"]) if "time_offset" in table else None
    name = table.get("name")
    if name is not None and not isinstance(name, str):
        raise InputError(f"name: must be a string, got {name!r}")
    return EventVehicle(vehicle, speed * KMH, direction=direction, entry_position=entry, time_offset=offset,
                        acceleration=number("acceleration", table.get("acceleration", 0.0)), name=name)


def _road(table: Any, folder: Path) -> RoadSpec:
    if not isinstance(table, dict):
        raise InputError(f"road: must be a [road] table, got {table!r}")
    try:
        _keys(table, (), ROAD_OPTIONAL)
        kind = table.get("kind", "file" if "file" in table else "iso8608")
        values: dict[str, Any] = {"kind": kind}
        if "roughness" in table:
            values["roughness"] = str(table["roughness"])
        if "seed" in table:
            values["seed"] = integer("seed", table["seed"], minimum=0)
        if "file" in table:
            values["path"] = str(check_input_file("profile", _relative(folder, table["file"], "file")))
        for key in ("height", "length", "position"):
            if key in table:
                values[key] = number(key, table[key])
        if kind in ("bump", "ramp") and "length" in values and not values["length"] > 0:
            raise InputError(f"length: must be > 0 m, got {values['length']!r}")
        return RoadSpec(**values)
    except InputError as exc:
        raise InputError(f"road: {exc}") from None
