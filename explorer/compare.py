"""Compare mode: a run kept as the reference, shown beside every later run of the tab.

* :class:`Reference` — the run kept (its settings and its label, e.g. ``"ref: simply-supported-15, 80 km/h"``);
* :func:`reference_on` — a reference quantity sampled where the current plots have their points: at the
  same time (s) on a time axis, at the same front-axle position (m) on a position axis;
* :func:`reference_moment` — the reference's total moment history at a section's ``x`` (m), if its deck
  reaches there;
* :class:`GhostBeam` — the reference's deck drawn translucent in the scene, deflecting in step with the
  playback time (its vertices are sent only while compare mode is on, and only when its step changes);
* :func:`readout_line` — the reference's factors for the readout.

The history plots (:mod:`explorer.panels`) add the reference as dashed, lighter series.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from engine.scenario import ScenarioRun

from . import scene as geo
from . import session as ss
from .scene_writes import set_array

GHOST_COLOUR = (40, 110, 250)
GHOST_OPACITY = 0.35
GHOST_WIDEN_M = 0.3      # m the ghost box stands out of the deck on each side (no coplanar faces with it)
REFERENCE_DASH = (6.0, 4.0)
REFERENCE_ALPHA = 0.55    # opacity of the reference series' colours
NO_REFERENCE_DECK = "no reference deck here"    # a moment plot's title note beyond the reference's deck


@dataclass(frozen=True)
class Reference:
    """The run kept by compare mode and the settings it was made with."""

    run: ScenarioRun
    settings: ss.Settings

    @property
    def label(self) -> str:
        """``"ref: <bridge>, <speed> km/h"`` — the series' name in every plot."""
        return f"ref: {self.run.model.bridge.name}, {self.settings.speed_kmh:g} km/h"

    @property
    def description(self) -> str:
        """The reference in full: bridge, vehicle, road (with the profile of a random one), speed."""
        s = self.settings
        road = self.run.road.label + (f", profile {s.profile}" if s.road not in ("smooth", "bump") else "")
        return (f"{self.run.scenario.vehicle.name} on {self.run.model.bridge.name} at {s.speed_kmh:g} km/h, "
                f"road {road}")


def reference_on(reference: Reference, run: ScenarioRun, idx: np.ndarray, position_axis: bool,
                 values: np.ndarray) -> np.ndarray:
    """``values`` (one per time step of the reference run) sampled at the plotted steps ``idx`` of ``run``:
    at the same time (s), or with ``position_axis`` at the same front-axle position (m); held at its
    first/last value beyond the reference's crossing."""
    ref, res = reference.run.result, run.result
    if position_axis:
        return np.interp(res.front_position[idx], ref.front_position, values)
    return np.interp(res.time[idx], ref.time, values)


def reference_moment(reference: Reference, x: float) -> np.ndarray | None:
    """The reference's total bending moment history (N·m, sagging positive, one value per step) at ``x`` (m
    from the left end), interpolated between its nodes; ``None`` where its deck does not reach."""
    model, moments = reference.run.model, reference.run.result.moments[0]
    nodes = np.asarray(model.x_nodes, float)
    if not nodes[0] - 1e-9 <= x <= nodes[-1] + 1e-9:
        return None
    j = int(np.clip(np.searchsorted(nodes, x) - 1, 0, len(nodes) - 2))
    a = float(np.clip((x - nodes[j]) / (nodes[j + 1] - nodes[j]), 0.0, 1.0))
    return (1.0 - a) * moments[:, j] + a * moments[:, j + 1]


def lighter(colour: str, alpha: float = REFERENCE_ALPHA) -> str:
    """A ``#rrggbb`` colour as ``rgba(...)`` with ``alpha``: the reference series' lighter stroke."""
    r, g, b = (int(colour[k:k + 2], 16) for k in (1, 3, 5))
    return f"rgba({r}, {g}, {b}, {alpha})"


def readout_line(reference: Reference) -> str:
    """The readout's line of the reference: what it is and its factors (names as in ``vbi run``)."""
    rows = " | ".join(f"**{name}** {float(v[0]):.3f}" for name, v in reference.run.factors.values.items())
    return f"**Compared with** ({reference.label}: {reference.description}): {rows}"


def ghost_vertices(x_nodes: np.ndarray, deflection: np.ndarray, scale: geo.VerticalScale) -> np.ndarray:
    """Vertices of the ghost deck (as :func:`explorer.scene.deck_vertices`, m): the deck box of nodal
    ``deflection`` (m, upward) × ``scale.deck``, widened by :data:`GHOST_WIDEN_M` on every side."""
    v = geo.deck_vertices(x_nodes, deflection, scale).reshape(-1, 4, 3)
    v[:, :, 1] *= (geo.DECK_WIDTH / 2 + GHOST_WIDEN_M) / (geo.DECK_WIDTH / 2)
    v[:, :2, 2] += GHOST_WIDEN_M          # top corners
    v[:, 2:, 2] -= GHOST_WIDEN_M          # bottom corners
    return v.reshape(-1, 3)


class GhostBeam:
    """The reference's deck in the scene (``scene`` is a client's), moved by the streaming thread only."""

    def __init__(self, scene, reference: Reference, scale: geo.VerticalScale) -> None:
        self.reference = reference
        model = reference.run.model
        self.mesh = scene.add_mesh_simple(
            "/vbi/compare/ghost", ghost_vertices(model.x_nodes, np.zeros(model.n_nodes), scale),
            geo.deck_faces(model.n_nodes), color=GHOST_COLOUR, opacity=GHOST_OPACITY, flat_shading=True,
            side="double", cast_shadow=False, receive_shadow=False)
        self.label = scene.add_label("/vbi/compare/label", reference.label,
                                     position=(float(model.length), -geo.DECK_WIDTH / 2, 2.2),
                                     anchor="bottom-center", font_screen_scale=1.1)
        self.step = -1
        self.scale: geo.VerticalScale | None = None

    def frame(self, t: float, scale: geo.VerticalScale) -> int:
        """Deflect the ghost as the reference at time ``t`` (s, clamped to its crossing); returns its step."""
        res = self.reference.run.result
        k = ss.step_index(res.time, t)
        if (k, scale) != (self.step, self.scale):
            set_array(self.mesh, "vertices", ghost_vertices(self.reference.run.model.x_nodes, res.deflection[0, k], scale))
            self.step, self.scale = k, scale
        return k

    def remove(self) -> None:
        self.label.remove()
        self.mesh.remove()
