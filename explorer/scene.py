"""Geometry of the explorer's 3D scene: pure functions from engine arrays to vertices.

Scene frame: ``x`` along the road (m, x = 0 at the bridge's left end, as in the engine),
``y`` across the deck (m), ``z`` up (m). At rest the road surface is at ``z = 0``.

Vertical scales (every displayed vertical motion is one of these):

* deck deflection ``w`` (m, upward positive) × ``scale.deck`` (the "deflection
  exaggeration" control);
* road profile heights ``r`` (m, upward positive) × ``scale.road`` (the "road
  exaggeration" control) — the road is rougher (±3 cm on class B) than the deck deflects
  (about 1 mm), so one factor cannot show both;
* displayed road surface ``z_s(x) = scale.road·r(x) + scale.deck·w(x)`` (``w = 0`` off the deck);
* tyres at true scale: a wheel's bottom rests on ``z_s`` and its tyre is squashed by the
  tyre compression ``F/K_t`` (m), ``F`` the total tyre force (N, compression positive);
* suspension strokes ``(y_body + lever·θ) − y_axle`` (m) × ``scale.road``, so a body rides
  the displayed road and bounces/pitches with the computed vehicle DOFs.

Nothing here imports viser: every function returns numpy arrays (or trimesh meshes).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import trimesh

from engine.bridge import BridgeModel
from engine.vehicle import Vehicle

DECK_WIDTH = 9.0          # m
DECK_DEPTH = 1.2          # m, box section below the deck top
ROAD_WIDTH = 7.0          # m
ROAD_LAYER = 0.25         # m, road surface above the deck top at rest
GROUND_Z = -7.0           # m, top of the ground under the bridge
PIER_SIZE = (1.2, 6.0)    # m, along x and across y
WHEEL_RADIUS = 0.5        # m
WHEEL_WIDTH = 0.35        # m
TRACK = 2.0               # m, distance between the left and right wheels of an axle
BODY_WIDTH = 2.5          # m
BODY_HEIGHT = 1.6         # m
SUSPENSION_LENGTH = 0.95  # m, from the hub to the body floor at rest (0.45 m above the wheel tops)
ARROW_M_PER_N = 1.0 / 100e3   # m of arrow per N of tyre force (1 m per 100 kN)
DISPLAY_STEP = 0.1        # m, spacing of the road strip's cross-sections


DEFAULT_ROAD_SCALE = 10.0     # road exaggeration of smooth and bump roads (a bump rises, it cannot dig in)
ROAD_CLEARANCE = 0.2 * ROAD_LAYER   # m of the road layer a default exaggeration keeps above the deck's top


def road_depth(heights: np.ndarray) -> float:
    """How far (m, ≥ 0) the lowest of the road ``heights`` shown (m, upward) lies below the rest level."""
    return max(0.0, -float(np.min(heights)))


def max_road_scale(heights: np.ndarray, limit: float) -> float:
    """The largest whole road exaggeration in ``[1, limit]`` that keeps the lowest exaggerated road height
    at least :data:`ROAD_CLEARANCE` above the deck's top (``-ROAD_LAYER``); 1 when none does."""
    depth = road_depth(heights)
    if depth == 0.0:
        return float(limit)
    return float(min(limit, max(1.0, np.floor((ROAD_LAYER - ROAD_CLEARANCE) / depth))))


def default_road_scale(heights: np.ndarray, random_road: bool, limit: float) -> float:
    """The road exaggeration a roughness class starts with: for a random (ISO 8608) road the largest that
    keeps the road shown above the deck (:func:`max_road_scale`, at most ``limit``), so a class A road
    is exaggerated more than a class E one; :data:`DEFAULT_ROAD_SCALE` for smooth and bump roads."""
    return max_road_scale(heights, limit) if random_road else DEFAULT_ROAD_SCALE


