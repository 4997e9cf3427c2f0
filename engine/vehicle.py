"""Vehicle models: linear planar multi-body trucks and two teaching models.

Sign conventions
----------------
* Vertical displacements of bodies and axles (m) are positive **upward**,
  measured from static equilibrium (gravity does not appear; the static axle
  loads ``P_i`` are applied to the bridge separately).
* Pitch ``θ`` (rad) is positive when the **front rises**.
* Axle positions are given as ``offset`` (m) behind the front axle (front
  axle offset 0); a body's centre of gravity likewise as ``x_cg`` behind the
  front axle. The vehicle drives towards +x.
* Contact force (N) is positive in **compression** (wheel pushing down on the
  surface): ``P_i + K_t·(surface − y_u) + C_t·(surface_rate − ẏ_u)``.

DOF order: for each body (bounce, pitch), then one vertical DOF for every
axle that has a mass. A ``moving-force`` axle has no DOF.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.linalg

from .errors import InputError
from .validation import non_negative, positive

GRAVITY = 9.81  # m/s², used for the static load of the sprung-mass teaching model

MODELS = ("multibody", "moving-force", "sprung-mass")


@dataclass(frozen=True)
class Body:
    """A rigid sprung body: mass (kg), pitch inertia (kg·m²), ``x_cg`` (m behind the front axle) and
    ``cg_height`` (m above the road: the lever of its inertial force when the vehicle accelerates or
    brakes; 0 leaves the pitch unloaded, as at constant speed)."""

    mass: float
    pitch_inertia: float
    x_cg: float
    cg_height: float = 0.0


@dataclass(frozen=True)
class Axle:
    """One axle (SI units): ``offset`` (m behind the front axle, ≥ 0), ``static_load`` (N, the downward
    force it puts on the road at rest, positive), ``unsprung_mass`` (kg), ``tyre_stiffness`` /
    ``suspension_stiffness`` (N/m), ``tyre_damping`` / ``suspension_damping`` (N·s/m).

    ``body`` is the index of the body its suspension carries, or ``None`` for an
    axle whose mass sits directly on its tyre (sprung-mass model) or that is a
    pure force (moving-force model, ``unsprung_mass = 0``).
    """

    offset: float
    static_load: float
    unsprung_mass: float = 0.0
    tyre_stiffness: float = 0.0
    tyre_damping: float = 0.0
    suspension_stiffness: float = 0.0
    suspension_damping: float = 0.0
    body: int | None = None

    @property
    def has_dof(self) -> bool:
        return self.unsprung_mass > 0.0


@dataclass(frozen=True)
class Vehicle:
    """A vehicle: bodies (:class:`Body`), axles (:class:`Axle`, front first; SI units) and its model kind
    (``multibody``, ``moving-force`` or ``sprung-mass``). Its DOFs are the bodies' bounce (m) and pitch (rad)
    and the axles' vertical displacements (m), from static equilibrium, upward positive; a pitch is
    positive when the front rises."""

    name: str
    model: str
    bodies: tuple[Body, ...]
    axles: tuple[Axle, ...]

    def __post_init__(self) -> None:
        if self.model not in MODELS:
            raise InputError(f"model: unknown vehicle model {self.model!r} (choose from {', '.join(MODELS)})")
        if not self.axles:
            raise InputError("axles: a vehicle needs at least one axle")
        for b, body in enumerate(self.bodies):
            positive(f"body {b + 1}: mass", body.mass)
            positive(f"body {b + 1}: pitch_inertia", body.pitch_inertia)
            non_negative(f"body {b + 1}: x_cg", body.x_cg)
            non_negative(f"body {b + 1}: cg_height", body.cg_height)
        previous = -np.inf
        for i, axle in enumerate(self.axles):
            non_negative(f"axle {i + 1}: offset", axle.offset)
            if axle.offset < previous:
                raise InputError(f"axle {i + 1}: offset: axles must be listed front to back, got {axle.offset!r}")
            previous = axle.offset
            positive(f"axle {i + 1}: static_load", axle.static_load)
            if self.model == "moving-force":
                continue
            positive(f"axle {i + 1}: unsprung_mass", axle.unsprung_mass)
            positive(f"axle {i + 1}: tyre_stiffness", axle.tyre_stiffness)
            non_negative(f"axle {i + 1}: tyre_damping", axle.tyre_damping)
            if axle.body is not None:
                if not (0 <= axle.body < len(self.bodies)):
                    raise InputError(f"axle {i + 1}: body: no body number {axle.body + 1}")
                positive(f"axle {i + 1}: suspension_stiffness", axle.suspension_stiffness)
                non_negative(f"axle {i + 1}: suspension_damping", axle.suspension_damping)
        if self.axles[0].offset != 0.0:
            raise InputError(f"axle 1: offset: the front axle must have offset 0, got {self.axles[0].offset!r}")
        for b in range(len(self.bodies)):
            carried = [a for a in self.axles if a.body == b]
            if len(carried) < 2:
                raise InputError(f"body {b + 1}: a body needs at least two axles to fix its pitch, got {len(carried)}")

    # -- geometry -------------------------------------------------------------
    @property
    def n_axles(self) -> int:
        return len(self.axles)

    @property
    def axle_offsets(self) -> np.ndarray:
        """(n_axles,) distances (m) behind the front axle."""
        return np.array([a.offset for a in self.axles])

    @property
    def length(self) -> float:
        """Distance (m) from the front to the rear axle."""
        return float(self.axles[-1].offset)

    @property
    def static_loads(self) -> np.ndarray:
        """(n_axles,) static axle loads P_i (N, downward)."""
        return np.array([a.static_load for a in self.axles])

    # -- matrices -------------------------------------------------------------
    @cached_property
    def axle_dof(self) -> np.ndarray:
        """(n_axles,) vehicle DOF index of each axle's vertical displacement, ``-1`` if it has none."""
        out = -np.ones(self.n_axles, dtype=int)
        k = 2 * len(self.bodies)
        for i, axle in enumerate(self.axles):
            if axle.has_dof and self.model != "moving-force":
                out[i] = k
                k += 1
        return out

    @property
    def n_dof(self) -> int:
        return 2 * len(self.bodies) + int(np.count_nonzero(self.axle_dof >= 0))

    @cached_property
    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Mass (kg, kg·m²), damping and stiffness matrices ``(M, C, K)`` of the vehicle on a rigid road.

        The tyre springs and dampers connect each axle DOF to the (rigid) ground;
        on the bridge the engine couples them to the deck instead.
        """
        n = self.n_dof
        M = np.zeros((n, n))
        C = np.zeros((n, n))
        K = np.zeros((n, n))
        for b, body in enumerate(self.bodies):
            M[2 * b, 2 * b] = body.mass
            M[2 * b + 1, 2 * b + 1] = body.pitch_inertia
        for i, axle in enumerate(self.axles):
            d = self.axle_dof[i]
            if d < 0:
                continue
            M[d, d] = axle.unsprung_mass
            K[d, d] += axle.tyre_stiffness
            C[d, d] += axle.tyre_damping
            if axle.body is not None:
                body = self.bodies[axle.body]
                lever = body.x_cg - axle.offset  # m ahead of the centre of gravity
                g = np.zeros(n)
                g[2 * axle.body] = 1.0
                g[2 * axle.body + 1] = lever
                g[d] = -1.0
                K += axle.suspension_stiffness * np.outer(g, g)
                C += axle.suspension_damping * np.outer(g, g)
        return M, C, K

    def inertial_loads(self, acceleration: float) -> np.ndarray:
        """(n_dof,) the constant generalised forces of a forward ``acceleration`` (m/s², negative: braking):
        on each body's pitch the moment ``m a h`` (N·m, front-up positive) of its inertial force ``−m a``
        acting at ``cg_height`` h above the road — braking pitches the front down and loads the front
        axles by ``m |a| h / wheelbase`` in the quasi-static limit."""
        out = np.zeros(self.n_dof)
        for b, body in enumerate(self.bodies):
            out[2 * b + 1] = body.mass * acceleration * body.cg_height
        return out

    @cached_property
    def frequencies_hz(self) -> np.ndarray:
        """Undamped natural frequencies (Hz) on a rigid road, ascending (empty for a moving force)."""
        if self.n_dof == 0:
            return np.zeros(0)
        M, _, K = self.matrices
        omega2 = scipy.linalg.eigh(K, M, eigvals_only=True)
        return np.sqrt(np.maximum(omega2, 0.0)) / (2 * np.pi)

    @cached_property
    def tyre_stiffness(self) -> np.ndarray:
        return np.array([a.tyre_stiffness for a in self.axles])

    @cached_property
    def tyre_damping(self) -> np.ndarray:
        return np.array([a.tyre_damping for a in self.axles])


def moving_force(P: float, name: str = "moving-force") -> Vehicle:
    """Teaching model: one constant vertical force ``P`` (N, downward), no dynamics."""
    positive("P", P)
    return Vehicle(name=name, model="moving-force", bodies=(), axles=(Axle(offset=0.0, static_load=float(P)),))


def sprung_mass(m: float, k: float, c: float, name: str = "sprung-mass") -> Vehicle:
    """Teaching model: a single mass ``m`` (kg) on a spring ``k`` (N/m) and damper ``c`` (N·s/m).

    Its static load is ``m·g`` with g = 9.81 m/s².
    """
    positive("m", m)
    positive("k", k)
    non_negative("c", c)
    axle = Axle(offset=0.0, static_load=float(m) * GRAVITY, unsprung_mass=float(m),
                tyre_stiffness=float(k), tyre_damping=float(c))
    return Vehicle(name=name, model="sprung-mass", bodies=(), axles=(axle,))
