"""``vbi explore --scenario``: the explorer showing an event of several vehicles (:class:`engine.traffic.EventRun`).

The event is run once when the server starts (its scenario file fixes everything); every tab shows that
run. What differs from a single crossing lives here:

* :class:`EventSceneView` — the deck and road as for a crossing, and one truck per vehicle (nodes under
  ``/vbi/trucks/<k>``), each at its own axle positions and facing its direction of travel;
* :func:`install` — the run swapped into a tab (scene, plots, readout, playback, lift-off list);
* :func:`readout_markdown` — the event's factors, its static reference and every vehicle's name,
  direction, speed and minimum contact force per axle;
* :func:`lock_controls` — the single-crossing controls the scenario file sets are disabled, with a note.

Units: m, s, N (kN in the panel), km/h for speeds.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from engine.errors import InputError

from . import scene as geo
from .event_labels import (FRAME_MARGIN_M, START_LEAD_M, axle_labels, home_view, is_event,  # noqa: F401 (the event's API)
                           name_events, start_time, vehicle_of_axle)
from .panels import codes_markdown, shear_markdown, show_road_warning
from .scene_view import SceneView, shown_road_heights

SET_BY_FILE = ("the scenario file sets the vehicles, speeds, bridge, road and tyre contact; for single "
               "crossings start `vbi explore` without `--scenario`")


class EventSceneView(SceneView):
    """The scene of an event: :class:`SceneView`'s deck, road and piers, and one truck (a
    :class:`SceneView` holding only truck nodes, in :attr:`trucks`) per vehicle."""

    def __init__(self, scene) -> None:
        super().__init__(scene)
        self.trucks: list[SceneView] = []
        self.poses: list[geo.TruckPose] = []

    def clear(self) -> None:
        for truck in self.trucks:
            truck.clear()
        self.trucks = []
        super().clear()

    def _build_trucks(self, run) -> None:
        for k, ev in enumerate(run.event.vehicles):
            truck = SceneView(self.scene)
            truck.run, truck.scale = run, self.scale
            truck._build_truck(ev.vehicle, f"/vbi/trucks/{k}", f"/vbi/trucks/{k}/lift_off")
            self.trucks.append(truck)

    def set_events(self, events: list[dict]) -> None:
        """Each vehicle's losses of contact (:func:`name_events`) marked on the road by its own truck's markers."""
        self.events = list(events)
        for k, truck in enumerate(self.trucks):
            truck.set_events([e for e in events if e["vehicle"] == k])

    def set_scale(self, scale: geo.VerticalScale) -> None:
        super().set_scale(scale)
        for truck in self.trucks:
            truck.scale = scale

    def frame(self, k: int) -> geo.TruckPose:
        """Move the deck and every truck to time step ``k``; returns the first vehicle's pose (all in :attr:`poses`)."""
        run, scale = self.run, self.scale
        res, model, convoy = run.result, run.model, run.convoy
        w = self.frame_deck(k)
        axle_x = res.axle_positions[k]
        surface = geo.surface_height(axle_x, run.road.x, run.road.heights[0], model.x_nodes, w, scale)
        poses = []
        for truck, ev, axles, dofs in zip(self.trucks, run.event.vehicles, convoy.axle_ranges, convoy.dof_ranges):
            pose = geo.truck_pose(ev.vehicle, axle_x[axles], surface[axles], res.contact_forces[0, k, axles],
                                  res.vehicle_displacements[0, k, dofs], scale, res.compression[0, k, axles],
                                  direction=ev.sign)
            truck.run, truck.scale = run, scale
            truck.frame_truck(pose, ev.vehicle, w)
            poses.append(pose)
        self.poses = poses
        self.step = k           # last: a reader that sees the step sees every node of it
        return poses[0]


