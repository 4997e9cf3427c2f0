"""The viser scene of one session: builds the nodes for a run and moves them frame by frame.

Geometry comes from :mod:`explorer.scene` (pure functions); this module only owns handles. What a frame
moves is written through :mod:`explorer.scene_writes` (viser's messages without its setters' checks: a frame
is drawn some 300 times a second with 30 tabs), what changes rarely (colours, visibility) through viser's setters.
"""

from __future__ import annotations

import numpy as np
import trimesh

from engine.scenario import ScenarioRun

from . import scene as geo
from .scene_writes import set_array, set_position, set_value, set_wxyz

DECK_COLOUR = (178, 176, 170)
PIER_COLOUR = (128, 126, 122)
ROAD_COLOUR = (58, 58, 64)
GROUND_COLOUR = (118, 146, 96)
EMBANKMENT_COLOUR = (152, 138, 112)
WHEEL_COLOUR = (38, 38, 40)
LOST_COLOUR = (235, 25, 25)
BODY_COLOURS = ((222, 142, 40), (60, 130, 200), (120, 170, 90))
SPRING_COLOUR = (20, 20, 20)
MARKER_COLOUR = (25, 90, 200)


def road_grids(run: ScenarioRun) -> dict[str, np.ndarray]:
    """x (m) of the road strips: approach, deck and exit; fixed by the layout, vehicle and approach
    (not by the speed), so a new run of the same layout reuses the scene's meshes."""
    length = run.model.length
    if hasattr(run, "event"):      # an event (engine.traffic.EventRun): its vehicles' whole paths
        lo, hi = run.event.road_extent()
        return {"approach": geo.display_grid(min(lo, -1.0), 0.0), "deck": geo.display_grid(0.0, length),
                "exit": geo.display_grid(length, max(hi, length + 1.0))}
    vehicle = run.scenario.vehicle
    return {"approach": geo.display_grid(-run.scenario.approach - vehicle.length, 0.0),
            "deck": geo.display_grid(0.0, length),
            "exit": geo.display_grid(length, length + vehicle.length + 2.0)}


def shown_road_heights(run: ScenarioRun) -> np.ndarray:
    """The road heights (m, not exaggerated) at every cross-section of the road strips drawn."""
    x = np.concatenate(list(road_grids(run).values()))
    return np.interp(x, run.road.x, run.road.heights[0])


