"""The README's table "Accuracy of the default cut-off": factors with ``modes = "auto"`` (and two other
cut-offs) against all modes, for every profile of the published study's bridges and trucks, classes A
and B, at five speeds from 10 to 120 km/h.

    python docs/truncation_table.py [--profiles 100]

Prints a Markdown table: per bridge and truck, the largest |factor(cut-off) − factor(all modes)| over
every factor, profile, class and speed. tests/test_readme.py runs it and compares the table with the
README's (tests/test_modal.py checks the same on six profiles).
"""

from __future__ import annotations

import argparse

import numpy as np

from engine.bridge import build_bridge_model
from engine.factors import factor_values, static_envelope
from engine.integrators import wilson
from engine.modal import mode_count
from engine.presets import load_bridge, load_vehicle
from engine.road import iso8608_profiles
from engine.simulation import moment_envelope, path_extent

PAIRS = [("simply-supported-15", "2-axle"), ("simply-supported-15", "5-axle"),
         ("continuous-2x15", "2-axle"), ("continuous-2x15", "5-axle")]
SPEEDS_KMH = (10.0, 37.5, 65.0, 92.5, 120.0)
CUT_OFFS = ("auto", 3, 24)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--profiles", type=int, default=100)
    args = parser.parse_args()
    print("| bridge | truck | modes kept by auto | largest difference, auto | 3 modes | 24 modes | worst case (auto) |")
    print("|---|---|---:|---:|---:|---:|---|")
    for bridge, vehicle in PAIRS:
        model = build_bridge_model(load_bridge(bridge))
        veh = load_vehicle(vehicle)
        static = static_envelope(model, veh)
        worst = {cut: (0.0, "") for cut in CUT_OFFS}
        for roughness in ("A", "B"):
            for kmh in SPEEDS_KMH:
                speed = kmh / 3.6
                road = iso8608_profiles(roughness, *path_extent(model.length, veh, speed, 100.0, 0.002),
                                        n_profiles=args.profiles, seed=1)
                every = moment_envelope(model, veh, speed, road, 100.0, wilson(), "all")
                reference = factor_values(model, every.moment_max, every.moment_min, static)
                for cut in CUT_OFFS:
                    kept = moment_envelope(model, veh, speed, road, 100.0, wilson(), cut)
                    values = factor_values(model, kept.moment_max, kept.moment_min, static)
                    for name, ref in reference.items():
                        difference = float(np.max(np.abs(values[name] - ref)))
                        if difference > worst[cut][0]:
                            worst[cut] = (difference, f"{name}, class {roughness}, {kmh:g} km/h")
        kept = mode_count(model, "auto", 0.002)
        print(f"| {bridge} | {vehicle} | {kept} of {model.n_free} | {worst['auto'][0]:.1e} | {worst[3][0]:.1e} | "
              f"{worst[24][0]:.1e} | {worst['auto'][1]} |", flush=True)


if __name__ == "__main__":
    main()
