"""vbi-explorer engine: vehicle–bridge interaction in numpy/scipy, with a numba time-stepping kernel.

SI units inside (m, kg, s, N); vertical displacements are positive upward, bending moments sagging
positive (docs/model.md). The names a notebook needs are importable from here, e.g.::

    from engine import KMH, RoadSpec, Scenario, load_bridge, load_vehicle, run_scenario
    run = run_scenario(Scenario(load_bridge("continuous-2x15"), load_vehicle("5-axle"), 100 * KMH))

They are loaded on first use (``import engine`` itself imports nothing heavy). No module of the package
has the name of an export: a submodule, once imported, is an attribute of the package, and would hide the
export of its name (``engine.simulate`` is the function; its module is ``engine.simulation``).
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "Bridge": "bridge", "build_bridge_model": "bridge",
    "Vehicle": "vehicle", "moving_force": "vehicle", "sprung_mass": "vehicle",
    "load_bridge": "presets", "load_vehicle": "presets",
    "iso8608_profiles": "road", "smooth_profile": "road", "bump_profile": "road", "ramp_profile": "road",
    "load_profile_csv": "road",
    "wilson": "integrators", "newmark": "integrators",
    "KMH": "scenario", "RoadSpec": "scenario", "Scenario": "scenario", "run_scenario": "scenario",
    "simulate": "simulation", "simulate_envelope": "simulation", "simulate_dense": "dense",
    "path_extent": "simulation", "lift_off_intervals": "simulation",
    "static_envelope": "factors", "amplification_factors": "factors",
    "sweep": "study", "SweepResult": "study", "run_study": "study_spec", "paper_study": "study_spec",
    "load_study": "study_spec", "StudySpec": "study_spec", "StudyResult": "study_spec",
    "ScenarioRun": "scenario", "RunResult": "simulation", "Factors": "factors",
    "run_checks": "verification",
    "InputError": "errors",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module 'engine' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
