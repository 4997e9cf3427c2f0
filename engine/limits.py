"""A job's size, estimated from its settings before anything is allocated, and the memory budget it
must fit in (README, "Limits").

The estimates count what the engine allocates: the bridge model's dense matrices and its dense
eigen-solution (``n_free`` free DOFs) — for a long bridge its sparse model's static tables and residual
flexibility instead (:mod:`engine.eigen`) — and for a crossing its time grid, road profiles and — for
histories — every per-step output. The time estimates use rates measured on the 2-core machine
of the README's benchmarks (one core per job); they are orders of magnitude, stated with "≈".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import InputError

GIB = 1024.0**3
DEFAULT_MAX_MEMORY_GIB = 4.0     # per job; `--max-memory` on the command line
ROAD_SPACING = 0.01              # m, the road profiles' sample spacing (engine.road)
MODEL_DENSE_MATRICES = 10        # (n_free, n_free) float64 arrays alive while a model is built
SECONDS_PER_DOF3 = 3e-9          # dense generalised eigen-solution, one core
SECONDS_PER_PROFILE_STEP = 4e-7  # one profile through one coupled step with its reduction, one core
SECONDS_PER_STEP = 5e-6          # what a step costs whatever the number of profiles (one crossing: ~13 ms)
OVERHEAD = 1.5                   # temporaries on top of the arrays counted
SPARSE_TABLES = 6                # (n_nodes, n_free) float64 tables of a sparse model's static response
SECONDS_PER_NODE_DOF = 1.5e-7    # a sparse model's static tables and static envelope, per node and DOF
SPARSE_RESIDUAL_MATRICES = 6     # (n_free, n_free) arrays of a sparse model's residual flexibility
SPARSE_MODE_SHARE = 0.1          # kept modes of a long bridge, as a share of its DOF (for the time estimate)


@dataclass(frozen=True)
class Estimate:
    """``bytes`` of memory and ``seconds`` of one core for ``what`` (a phrase: "this run (…)")."""

    what: str
    bytes: float
    seconds: float


def model_dofs(bridge) -> tuple[int, int]:
    """Nodes and free DOFs of ``bridge``'s finite-element model (2 per node, minus one per pinned support)."""
    elements = sum(round(span / bridge.element_length) for span in bridge.spans)
    nodes = elements + 1
    pinned = len(bridge.spans) + 1 if getattr(bridge, "support_stiffness", None) is None else 0
    return nodes, 2 * nodes - pinned


def model_estimate(bridge, runs: bool = True) -> Estimate:
    """Building the model: its dense matrices and eigen-solution, or for a long bridge (sparse model, more
    than :data:`engine.eigen.DENSE_DOF_LIMIT` free DOFs) its static tables (the moment and shear
    influence of every DOF) and, with ``runs``, the dense residual flexibility a crossing's static
    correction needs."""
    from .eigen import DENSE_DOF_LIMIT

    nodes, dofs = model_dofs(bridge)
    what = f"the model of bridge {bridge.name!r} ({nodes} nodes, {dofs} DOF)"
    if dofs <= DENSE_DOF_LIMIT:
        return Estimate(what, OVERHEAD * 8.0 * MODEL_DENSE_MATRICES * float(dofs) ** 2, SECONDS_PER_DOF3 * float(dofs) ** 3)
    floats, seconds = SPARSE_TABLES * float(nodes) * dofs, SECONDS_PER_NODE_DOF * float(nodes) * dofs
    if runs:
        floats += SPARSE_RESIDUAL_MATRICES * float(dofs) ** 2
        seconds += SECONDS_PER_DOF3 * float(dofs) ** 3 * SPARSE_MODE_SHARE
    return Estimate(what, OVERHEAD * 8.0 * floats, seconds)


def crossing_steps(bridge_length: float, vehicle_length: float, speed: float, approach: float, dt: float) -> float:
    """Time steps of a crossing (:func:`engine.march.crossing_steps`), infinite for a zero speed or step
    (lengths in m, ``speed`` m/s, ``dt`` s)."""
    from .march import crossing_steps as steps

    return steps(bridge_length, vehicle_length, speed, approach, dt) if speed * dt > 0 else math.inf


def run_estimate(bridge, vehicle, speed: float, approach: float, dt: float, n_profiles: int,
                 histories: bool) -> Estimate:
    """One crossing of ``n_profiles`` profiles at ``speed`` (m/s) after ``approach`` (m) with steps of
    ``dt`` (s): its time grid, roads and, with ``histories``, every per-step output."""
    nodes, dofs = model_dofs(bridge)
    length = sum(bridge.spans)
    try:
        steps = float(crossing_steps(length, vehicle.length, speed, approach, dt))
    except OverflowError:
        steps = math.inf
    axles, n_v = len(vehicle.axles), vehicle.n_dof
    samples = (approach + length + 2 * vehicle.length + max(1.0, 2.0 * speed * dt)) / ROAD_SPACING
    per_step = 3 * axles + 2 + nodes                               # positions, road interpolation, static moments
    if histories:
        per_step += n_profiles * (2 * nodes + 6 * axles + 2 * n_v)  # moments, deflections, tyres, vehicle
    floats = steps * per_step + samples * n_profiles * 6 + 8.0 * dofs * nodes
    what = f"this crossing ({steps:.3g} steps of {dt:g} s x {n_profiles} profile(s))"
    return Estimate(what, OVERHEAD * 8.0 * floats, steps * (SECONDS_PER_STEP + SECONDS_PER_PROFILE_STEP * n_profiles))


def check_memory(estimate: Estimate, max_memory_gib: float = DEFAULT_MAX_MEMORY_GIB) -> None:
    """:class:`InputError` naming ``max-memory`` if ``estimate`` does not fit the budget (GiB)."""
    if not estimate.bytes <= max_memory_gib * GIB:
        raise InputError(f"max-memory: {estimate.what} would need {approx(estimate.bytes)}, more than "
                         f"the budget of {max_memory_gib:g} GiB (raise it with --max-memory, or make the job smaller)")


def check_max_memory(value: float, shown=None) -> float:
    """A memory budget (GiB) > 0; ``shown`` is the value as the user wrote it."""
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise InputError(f"max-memory: must be > 0 GiB, got {shown if shown is not None else repr(value)}")
    return float(value)


def approx(n: float) -> str:
    """``≈ 571 GiB`` (or ``more than 1e9 GiB``)."""
    text = format_bytes(n)
    return text if text.startswith("more") else f"≈ {text}"


def format_bytes(n: float) -> str:
    """``n`` bytes as ``571 GiB``, ``2.1 MiB``, …"""
    if not math.isfinite(n) or n >= 1e9 * GIB:
        return "more than 1e9 GiB"
    if n >= 1e6 * GIB:
        return f"{n / GIB:.2g} GiB"
    for unit, size in (("GiB", GIB), ("MiB", 1024.0**2), ("KiB", 1024.0)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n:.0f} B"


def format_duration(seconds: float) -> str:
    """``≈ 40 s``, ``≈ 12 min``, ``≈ 3.5 h``, ``≈ 9 days``."""
    if not math.isfinite(seconds) or seconds > 1e9:
        return "≈ forever (more than 30 years)"
    if seconds < 90:
        return f"≈ {seconds:.2g} s"
    if seconds < 5400:
        return f"≈ {seconds / 60:.2g} min"
    if seconds < 2 * 86400:
        return f"≈ {seconds / 3600:.2g} h"
    return f"≈ {seconds / 86400:.3g} days"
