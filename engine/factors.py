"""Static response and dynamic amplification factors (docs/model.md §5).

Definitions (moments sagging positive; hogging factors use magnitudes of
negative moments):

* ``DAF`` / ``SDAF_i``: max total sagging moment at mid-span ``C_i`` over the
  crossing / max static sagging moment at ``C_i``.
* ``FDAF`` / ``FSDAF_i``: max total sagging moment anywhere on span ``i`` /
  max static sagging moment at ``C_i``.
* ``HDAF_j``: max total hogging moment at internal support ``B_j`` / max static
  hogging moment at ``B_j``.
* ``FHDAF_j``: max total hogging moment anywhere on the beam / max static
  hogging moment at ``B_j``.

A simply supported bridge reports ``DAF`` and ``FDAF``. A continuous bridge
reports ``SDAF1, SDAF2, …``, ``FSDAF1, …`` and, with one internal support,
``HDAF`` and ``FHDAF`` (``HDAF1, FHDAF1, …`` with several).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import kernel
from .bridge import BridgeModel, Section
from .errors import InputError, check_finite_result
from .validation import positive
from .simulation import Envelope
from .vehicle import Vehicle

STATIC_STEP = 0.05  # m, spacing of vehicle positions for the static envelope (plus every node position)


@dataclass
class StaticEnvelope:
    """Extremes of the static moments and shear forces over all vehicle positions.

    ``moment_max`` / ``moment_min`` (n_nodes,) in N·m, ``shear_max`` / ``shear_min`` (n_nodes,) in N;
    ``front_positions`` (m) the front-axle positions sampled (see :func:`static_envelope`).
    """

    front_positions: np.ndarray
    moment_max: np.ndarray
    moment_min: np.ndarray
    shear_max: np.ndarray | None = None
    shear_min: np.ndarray | None = None


def shear_sections(model: BridgeModel) -> dict[str, int]:
    """The nodes next to the supports, where shear matters: ``V<j>L`` / ``V<j>R`` the node one element left /
    right of support j (supports numbered 0 .. n_spans from the left), name → node index."""
    out = {}
    for j, node in enumerate(model.support_nodes):
        if node > 0:
            out[f"V{j}L"] = int(node) - 1
        if node < model.n_nodes - 1:
            out[f"V{j}R"] = int(node) + 1
    return out


def static_envelope(model: BridgeModel, vehicle: Vehicle, step: float = STATIC_STEP,
                    refine_levels: int = 3) -> StaticEnvelope:
    """Static moments and shear forces (``K_b y = f`` with the static axle loads) for every vehicle position on
    the bridge.

    Front-axle positions: a grid of ``step`` (m) over the whole crossing plus every position that
    puts an axle on a node; then ``refine_levels`` times, around the best positions of the
    maximum and minimum at every reference section (moments) and every :func:`shear_sections`
    node (shear), a grid ten times finer (the FE influence lines are cubic inside the loaded
    element, so their extremes may fall between samples). Returns the extremes over all positions:
    exact at those sections, and at the other nodes to the coarse grid's resolution — ``moment_max`` /
    ``moment_min`` (N·m, sagging positive: the minimum is the largest hogging moment) and ``shear_max`` /
    ``shear_min`` (N, :attr:`engine.bridge.BridgeModel.shear_matrix`'s sign) per node. ``step`` in m.
    """
    positive("step", step, "m")
    if isinstance(refine_levels, bool) or not isinstance(refine_levels, (int, np.integer)) or refine_levels < 0:
        raise InputError(f"refine_levels: must be a whole number >= 0, got {refine_levels!r}")
    end = model.length + vehicle.length
    grid = np.linspace(0.0, end, int(np.ceil(end / step)) + 1)
    on_nodes = (model.x_nodes[None, :] + vehicle.axle_offsets[:, None]).ravel()
    front = _sorted_unique(np.concatenate([grid, on_nodes]))
    moments = _refined_extremes(model, vehicle, front, "moment", [s.node for s in model.sections], step, end,
                                refine_levels)
    shears = _refined_extremes(model, vehicle, front, "shear", list(shear_sections(model).values()), step, end,
                               refine_levels)
    return StaticEnvelope(np.concatenate([moments[0], shears[0]]), *moments[1:], *shears[1:])


def _refined_extremes(model: BridgeModel, vehicle: Vehicle, front: np.ndarray, quantity: str, nodes: list[int],
                      step: float, end: float, refine_levels: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Front positions used, and the largest and smallest static ``quantity`` at every node over ``front`` and
    ``refine_levels`` ten-times finer grids around the extremes at ``nodes``."""
    positions = [front]
    largest, smallest, best_max, best_min = _extremes(model, vehicle, front, quantity, nodes)
    width = step
    for _ in range(refine_levels):
        best = _sorted_unique(np.concatenate([best_max, best_min]))
        fine = _sorted_unique(np.clip((best[:, None] + np.linspace(-width, width, 21)[None, :]).ravel(), 0.0, end))
        positions.append(fine)
        level_max, level_min, best_max, best_min = _extremes(model, vehicle, fine, quantity, nodes)
        np.maximum(largest, level_max, out=largest)
        np.minimum(smallest, level_min, out=smallest)
        width /= 10
    return np.concatenate(positions), largest, smallest


def _extremes(model: BridgeModel, vehicle: Vehicle, front: np.ndarray, quantity: str, nodes: list[int]):
    """Over the front positions ``front`` (m): the largest and smallest static ``quantity`` at every node, and
    the positions of the first largest and first smallest at ``nodes`` (one compiled pass,
    :func:`engine.kernel.static_extremes`: no position's response is stored)."""
    table = model.dof_moment_flexibility if quantity == "moment" else model.dof_shear_flexibility
    largest, smallest = np.zeros(model.n_nodes), np.zeros(model.n_nodes)
    best_max, best_min = np.zeros(len(nodes)), np.zeros(len(nodes))
    kernel.static_extremes(table, np.ascontiguousarray(front, dtype=float), vehicle.axle_offsets.astype(float),
                           vehicle.static_loads.astype(float), float(model.length), float(model.bridge.element_length),
                           np.asarray(nodes, dtype=np.int64), largest, smallest, best_max, best_min,
                           np.zeros(model.n_nodes + len(vehicle.axle_offsets) + 2 * len(nodes)))
    return largest, smallest, best_max, best_min


def _sorted_unique(values: np.ndarray) -> np.ndarray:
    """The distinct values of ``values``, ascending: ``np.unique``, which imports ``numpy.ma`` on its
    first call in a process (about 9 ms, a whole crossing's worth)."""
    ordered = np.sort(values, axis=None)
    return ordered[np.concatenate(([True], ordered[1:] != ordered[:-1]))]


@dataclass
class SectionResult:
    """One reference section, per profile where arrays.

    ``static_max_moment`` (N·m, magnitude) and, per profile, ``total_max_moment``
    (N·m, magnitude; sagging for mid-spans, hogging for supports) and
    ``max_deflection`` (m, downward positive); ``static_max_shear`` and, per profile,
    ``total_max_shear`` (N, the largest magnitude at the section's node; None when the run kept no
    shear).
    """

    section: Section
    static_max_moment: float
    total_max_moment: np.ndarray
    max_deflection: np.ndarray
    static_max_shear: float | None = None
    total_max_shear: np.ndarray | None = None


@dataclass
class ShearResult:
    """Shear next to a support (:func:`shear_sections`): ``x`` (m), ``node``, ``static_max_shear`` (N) and,
    per profile, ``total_max_shear`` (N) — the largest magnitudes over the crossing — and ``factor``
    their ratio (the shear amplification factor, dimensionless)."""

    name: str
    x: float
    node: int
    static_max_shear: float
    total_max_shear: np.ndarray
    factor: np.ndarray


@dataclass
class Factors:
    """Amplification factors of one crossing for ``n_p`` profiles.

    ``values``: factor name → (n_p,) array (dimensionless). ``sections``: name → :class:`SectionResult`.
    ``max_total_sagging`` / ``max_total_hogging``: (n_p,) magnitudes (N·m) and their
    x locations (m from the bridge's left end). ``min_contact_force``: (n_p, n_axles) N, positive in
    compression (≤ 0: the tyre lost contact). ``shear``: name → :class:`ShearResult`
    next to every support (empty when the run kept no shear).
    """

    values: dict[str, np.ndarray]
    sections: dict[str, SectionResult]
    max_total_sagging: np.ndarray
    max_total_sagging_x: np.ndarray
    max_total_hogging: np.ndarray
    max_total_hogging_x: np.ndarray
    min_contact_force: np.ndarray
    shear: dict[str, ShearResult] = field(default_factory=dict)

    @property
    def names(self) -> list[str]:
        return list(self.values)


def factor_names(model: BridgeModel) -> list[str]:
    """Factor names for a bridge layout, in report order."""
    spans = len(model.bridge.spans)
    if spans == 1:
        return ["DAF", "FDAF"]
    supports = spans - 1
    names = [f"SDAF{i + 1}" for i in range(spans)] + [f"FSDAF{i + 1}" for i in range(spans)]
    if supports == 1:
        return names + ["HDAF", "FHDAF"]
    return names + [f"HDAF{j + 1}" for j in range(supports)] + [f"FHDAF{j + 1}" for j in range(supports)]


def factor_values(model: BridgeModel, moment_max: np.ndarray, moment_min: np.ndarray,
                  static: StaticEnvelope) -> dict[str, np.ndarray]:
    """Every factor of docs/model.md §5 (name → (n_p,), dimensionless), in :func:`factor_names` order.

    ``moment_max`` / ``moment_min``: (n_p, n_nodes) largest / smallest total moment at each
    node over the crossing (N·m, sagging positive).
    """
    x = model.x_nodes
    values: dict[str, np.ndarray] = {}
    single = len(model.bridge.spans) == 1
    hogging = [s for s in model.sections if s.kind == "hogging"]
    for s in model.sections:
        if s.kind == "sagging":
            static_max = float(static.moment_max[s.node])
            in_region = (x >= s.region[0] - 1e-9) & (x <= s.region[1] + 1e-9)
            i = s.name[1:]
            values["DAF" if single else f"SDAF{i}"] = moment_max[:, s.node] / static_max
            values["FDAF" if single else f"FSDAF{i}"] = moment_max[:, in_region].max(axis=1) / static_max
        else:
            static_max = float(-static.moment_min[s.node])
            j = "" if len(hogging) == 1 else s.name[1:]
            values[f"HDAF{j}"] = -moment_min[:, s.node] / static_max
            values[f"FHDAF{j}"] = -moment_min.min(axis=1) / static_max
    return {name: values[name] for name in factor_names(model)}


def amplification_factors(model: BridgeModel, envelope: Envelope, static: StaticEnvelope) -> Factors:
    """Every factor of docs/model.md §5 from the dynamic :class:`Envelope` and the :class:`StaticEnvelope` of the
    same ``model``: dimensionless ratios of the largest total to the largest static moment (sagging positive;
    the hogging factors of magnitudes of negative moments), and of shear magnitudes next to the supports."""
    x = model.x_nodes
    m_max, m_min = envelope.moment_max, envelope.moment_min        # (n_p, n_nodes)
    values = factor_values(model, m_max, m_min, static)
    with_shear = envelope.shear_max is not None and static.shear_max is not None
    if with_shear:
        total_shear = np.maximum(envelope.shear_max, -envelope.shear_min)       # (n_p, n_nodes) magnitudes, N
        static_shear = np.maximum(static.shear_max, -static.shear_min)
    sections: dict[str, SectionResult] = {}
    for s in model.sections:
        if s.kind == "sagging":
            static_max, total = float(static.moment_max[s.node]), m_max[:, s.node]
        else:
            static_max, total = float(-static.moment_min[s.node]), -m_min[:, s.node]
        sections[s.name] = SectionResult(s, static_max, total, 0.0 - envelope.deflection_min[:, s.node] + 0.0,
                                         float(static_shear[s.node]) if with_shear else None,
                                         total_shear[:, s.node] if with_shear else None)
    shear = {}
    if with_shear:
        for name, node in shear_sections(model).items():
            shear[name] = ShearResult(name, float(x[node]), node, float(static_shear[node]), total_shear[:, node],
                                      total_shear[:, node] / static_shear[node])
    result = Factors(
        values=values, sections=sections,
        max_total_sagging=m_max.max(axis=1), max_total_sagging_x=x[np.argmax(m_max, axis=1)],
        max_total_hogging=-m_min.min(axis=1), max_total_hogging_x=x[np.argmin(m_min, axis=1)],
        min_contact_force=envelope.contact_min, shear=shear,
    )
    check_finite_result("factors", *values.values(), *(r.factor for r in shear.values()))
    return result