def road_warning(heights: np.ndarray, road_scale: float, limit: float) -> str:
    """The panel's warning when ``road_scale`` draws the road's lowest point (``heights`` shown, m) below
    the deck's top — the road would dig into the deck (and the embankments) — else ``""``."""
    depth = road_depth(heights)
    if road_scale * depth <= ROAD_LAYER:
        return ""
    return (f"**Warning**: at {road_scale:g}× the road's lowest point ({-depth * 1e3:.0f} mm, drawn at "
            f"{-road_scale * depth:.2f} m) lies below the deck's top ({-ROAD_LAYER:g} m): the road goes into "
            f"the deck. {max_road_scale(heights, limit):g}× or less keeps it above.")


@dataclass(frozen=True)
class VerticalScale:
    """Exaggeration factors (dimensionless, ≥ 1) of deck deflections and road heights."""

    deck: float = 1000.0
    road: float = 10.0


# ---------------------------------------------------------------------------
# deck, piers, markers, road
# ---------------------------------------------------------------------------
def deck_faces(n_nodes: int) -> np.ndarray:
    """Triangles (n, 3) of the deck box: 4 vertices per node (see :func:`deck_vertices`), closed ends."""
    faces = []
    for i in range(n_nodes - 1):
        a, b = 4 * i, 4 * (i + 1)
        for k in range(4):  # four long faces: top, right side, bottom, left side
            p, q = a + k, a + (k + 1) % 4
            r, s = b + (k + 1) % 4, b + k
            faces += [(p, s, r), (p, r, q)]
    last = 4 * (n_nodes - 1)
    faces += [(0, 1, 2), (0, 2, 3), (last, last + 2, last + 1), (last, last + 3, last + 2)]
    return np.asarray(faces, dtype=np.uint32)[:, ::-1].copy()   # outward normals


def deck_vertices(x_nodes: np.ndarray, deflection: np.ndarray, scale: VerticalScale) -> np.ndarray:
    """Vertices (4·n_nodes, 3) of the deck box, m.

    Per node ``i`` (at ``x_nodes[i]`` m, nodal deflection ``deflection[i]`` m upward positive):
    top-left, top-right, bottom-right, bottom-left corners; the top is at
    ``-ROAD_LAYER + scale.deck·deflection[i]``.
    """
    x = np.asarray(x_nodes, dtype=float)
    top = -ROAD_LAYER + scale.deck * np.asarray(deflection, dtype=float)
    half = DECK_WIDTH / 2
    corners = np.array([[half, 0.0], [-half, 0.0], [-half, -DECK_DEPTH], [half, -DECK_DEPTH]])
    out = np.empty((len(x), 4, 3))
    out[:, :, 0] = x[:, None]
    out[:, :, 1] = corners[None, :, 0]
    out[:, :, 2] = top[:, None] + corners[None, :, 1]
    return out.reshape(-1, 3)


def pier_boxes(model: BridgeModel) -> list[tuple[np.ndarray, np.ndarray]]:
    """One box per support, ``(centre, dimensions)`` in m, from the ground to the deck's underside."""
    top = -ROAD_LAYER - DECK_DEPTH
    height = top - GROUND_Z
    return [(np.array([float(model.x_nodes[n]), 0.0, GROUND_Z + height / 2]),
             np.array([PIER_SIZE[0], PIER_SIZE[1], height])) for n in model.support_nodes]


def section_markers(model: BridgeModel) -> list[tuple[str, float]]:
    """``(name, x)`` of the reference sections (``C1``, ``B1``, ``C2`` …), x in m, left to right."""
    return sorted(((s.name, float(s.x)) for s in model.sections), key=lambda item: item[1])


def deck_deflection_at(x: np.ndarray, x_nodes: np.ndarray, deflection: np.ndarray) -> np.ndarray:
    """Deck deflection (m, upward) at ``x`` by linear interpolation of the nodes; 0 off the deck."""
    x = np.asarray(x, dtype=float)
    w = np.interp(x, x_nodes, deflection)
    return np.where((x >= x_nodes[0]) & (x <= x_nodes[-1]), w, 0.0)


