"""What the explorer reads off an event of several vehicles (:class:`engine.traffic.EventRun`) before it draws
anything: which vehicle each axle belongs to and the contact plot's labels, the lift-off events named by
vehicle, when playback starts and the home view. Pure functions of the run's arrays; the event's scene,
readout and controls are :mod:`explorer.event_view`'s.

Units: m, s.
"""

from __future__ import annotations

import numpy as np

from . import scene as geo

START_LEAD_M = 5.0       # m: playback starts when the first axle is this far from the deck's nearer end
FRAME_MARGIN_M = 5.0     # m: the home view frames the bridge and this much beyond its longest vehicle

def is_event(run) -> bool:
    """True for an :class:`engine.traffic.EventRun` (it has ``event``; a crossing has ``scenario``)."""
    return hasattr(run, "event")


def vehicle_of_axle(run) -> list[tuple[int, int]]:
    """For every axle of the event in order: ``(vehicle index k, axle index i within it)``, 0-based."""
    return [(k, i) for k, axles in enumerate(run.convoy.axle_ranges)
            for i in range(axles.stop - axles.start)]


def axle_labels(run) -> list[str]:
    """The contact plot's series names: ``"<vehicle k>.<axle i>"`` (1-based, vehicles in the file's order)."""
    return [f"{k + 1}.{i + 1}" for k, i in vehicle_of_axle(run)]


def name_events(run, events: list[dict]) -> list[dict]:
    """``events`` (:func:`explorer.panels.contact_events`, ``axle`` numbered over the whole event) with the
    vehicle each axle belongs to: ``vehicle`` (0-based index), ``vehicle_name`` and ``vehicle_axle`` (1-based)."""
    owner = vehicle_of_axle(run)
    out = []
    for e in events:
        k, i = owner[e["axle"] - 1]
        out.append({**e, "vehicle": k, "vehicle_name": run.event.vehicles[k].name, "vehicle_axle": i + 1})
    return out


def start_time(run) -> float:
    """When playback (and the history plots) start (s): :data:`START_LEAD_M` before the first axle of any
    vehicle reaches the deck (0 if one is already that close at t = 0)."""
    X, L = run.result.axle_positions, run.model.length
    near = np.any((X > -START_LEAD_M) & (X < L + START_LEAD_M), axis=1)
    k = int(np.argmax(near)) if near.any() else 0
    return float(run.result.time[k])


def home_view(run, **frame) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """Camera ``(position, look_at)`` (m) framing the bridge and the vehicles as they reach it: the view of
    :func:`explorer.scene.home_view` (``frame``: its ``aspect`` and ``visible``) over the deck widened by the
    longest vehicle and :data:`FRAME_MARGIN_M` at both ends."""
    margin = max(ev.vehicle.length for ev in run.event.vehicles) + FRAME_MARGIN_M
    (px, py, pz), (lx, ly, lz) = geo.home_view(run.model.length + 2 * margin, **frame)
    return (px - margin, py, pz), (lx - margin, ly, lz)
