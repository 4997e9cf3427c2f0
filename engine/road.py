"""Road profiles: ISO 8608 random roughness, teaching shapes and CSV files — the public names in one place.

* :mod:`engine.road_profile` — :class:`RoadProfile` (one or several profiles on one uniform grid;
  ``x`` in m along the road, ``x = 0`` at the bridge's left end, heights in m upward positive) and
  the grid rule shared by every generator;
* :mod:`engine.iso8608` — the ISO 8608 roughness classes and random profiles (the spectrum, the
  random draws, the tyre-patch moving average), evaluated by :mod:`engine.bluestein`;
* :mod:`engine.road_shapes` — a smooth road, a bump and a ramp;
* :mod:`engine.road_csv` — a measured profile from a CSV file.
"""

from __future__ import annotations

from .iso8608 import N0, ROUGHNESS_CLASSES, RoughnessClass, iso8608_profiles, roughness_class
from .road_csv import load_profile_csv
from .road_profile import RoadProfile
from .road_shapes import bump_profile, check_shape_on_path, ramp_profile, smooth_profile

__all__ = [
    "ROUGHNESS_CLASSES",
    "check_shape_on_path",
    "N0",
    "RoughnessClass",
    "roughness_class",
    "RoadProfile",
    "iso8608_profiles",
    "smooth_profile",
    "bump_profile",
    "ramp_profile",
    "load_profile_csv",
]