def surface_height(x: np.ndarray, road_x: np.ndarray, road_heights: np.ndarray, x_nodes: np.ndarray,
                   deflection: np.ndarray, scale: VerticalScale) -> np.ndarray:
    """Displayed road surface ``z_s`` (m) at ``x`` (m): ``scale.road·r(x) + scale.deck·w(x)``."""
    r = np.interp(x, road_x, road_heights)
    return scale.road * r + scale.deck * deck_deflection_at(x, x_nodes, deflection)


HOME_ASPECT = 610 / 900      # the scene's canvas between the docked panels of a 1400 × 900 window (width / height)
HOME_MARGIN_M = 4.0          # road shown beyond each end of the deck (m)
HOME_EDGE_NDC = 0.08         # room kept at the canvas's left and right edges (normalised device coordinates)
HOME_ELEVATION = np.radians(20.0)   # the home view looks down at the deck at this angle
VIEW_FOV = np.radians(75.0)  # the viewer's vertical field of view


def home_view(length: float, aspect: float = HOME_ASPECT,
              visible: float = 1.0) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """Camera ``(position, look_at)`` (m, z up) that shows a bridge of ``length`` m whole, with
    :data:`HOME_MARGIN_M` of road beyond each end, in a canvas of ``aspect`` (width / height) — in its
    left ``visible`` fraction (1: the whole canvas, which the explorer's docked panels leave free).
    From the front (negative y), :data:`HOME_ELEVATION` above the deck, at the distance at which the
    deck and its margins fill that part less :data:`HOME_EDGE_NDC` at each side (a pinhole camera with
    the viewer's 75° vertical field of view; ``tests/test_explorer_scene.py``)."""
    f = 1.0 / np.tan(VIEW_FOV / 2)
    span = length + 2 * HOME_MARGIN_M
    width_ndc = 2 * visible - 2 * HOME_EDGE_NDC          # from -1 + edge to 2 visible - 1 - edge
    depth = f * span / (width_ndc * aspect)
    x_look = -HOME_MARGIN_M + (1 - HOME_EDGE_NDC) * span / width_ndc
    z_look = -1.5
    position = (x_look, -depth * np.cos(HOME_ELEVATION), z_look + depth * np.sin(HOME_ELEVATION))
    return tuple(float(v) for v in position), (float(x_look), 0.0, z_look)


def display_grid(x_start: float, x_end: float, step: float = DISPLAY_STEP) -> np.ndarray:
    """Cross-section positions (m) of a road strip from ``x_start`` to ``x_end`` inclusive."""
    n = max(2, int(np.ceil((x_end - x_start) / step - 1e-9)) + 1)
    return np.linspace(x_start, x_end, n)


def strip_faces(n: int) -> np.ndarray:
    """Triangles of a strip with ``n`` cross-sections of 2 vertices (left, right), facing up."""
    i = np.arange(n - 1)
    a, b, c, d = 2 * i, 2 * i + 1, 2 * i + 2, 2 * i + 3
    return np.concatenate([np.stack([a, b, c], 1), np.stack([b, d, c], 1)]).astype(np.uint32)


def strip_vertices(x: np.ndarray, z: np.ndarray, width: float = ROAD_WIDTH) -> np.ndarray:
    """Vertices (2·len(x), 3) of a flat strip of ``width`` m across y at heights ``z`` (m)."""
    out = np.empty((len(x), 2, 3))
    out[:, :, 0] = np.asarray(x)[:, None]
    out[:, 0, 1], out[:, 1, 1] = width / 2, -width / 2
    out[:, :, 2] = np.asarray(z)[:, None]
    return out.reshape(-1, 3)


# ---------------------------------------------------------------------------
# trucks
# ---------------------------------------------------------------------------
def wheel_mesh() -> trimesh.Trimesh:
    """A wheel centred at the origin, axis along y (radius :data:`WHEEL_RADIUS`, width :data:`WHEEL_WIDTH`)."""
    mesh = trimesh.creation.cylinder(radius=WHEEL_RADIUS, height=WHEEL_WIDTH, sections=28)
    mesh.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    return mesh


