"""The critical speeds of the paper's cases, for the explorer's Lecture preset list.

The critical speed of a case (bridge, vehicle, road class) is the speed of the highest mean, over
100 random profiles of seed 1, of its main factor (:func:`explorer.panels.main_factor`: ``DAF`` on the
simply supported span, ``SDAF1`` on the continuous bridge) over the paper's speed grid
(:func:`engine.validation.paper_speeds`, km/h). They are computed once with the engine's published
study (:func:`engine.study_spec.paper_study`, about 15 s on two cores) and shipped in
:data:`CRITICAL_SPEEDS_FILE` — never at the explorer's start-up::

    python -m explorer.lecture_speeds            # rewrites assets/lecture/critical-speeds.toml

``tests/test_explorer_lecture.py`` recomputes one case over the grid speeds around its stored one.
"""

from __future__ import annotations

import datetime
import sys
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

CRITICAL_SPEEDS_FILE = Path(__file__).resolve().parent.parent / "assets" / "lecture" / "critical-speeds.toml"
COMMAND = "python -m explorer.lecture_speeds"
N_PROFILES = 100
SEED = 1
SPEEDS = "paper"


@dataclass(frozen=True)
class CriticalSpeed:
    """One case's critical speed: ``bridge`` and ``vehicle`` preset names, road ``roughness`` class, the
    ``factor`` maximised, ``speed_kmh`` (km/h, a speed of the paper's grid) and its ``speed_index`` in
    that grid, and the factor's ``mean`` and sample ``std`` over the profiles there."""

    bridge: str
    vehicle: str
    roughness: str
    factor: str
    speed_kmh: float
    speed_index: int
    mean: float
    std: float


def main_factor_of(bridge_name: str) -> str:
    """The main factor of a preset bridge: ``SDAF1`` on a continuous one, else ``DAF``
    (as :func:`explorer.panels.main_factor` for a run)."""
    from engine.presets import load_bridge

    return "SDAF1" if load_bridge(bridge_name).is_continuous else "DAF"


def compute(progress=None) -> list[CriticalSpeed]:
    """Run the paper's study (100 profiles, seed 1, the paper's grid) and return every case's critical speed."""
    from engine.study_spec import paper_study, run_study

    spec = paper_study(n_profiles=N_PROFILES, speeds_kmh=SPEEDS, seed=SEED)
    study = run_study(spec, progress=progress)
    out = []
    for (bridge, vehicle, roughness), result in study.sweeps.items():
        factor = main_factor_of(bridge)
        crit = result.critical(factor)
        out.append(CriticalSpeed(bridge, vehicle, roughness, factor, crit.speed_kmh, crit.index, crit.mean, crit.std))
    return out


def to_toml(cases: list[CriticalSpeed], date: str) -> str:
    """The shipped file's text: how it was produced, then one ``[[case]]`` table per case (floats as
    Python's shortest exact repr, so that they read back bit-identical)."""
    lines = ["# Critical speeds of the paper's cases for the explorer's Lecture preset list.",
             f"# Produced by `{COMMAND}` (explorer/lecture_speeds.py): the engine's paper study,",
             f"# engine.study_spec.paper_study(n_profiles={N_PROFILES}, speeds_kmh={SPEEDS!r}, seed={SEED}); per case the",
             "# speed of the highest mean of its main factor (DAF on one span, SDAF1 on a continuous bridge).",
             "# Do not edit by hand: rerun the command.", "",
             "[produced]", f'command = "{COMMAND}"', f"profiles = {N_PROFILES}", f"seed = {SEED}",
             f'speeds = "{SPEEDS}"', f'date = "{date}"', ""]
    for c in cases:
        lines += ["[[case]]", f'bridge = "{c.bridge}"', f'vehicle = "{c.vehicle}"', f'roughness = "{c.roughness}"',
                  f'factor = "{c.factor}"', f"speed_kmh = {c.speed_kmh!r}", f"speed_index = {c.speed_index}",
                  f"mean = {c.mean!r}", f"std = {c.std!r}", ""]
    return "\n".join(lines)


@lru_cache(maxsize=1)
def load(path: Path = CRITICAL_SPEEDS_FILE) -> tuple[dict, tuple[CriticalSpeed, ...]]:
    """``(produced, cases)`` read from the shipped file (``produced``: its command, profiles, seed, speeds, date)."""
    from engine.presets import read_toml

    data = read_toml("critical speeds", Path(path))
    return data["produced"], tuple(CriticalSpeed(**case) for case in data["case"])


def critical_speed(bridge: str, vehicle: str, roughness: str) -> CriticalSpeed:
    """The shipped critical speed of one of the paper's cases (``KeyError`` if it is not one)."""
    for case in load()[1]:
        if (case.bridge, case.vehicle, case.roughness) == (bridge, vehicle, roughness):
            return case
    raise KeyError((bridge, vehicle, roughness))


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    target = Path(argv[0]) if argv else CRITICAL_SPEEDS_FILE
    cases = compute()
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(to_toml(cases, datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d")),
                      encoding="utf-8")
    for c in cases:
        print(f"{c.bridge}, {c.vehicle}, class {c.roughness}: {c.factor} mean {c.mean:.4f} at {c.speed_kmh:g} km/h")
    print(f"written to {target}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