def readout_markdown(run) -> str:
    """The Results readout of an event: its factors, the static reference they divide by, the maxima, each
    vehicle (name, direction, speed in km/h, acceleration, minimum contact force per axle in kN), the
    design codes' allowances and the shear next to the supports."""
    ev, f = run.event, run.factors
    rows = " | ".join(f"**{name}** {float(v[0]):.3f}" for name, v in f.values.items())
    reference = ("one truck's crawl (static axle loads rolled across the bridge)" if ev.single else
                 "every vehicle's static axle loads along the event's own trajectory")
    lines = [f"**Event** {ev.name}: {len(ev.vehicles)} vehicles on {ev.bridge.name}, road {run.road.label}"
             f" — {run.result.n_steps} steps, {run.elapsed_s:.1f} s",
             f"Factors: {rows}", f"Static reference: {reference}",
             f"Max sagging {float(f.max_total_sagging[0]) / 1e3:.1f} kN·m at x = {float(f.max_total_sagging_x[0]):.2f} m"]
    if ev.bridge.is_continuous:
        lines.append(f"Max hogging {float(f.max_total_hogging[0]) / 1e3:.1f} kN·m at "
                     f"x = {float(f.max_total_hogging_x[0]):.2f} m")
    lowest = f.min_contact_force[0]
    for k, (v, axles) in enumerate(zip(ev.vehicles, run.convoy.axle_ranges)):
        accel = (f", accelerating at {v.acceleration:g} m/s²" if v.acceleration > 0 else
                 f", braking at {-v.acceleration:g} m/s²" if v.acceleration < 0 else "")
        forces = ", ".join(f"{x / 1e3:.0f}" for x in lowest[axles])
        flag = " — **LOSS OF CONTACT**" if np.any(lowest[axles] <= 0) else ""
        lines.append(f"Vehicle {k + 1} **{v.name}** ({v.vehicle.name}): {v.direction}, {v.speed_kmh:.0f} km/h{accel}; "
                     f"min contact force per axle (kN): {forces}{flag}")
    lines += codes_markdown(run)
    lines += shear_markdown(run)
    return "\n\n".join(lines)


def install(session, run) -> None:
    """Swap the event ``run`` into ``session``'s scene and panel (the streaming thread, inside ``atomic``)."""
    heights = shown_road_heights(run)
    scale = session.view.scale
    road = geo.default_road_scale(heights, run.event.road.kind == "iso8608" and run.road.label != "smooth",
                                  session.panels.road_scale.max)
    if road != scale.road:
        scale = geo.VerticalScale(deck=scale.deck, road=road)
        session.panels.road_scale.value = road
    session.view.road_heights = heights
    session.view.build(run, scale)
    show_road_warning(session)
    session.run, session.run_settings = run, None
    session.panels.build_plots(run)
    res = run.result
    session.playback.duration = float(res.time[-1])
    session.playback.start = start_time(run)
    session.playback.place(session.playback.start)
    session.panels.time.max = round(float(res.time[-1]), 2)
    session.panels.readout.content = readout_markdown(run)
    session._events = session.panels.show_events(run)
    session.view.set_events(list(session._events.values()))


def locked_controls(panels) -> tuple:
    """The single-crossing controls that would contradict an event: the scenario's, compare mode, the
    speed sweep and the plots' front-axle x axis and approach window (one front axle per vehicle)."""
    return (panels.preset, panels.speed, panels.road, panels.bump, panels.layout, panels.spans, panels.vehicle,
            panels.contact, panels.seed, panels.seed_set, panels.new_profile, panels.compare, panels.x_axis, panels.show_approach,
            panels.sweep_run, panels.sweep_from, panels.sweep_to, panels.sweep_step, panels.sweep_profiles,
            panels.sweep_load)


def lock_controls(panels, run) -> None:
    """Disable and hide :func:`locked_controls` (the scenario file sets what they would) and say so in the
    Scenario folder."""
    for handle in locked_controls(panels):
        handle.disabled = True
        handle.visible = False
    panels.event_note.content = f"**Event `{run.event.name}`**: {SET_BY_FILE}."


def refuse(what: str = "this control") -> None:
    """A single-crossing change asked for in event mode: :class:`InputError` saying the file sets it."""
    raise InputError(f"{what}: {SET_BY_FILE}")


def save_recording(folder: Path | None, run) -> Path:
    """Write the event shown to a new ``.rrd`` in ``folder`` (named after the event and the local time, never
    overwriting); returns its path."""
    from .recording import save_event_recording

    if folder is None:
        raise InputError("recording: the explorer was started without an output folder")
    stem = "".join(c if c.isalnum() or c in "._+-" else "-" for c in f"{run.event.name}_{time.strftime('%Y%m%d-%H%M%S')}")
    folder.mkdir(parents=True, exist_ok=True)
    path, k = folder / f"{stem}.rrd", 1
    while path.exists():
        k += 1
        path = folder / f"{stem}_{k}.rrd"
    save_event_recording(run, path)
    return path