def body_extents(vehicle: Vehicle) -> list[tuple[float, float]]:
    """Per body ``(front, rear)`` offsets (m behind the front axle) of its box, 1 m beyond its axles."""
    out = []
    for b in range(len(vehicle.bodies)):
        offsets = [a.offset for a in vehicle.axles if a.body == b]
        out.append((min(offsets) - 1.2, max(offsets) + 1.0))
    return out


def body_mesh(length: float) -> trimesh.Trimesh:
    """A body box of ``length`` m centred at the origin (floor at ``z = -BODY_HEIGHT/2``)."""
    return trimesh.creation.box(extents=(length, BODY_WIDTH, BODY_HEIGHT))


@dataclass
class TruckPose:
    """Where every part of the truck is at one instant (m, rad; see the module docstring).

    Attributes
    ----------
    contact : (n_axles, 3) contact points on the displayed surface (y = 0).
    wheel_centre : (n_axles, 3) wheel centres (y = 0; the two wheels of an axle sit at ±TRACK/2).
    wheel_squash : (n_axles,) vertical scale of the wheel mesh, ``(2R − max(δ, 0)) / 2R``.
    tyre_compression : (n_axles,) ``F/K_t`` (m, true scale; 0 for a moving force).
    lost_contact : (n_axles,) bool, total tyre force ≤ 0.
    body_centre : (n_bodies, 3); body_pitch : (n_bodies,) rad, positive when the front rises.
    attach : (n_axles, 3) points under the bodies where the suspension springs end
        (for an axle without body: the top of its block).
    forces : (n_axles,) total tyre forces (N).
    """

    contact: np.ndarray
    wheel_centre: np.ndarray
    wheel_squash: np.ndarray
    tyre_compression: np.ndarray
    lost_contact: np.ndarray
    body_centre: np.ndarray
    body_pitch: np.ndarray
    attach: np.ndarray
    forces: np.ndarray


def truck_pose(vehicle: Vehicle, axle_x: np.ndarray, surface_z: np.ndarray, forces: np.ndarray,
               dofs: np.ndarray, scale: VerticalScale, compression: np.ndarray | None = None,
               direction: float = 1.0) -> TruckPose:
    """Pose of the truck from one time step of the engine's arrays.

    Parameters
    ----------
    vehicle : the vehicle.
    axle_x : (n_axles,) axle positions (m), ``RunResult.axle_positions[k]``.
    surface_z : (n_axles,) displayed surface under each axle (m), :func:`surface_height`.
    forces : (n_axles,) total tyre forces (N, compression positive), ``RunResult.contact_forces[p, k]``.
    dofs : (n_vehicle_dofs,) vehicle DOFs (m, rad; bodies' bounce and pitch, then axles),
        ``RunResult.vehicle_displacements[p, k]``.
    scale : vertical exaggeration; suspension strokes are multiplied by ``scale.road``.
    compression : (n_axles,) the engine's tyre compressions (m), ``RunResult.compression[p, k]``; negative
        where a unilateral tyre has left the road (the gap, drawn at true scale). Default ``F/K_t``.
    direction : +1.0 for a truck driving towards +x (its axles and body behind the front axle at −x), −1.0
        for one driving towards −x (an event's right-to-left vehicle: the body extends to +x of its front
        axle). The pitch shown is the world slope of the attachment points, so it mirrors with it.
    """
    axle_x = np.asarray(axle_x, dtype=float)
    forces = np.asarray(forces, dtype=float)
    kt = vehicle.tyre_stiffness
    if compression is None:
        compression = np.divide(forces, kt, out=np.zeros_like(forces), where=kt > 0)
    compression = np.asarray(compression, dtype=float)
    lift = np.maximum(-compression, 0.0)              # a tyre in tension shows a gap
    squash = (2 * WHEEL_RADIUS - np.maximum(compression, 0.0)) / (2 * WHEEL_RADIUS)
    bottom = np.asarray(surface_z, dtype=float) + lift
    centre_z = bottom + WHEEL_RADIUS * squash
    zeros = np.zeros_like(axle_x)
    contact = np.stack([axle_x, zeros, np.asarray(surface_z, dtype=float)], axis=1)
    wheel_centre = np.stack([axle_x, zeros, centre_z], axis=1)

    # suspension attachment heights: hub + spring length + exaggerated stroke
    layout = _truck_layout(vehicle)
    attach_z = centre_z + SUSPENSION_LENGTH
    sprung, body, dof, lever = layout.sprung, layout.sprung_body, layout.sprung_dof, layout.lever
    if len(sprung):
        dofs = np.asarray(dofs, dtype=float)
        stroke = dofs[2 * body] + lever * dofs[2 * body + 1] - dofs[dof]
        attach_z[sprung] += scale.road * stroke

    sign = 1.0 if direction >= 0 else -1.0
    front_x = axle_x[0] + sign * vehicle.axles[0].offset
    n_bodies = len(layout.carried)
    centres, pitches = np.zeros((n_bodies, 3)), np.zeros(n_bodies)
    attach = np.stack([axle_x, zeros, attach_z], axis=1)
    for b, (carried, middle) in enumerate(zip(layout.carried, layout.middle)):
        xs, zs = axle_x[carried], attach_z[carried]
        slope, intercept = _line_fit(xs, zs)           # rigid body through the attachment points
        x_mid = front_x - sign * middle
        z_floor = intercept + slope * x_mid
        pitch = float(np.arctan(slope))
        centres[b] = (x_mid, 0.0, z_floor + BODY_HEIGHT / 2 * np.cos(pitch))
        pitches[b] = pitch
        attach[carried, 2] = intercept + slope * xs
    return TruckPose(contact=contact, wheel_centre=wheel_centre, wheel_squash=squash,
                     tyre_compression=compression, lost_contact=forces <= 0.0,
                     body_centre=centres, body_pitch=pitches, attach=attach, forces=forces)