class SceneView:
    """Scene nodes of one session under the root ``/vbi``."""

    def __init__(self, scene) -> None:
        self.scene = scene
        self.run: ScenarioRun | None = None
        self.scale = geo.VerticalScale()
        self._handles: list = []
        self.piers: list = []
        self.markers: list = []
        self.wheels: list[tuple] = []
        self.bodies: list = []
        self.blocks: list = []
        self.axle_rods: list = []
        self.force_labels: list = []    # one label per axle: its tyre force in kN (explorer.scene.arrow_labels)
        self.lost: np.ndarray = np.zeros(0, dtype=bool)
        self.step = -1          # time step shown
        self.road_heights = np.zeros(1)   # the run's road heights at the strips' cross-sections (m)

    # -- building ---------------------------------------------------------------
    def _add(self, handle):
        self._handles.append(handle)
        if hasattr(handle, "cast_shadow"):   # no shadow pass: software WebGL (projectors, CI) stays fluid
            handle.cast_shadow = False
            handle.receive_shadow = False
        return handle

    def clear(self) -> None:
        for handle in reversed(self._handles):   # children before their parents
            handle.remove()
        self._handles, self.piers, self.markers, self.wheels, self.bodies = [], [], [], [], []
        self.blocks, self.axle_rods, self.force_labels = [], [], []

    def build(self, run: ScenarioRun, scale: geo.VerticalScale) -> None:
        """Create every node for ``run`` (replacing the previous run's nodes)."""
        self.clear()
        self.run, self.scale = run, scale
        model, road = run.model, run.road
        s = self.scene
        length = model.length
        grid = road_grids(run)
        x0, x1 = float(grid["approach"][0]), float(grid["exit"][-1])
        ground = trimesh.creation.box(extents=(x1 - x0 + 80, 160, 0.2))
        self._add(s.add_mesh_simple("/vbi/ground", ground.vertices, ground.faces, color=GROUND_COLOUR,
                                    position=(0.5 * (x0 + x1), 0.0, geo.GROUND_Z - 0.1)))
        for name, a, b in (("approach", x0, 0.0), ("exit", length, x1)):
            if b - a > 0.2:
                bank = trimesh.creation.box(extents=(b - a, geo.DECK_WIDTH, -geo.ROAD_LAYER - geo.GROUND_Z))
                self._add(s.add_mesh_simple(f"/vbi/embankment/{name}", bank.vertices, bank.faces,
                                            color=EMBANKMENT_COLOUR,
                                            position=(0.5 * (a + b), 0.0, 0.5 * (geo.GROUND_Z - geo.ROAD_LAYER))))
        for i, (centre, dims) in enumerate(geo.pier_boxes(model)):
            box = trimesh.creation.box(extents=dims)
            self.piers.append(self._add(s.add_mesh_simple(f"/vbi/bridge/pier/{i}", box.vertices, box.faces,
                                                          color=PIER_COLOUR, position=tuple(centre))))
        for name, x in geo.section_markers(model):
            self.markers.append(self._add(s.add_label(f"/vbi/bridge/marker/{name}", name,
                                                      position=(x, -geo.DECK_WIDTH / 2, 1.2),
                                                      anchor="bottom-center", font_screen_scale=1.3)))
            tick = np.array([[[x, -geo.DECK_WIDTH / 2 - 0.05, -geo.ROAD_LAYER - geo.DECK_DEPTH],
                              [x, -geo.DECK_WIDTH / 2 - 0.05, 1.1]]])
            self._add(s.add_line_segments(f"/vbi/bridge/tick/{name}", tick, MARKER_COLOUR, thickness=0.06))
        n_nodes = model.n_nodes
        self.deck = self._add(s.add_mesh_simple(
            "/vbi/bridge/deck", geo.deck_vertices(model.x_nodes, np.zeros(n_nodes), scale),
            geo.deck_faces(n_nodes), color=DECK_COLOUR, flat_shading=True, side="double"))
        self.grid = grid
        self.roads = {}
        for name, x in self.grid.items():
            z = geo.surface_height(x, road.x, road.heights[0], model.x_nodes, np.zeros(n_nodes), scale)
            self.roads[name] = self._add(s.add_mesh_simple(
                f"/vbi/road/{name}", geo.strip_vertices(x, z), geo.strip_faces(len(x)), color=ROAD_COLOUR,
                side="double", receive_shadow=False))
        self._build_trucks(run)

    def _build_trucks(self, run) -> None:
        self._build_truck(run.scenario.vehicle)

    def _build_truck(self, vehicle, prefix: str = "/vbi/truck", lift_path: str = "/vbi/road/lift_off") -> None:
        """The nodes of one truck under ``prefix`` (its lift-off markers at ``lift_path``)."""
        s = self.scene
        wheel = geo.wheel_mesh()
        rod = trimesh.creation.cylinder(radius=0.07, height=geo.TRACK, sections=10)
        rod.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
        for i in range(vehicle.n_axles):   # one frame per axle moves its two wheels and its rod together
            self.axle_rods.append(self._add(s.add_frame(f"{prefix}/axle/{i}", show_axes=False)))
            pair = tuple(self._add(s.add_mesh_simple(f"{prefix}/axle/{i}/wheel_{side}", wheel.vertices,
                                                     wheel.faces, color=WHEEL_COLOUR, position=(0.0, y, 0.0)))
                         for side, y in (("left", geo.TRACK / 2), ("right", -geo.TRACK / 2)))
            self.wheels.append(pair)
            self._add(s.add_mesh_simple(f"{prefix}/axle/{i}/rod", rod.vertices, rod.faces, color=(90, 90, 90)))
        for b, (front, rear) in enumerate(geo.body_extents(vehicle)):
            box = geo.body_mesh(rear - front)
            self.bodies.append(self._add(s.add_mesh_simple(f"{prefix}/body/{b}", box.vertices, box.faces,
                                                           color=BODY_COLOURS[b % len(BODY_COLOURS)])))
        for i, axle in enumerate(vehicle.axles):
            if axle.body is None:   # a mass on its tyre (sprung mass) or a pure force
                box = trimesh.creation.box(extents=(1.2, geo.BODY_WIDTH, 0.8))
                self.blocks.append((i, self._add(s.add_mesh_simple(f"{prefix}/block/{i}", box.vertices,
                                                                   box.faces, color=BODY_COLOURS[0]))))
        self.springs = self._add(s.add_line_segments(f"{prefix}/springs", np.zeros((1, 2, 3)), SPRING_COLOUR,
                                                     thickness=0.04))
        self.arrows = self._add(s.add_line_segments(f"{prefix}/arrows", np.zeros((1, 2, 3)), (30, 120, 230),
                                                    thickness=0.09))
        self.gaps = self._add(s.add_line_segments(f"{prefix}/gaps", np.zeros((1, 2, 3)), geo.LIFT_START_COLOUR,
                                                  thickness=0.05, visible=False))
        self.lift_marks = self._add(s.add_line_segments(lift_path, np.zeros((1, 2, 3)),
                                                        geo.LIFT_START_COLOUR, thickness=0.08, visible=False))
        self.events: list[dict] = []
        self.force_labels = [self._add(s.add_label(f"{prefix}/force/{i}", "", position=(0.0, 0.0, 0.0),
                                                   anchor="bottom-center", font_screen_scale=1.0))
                             for i in range(vehicle.n_axles)]
        self.lost = np.zeros(vehicle.n_axles, dtype=bool)

    def set_events(self, events: list[dict]) -> None:
        """Mark on the road where each lift-off of ``events`` (:func:`explorer.panels.contact_events`)
        starts and ends (drawn with the surface at every frame)."""
        self.events = list(events)
        self.lift_marks.visible = bool(self.events)

    def set_scale(self, scale: geo.VerticalScale) -> None:
        """Change the exaggeration (the static road strips are recomputed; the rest at the next frame)."""
        self.scale = scale
        if self.run is None:
            return
        run = self.run
        for name in ("approach", "exit"):
            x = self.grid[name]
            z = geo.surface_height(x, run.road.x, run.road.heights[0], run.model.x_nodes,
                                   np.zeros(run.model.n_nodes), scale)
            self.roads[name].vertices = geo.strip_vertices(x, z)

    # -- one frame --------------------------------------------------------------
    def frame(self, k: int) -> geo.TruckPose:
        """Move every node to time step ``k`` of the current run; returns the truck pose shown."""
        run, scale = self.run, self.scale
        res, model, vehicle = run.result, run.model, run.scenario.vehicle
        w = self.frame_deck(k)
        axle_x = res.axle_positions[k]
        surface = geo.surface_height(axle_x, run.road.x, run.road.heights[0], model.x_nodes, w, scale)
        pose = geo.truck_pose(vehicle, axle_x, surface, res.contact_forces[0, k], res.vehicle_displacements[0, k],
                              scale, res.compression[0, k])
        self.frame_truck(pose, vehicle, w)
        self.step = k           # last: a reader that sees the step sees every node of it
        return pose

    def frame_deck(self, k: int) -> np.ndarray:
        """Deflect the deck and its road strip to time step ``k``; returns the nodal deflections (m)."""
        run, scale, model = self.run, self.scale, self.run.model
        w = run.result.deflection[0, k]
        set_array(self.deck, "vertices", geo.deck_vertices(model.x_nodes, w, scale))
        x = self.grid["deck"]
        set_array(self.roads["deck"], "vertices", geo.strip_vertices(
            x, geo.surface_height(x, run.road.x, run.road.heights[0], model.x_nodes, w, scale)))
        return w

    def frame_truck(self, pose: geo.TruckPose, vehicle, w: np.ndarray) -> None:
        """Move this view's truck nodes to ``pose`` (``w``: the deck's nodal deflections, m, for the
        lift-off markers on the surface)."""
        run, scale, model = self.run, self.scale, self.run.model
        for i, (left, right) in enumerate(self.wheels):
            axle = self.axle_rods[i]
            set_position(axle, pose.wheel_centre[i])
            set_value(axle, "scale", (1.0, 1.0, float(pose.wheel_squash[i])))   # the tyre's true-scale compression
            if pose.lost_contact[i] != self.lost[i]:
                colour = LOST_COLOUR if pose.lost_contact[i] else WHEEL_COLOUR
                left.color = right.color = colour
        self.lost = pose.lost_contact.copy()
        for b, handle in enumerate(self.bodies):
            set_position(handle, pose.body_centre[b])
            set_wxyz(handle, geo.pitch_quaternion(pose.body_pitch[b]))
        for i, handle in self.blocks:
            set_position(handle, (pose.wheel_centre[i][0], 0.0, pose.attach[i][2] + 0.4))
        springs = geo.spring_segments(pose, vehicle)
        if len(springs):
            set_array(self.springs, "points", springs)
        segs, cols = geo.arrow_segments(pose)
        set_array(self.arrows, "points", segs)
        set_array(self.arrows, "colors", cols)
        gaps = geo.gap_segments(pose)
        if len(gaps):
            set_array(self.gaps, "points", gaps)
        if self.gaps.visible != bool(len(gaps)):
            self.gaps.visible = bool(len(gaps))
        if self.events:
            xs = np.array([e["x_start"] for e in self.events] + [e["x_end"] for e in self.events])
            marks, colours = geo.lift_off_marks(self.events, geo.surface_height(
                xs, run.road.x, run.road.heights[0], model.x_nodes, w, scale))
            set_array(self.lift_marks, "points", marks)
            set_array(self.lift_marks, "colors", colours)
        positions, texts = geo.arrow_labels(pose)
        for handle, position, text in zip(self.force_labels, positions, texts):
            set_position(handle, position)
            set_value(handle, "text", text)      # a text message only when the shown value changes