@dataclass(frozen=True)
class _TruckLayout:
    """What :func:`truck_pose` needs of a vehicle, formed once (a frame is drawn some 300 times a second)."""

    sprung: np.ndarray        # axles on a suspension (a body and a DOF of their own)
    sprung_body: np.ndarray   # ... their body
    sprung_dof: np.ndarray    # ... their DOF
    lever: np.ndarray         # ... the body's centre of gravity ahead of them (m)
    carried: tuple            # per body: the axles it rests on (index arrays)
    middle: tuple             # per body: the middle of its box behind the front axle (m)


_LAYOUTS: dict[int, tuple] = {}


def _truck_layout(vehicle: Vehicle) -> _TruckLayout:
    entry = _LAYOUTS.get(id(vehicle))
    if entry is not None and entry[0] is vehicle:
        return entry[1]
    sprung = [i for i, axle in enumerate(vehicle.axles) if axle.body is not None and vehicle.axle_dof[i] >= 0]
    layout = _TruckLayout(
        sprung=np.array(sprung, dtype=int),
        sprung_body=np.array([vehicle.axles[i].body for i in sprung], dtype=int),
        sprung_dof=np.array([vehicle.axle_dof[i] for i in sprung], dtype=int),
        lever=np.array([vehicle.bodies[vehicle.axles[i].body].x_cg - vehicle.axles[i].offset for i in sprung]),
        carried=tuple(np.array([i for i, a in enumerate(vehicle.axles) if a.body == b], dtype=int)
                      for b in range(len(vehicle.bodies))),
        middle=tuple(0.5 * (front + rear) for front, rear in body_extents(vehicle)))
    if len(_LAYOUTS) > 64:
        _LAYOUTS.clear()
    _LAYOUTS[id(vehicle)] = (vehicle, layout)       # the vehicle kept: its id is not reused meanwhile
    return layout


def _line_fit(x: np.ndarray, z: np.ndarray) -> tuple[float, float]:
    """``(slope, intercept)`` of the least-squares line through the points (x, z), as ``np.polyfit(x, z, 1)``."""
    if len(x) == 2:
        slope = (z[1] - z[0]) / (x[1] - x[0])
        return float(slope), float(z[0] - slope * x[0])
    xm, zm = x.mean(), z.mean()
    dx = x - xm
    slope = float(dx @ (z - zm) / (dx @ dx))
    return slope, float(zm - slope * xm)


def pitch_quaternion(pitch: float) -> tuple[float, float, float, float]:
    """``wxyz`` of a rotation about y that raises the +x end by ``pitch`` rad."""
    half = -0.5 * pitch
    return (float(np.cos(half)), 0.0, float(np.sin(half)), 0.0)


@lru_cache(maxsize=8)
def _zigzag_pattern(coils: int, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Fractions along a spring and the zigzag's sideways offsets (m) there, straight at both ends."""
    t = np.linspace(0.0, 1.0, 4 * coils + 1)
    return t, radius * np.sin(2 * np.pi * coils * t) * (t > 0.05) * (t < 0.95)


def zigzag(start: np.ndarray, end: np.ndarray, coils: int = 6, radius: float = 0.12) -> np.ndarray:
    """Line segments of zigzag springs from ``start`` to ``end`` (m, (3,) or (n, 3)), drawn in x–z.

    Returns (n·4·coils, 2, 3): the 4·coils segments of each spring in turn.
    """
    t, offsets = _zigzag_pattern(coils, radius)
    start, end = np.atleast_2d(start).astype(float), np.atleast_2d(end).astype(float)
    points = start[:, None, :] + t[None, :, None] * (end - start)[:, None, :]     # (n, 4·coils + 1, 3)
    points[..., 0] += offsets
    return np.stack([points[:, :-1], points[:, 1:]], axis=2).reshape(-1, 2, 3)


def spring_segments(pose: TruckPose, vehicle: Vehicle) -> np.ndarray:
    """Suspension springs (hub → body) and tyre springs (surface → hub) at both wheels, (n, 2, 3) m.

    Order: for the left (+y) then the right side, the suspension springs of the axles with a DOF,
    then their tyre springs.
    """
    dyn = vehicle.axle_dof >= 0
    if not np.any(dyn):
        return np.zeros((0, 2, 3))
    hubs, attach, contact = pose.wheel_centre[dyn], pose.attach[dyn], pose.contact[dyn]
    n = len(hubs)
    low, high = np.concatenate([hubs, hubs]), np.concatenate([attach, attach])     # both sides at once
    low[:, 1] = high[:, 1] = np.repeat([TRACK / 2 - WHEEL_WIDTH, -(TRACK / 2 - WHEEL_WIDTH)], n)
    low[:, 2] += 0.05
    ground, top = np.concatenate([contact, contact]), np.concatenate([hubs, hubs])
    ground[:, 1] = top[:, 1] = np.repeat([TRACK / 2 + WHEEL_WIDTH / 2 + 0.12, -(TRACK / 2 + WHEEL_WIDTH / 2 + 0.12)], n)
    suspension, tyre = zigzag(low, high), zigzag(ground, top, coils=4, radius=0.08)
    a, b = len(suspension) // 2, len(tyre) // 2
    return np.concatenate([suspension[:a], tyre[:b], suspension[a:], tyre[b:]])


def arrow_segments(pose: TruckPose) -> tuple[np.ndarray, np.ndarray]:
    """Contact-force arrows: segments (n, 2, 3) m and their colours (n, 2, 3) uint8.

    Each axle gets a vertical arrow beside its right wheel (the side the camera looks from, −y), tip at
    the contact point, pointing down
    (the tyre pushing on the road), length ``F·ARROW_M_PER_N``; a force ≤ 0 is drawn red,
    pointing up.
    """
    segs, cols = [], []
    y = -(TRACK / 2 + WHEEL_WIDTH / 2 + 0.45)
    for i, force in enumerate(pose.forces):
        tip = pose.contact[i] + np.array([0.0, y, 0.0])
        length = max(abs(force) * ARROW_M_PER_N, 0.05)
        down = force > 0
        tail = tip + np.array([0.0, 0.0, length if down else -length])
        head = 0.25 * np.sign(tail[2] - tip[2])
        colour = (30, 120, 230) if down else (230, 30, 30)
        segs += [(tail, tip), (tip, tip + [0.15, 0.0, head]), (tip, tip + [-0.15, 0.0, head])]
        cols += [(colour, colour)] * 3
    return np.asarray(segs, dtype=float).reshape(-1, 2, 3), np.asarray(cols, dtype=np.uint8).reshape(-1, 2, 3)


ARROW_NOTE = (f"Force arrows: 1 m of arrow = {1.0 / ARROW_M_PER_N / 1e3:.0f} kN of tyre force, labelled in kN "
              "(blue: the tyre pushes on the road; red: no contact force)")


def arrow_labels(pose: TruckPose) -> tuple[np.ndarray, list[str]]:
    """Where the label of every axle's contact-force arrow goes (n_axles, 3) m — just above the arrow's
    upper end (:func:`arrow_segments`) — and its text: the axle's tyre force in kN."""
    y = -(TRACK / 2 + WHEEL_WIDTH / 2 + 0.45)
    forces = np.asarray(pose.forces, dtype=float)
    lengths = np.maximum(np.abs(forces) * ARROW_M_PER_N, 0.05)
    top = pose.contact[:, 2] + np.where(forces > 0, lengths, 0.25)
    positions = np.stack([pose.contact[:, 0], np.full(len(forces), y), top + 0.15], axis=1)
    return positions, [force_text(f) for f in forces]


def force_text(force: float) -> str:
    """An arrow's label: the force ``force`` (N) in kN, one decimal."""
    return f"{force / 1e3:.1f} kN"


GAP_Y = -(TRACK / 2 + WHEEL_WIDTH / 2 + 0.05)   # m: the gap lines and lift-off markers, camera side of the wheels
LIFT_MARK_HEIGHT = 0.8                           # m, height of a lift-off marker above the road
LIFT_START_COLOUR = (230, 30, 30)
LIFT_END_COLOUR = (47, 158, 68)


def gap_segments(pose: TruckPose) -> np.ndarray:
    """One vertical segment (n, 2, 3) m per wheel off the road: from the road surface under it up to the
    wheel's bottom (the gap, ``-compression`` m at true scale), beside the wheel on the camera side."""
    lifted = np.nonzero(pose.tyre_compression < 0.0)[0]
    out = np.empty((len(lifted), 2, 3))
    out[:, :, 0] = pose.contact[lifted, 0][:, None]
    out[:, :, 1] = GAP_Y
    out[:, 0, 2] = pose.contact[lifted, 2]
    out[:, 1, 2] = pose.contact[lifted, 2] - pose.tyre_compression[lifted]
    return out


def lift_off_marks(events: list[dict], surface_z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Markers on the road where each lift-off of ``events`` (``x_start``, ``x_end`` m) starts and ends:
    vertical segments (2·n, 2, 3) m from the surface (``surface_z`` (2·n,): at the starts, then the ends)
    up :data:`LIFT_MARK_HEIGHT`, and their colours (2·n, 2, 3) uint8 (start red, end green)."""
    x = np.array([e["x_start"] for e in events] + [e["x_end"] for e in events], dtype=float)
    out = np.empty((len(x), 2, 3))
    out[:, :, 0] = x[:, None]
    out[:, :, 1] = -ROAD_WIDTH / 2
    out[:, 0, 2] = surface_z
    out[:, 1, 2] = np.asarray(surface_z) + LIFT_MARK_HEIGHT
    colours = np.array([LIFT_START_COLOUR] * len(events) + [LIFT_END_COLOUR] * len(events), dtype=np.uint8)
    return out, np.repeat(colours[:, None, :], 2, axis=1).reshape(-1, 2, 3)
