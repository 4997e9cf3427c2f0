"""Implicit one-step time integrators written as linear recurrences.

Both Wilson-θ and Newmark's average acceleration rule advance the state
``(u, v, a)`` of ``M ü + C u̇ + K u = f`` in the same pattern:

1. solve ``K̂ x = R̂`` with ``K̂ = K + A_M·M + A_C·C`` and
   ``R̂ = w0·f_n + w1·f_{n+1} + M·(m·[u, v, a]) + C·(c·[u, v, a])``;
2. ``[u, v, a]_{n+1} = L0·x + L1·[u, v, a]_n``.

An :class:`Integrator` stores exactly those coefficients, so every solver of
the engine (dense, modal, batched) runs the same scheme. ``K`` and ``C`` are
evaluated at the end of the step *(choice, docs/model.md §4)*.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InputError
from .validation import number, positive, shown

WILSON_THETA = 1.420815
MIN_STABLE_THETA = 1.37
MAX_THETA = 2.0   # beyond it the scheme's numerical damping and period error dwarf the dynamics
METHODS = ("wilson", "newmark")


@dataclass(frozen=True)
class Integrator:
    """Coefficients of a linear one-step scheme (see the module docstring).

    Attributes
    ----------
    method : ``"wilson"`` or ``"newmark"``.
    dt : time step (s).
    theta : Wilson θ (unused by Newmark).
    load_weights : (w0, w1) weights of f_n and f_{n+1} in R̂.
    A_M, A_C : multipliers of M and C in K̂.
    m_coef, c_coef : (3,) multipliers of (u, v, a) in the M and C terms of R̂.
    L0 : (3,) and L1 : (3, 3) state update.
    """

    method: str
    dt: float
    theta: float
    load_weights: tuple[float, float]
    A_M: float
    A_C: float
    m_coef: np.ndarray
    c_coef: np.ndarray
    L0: np.ndarray
    L1: np.ndarray

    def step(self, M, C, K, f0, f1, state):
        """One dense step (reference implementation). ``state`` is ``(u, v, a)``."""
        u, v, a = state
        K_hat = K + self.A_M * M + self.A_C * C
        w0, w1 = self.load_weights
        m, c = self.m_coef, self.c_coef
        R_hat = w0 * f0 + w1 * f1 + M @ (m[0] * u + m[1] * v + m[2] * a) + C @ (c[0] * u + c[1] * v + c[2] * a)
        x = np.linalg.solve(K_hat, R_hat)
        L0, L1 = self.L0, self.L1
        return tuple(L0[i] * x + L1[i, 0] * u + L1[i, 1] * v + L1[i, 2] * a for i in range(3))


def wilson(dt: float = 0.002, theta: float = WILSON_THETA) -> Integrator:
    """Wilson-θ method (Bathe's formulation); unconditionally stable for θ ≥ 1.37; θ ≤ 2 is required.
    ``dt`` in s."""
    return _representable(dt, lambda: _wilson(dt, theta))


def _wilson(dt: float, theta: float) -> Integrator:
    positive("dt", dt)
    positive("theta", theta)
    if theta < MIN_STABLE_THETA:
        raise InputError(f"theta: Wilson-θ is only unconditionally stable for θ >= {MIN_STABLE_THETA}, got {theta!r}")
    if theta > MAX_THETA:
        raise InputError(f"theta: must be <= {MAX_THETA:g} (a larger θ damps and stretches the response so much "
                         f"that the factors mean nothing), got {theta:g}")
    tau = theta * dt
    a0, a1, a2, a3 = 6 / tau**2, 3 / tau, 6 / tau, tau / 2
    a4, a5, a6 = a0 / theta, -a2 / theta, 1 - 3 / theta
    a7, a8 = dt / 2, dt * dt / 6
    # a_{n+1} = a4 (x - u) + a5 v + a6 a
    acc0, acc1 = a4, np.array([-a4, a5, a6])
    L0 = np.array([a8 * acc0, a7 * acc0, acc0])
    L1 = np.vstack([
        np.array([1.0, dt, 2 * a8]) + a8 * acc1,
        np.array([0.0, 1.0, a7]) + a7 * acc1,
        acc1,
    ])
    return Integrator("wilson", float(dt), float(theta), (1 - theta, theta), a0, a1,
                      np.array([a0, a2, 2.0]), np.array([a1, 2.0, a3]), L0, L1)


def newmark(dt: float = 0.002, gamma: float = 0.5, beta: float = 0.25) -> Integrator:
    """Newmark-β method; the default (γ = 1/2, β = 1/4) is the average acceleration rule. ``dt`` in s; ``gamma``
    and ``beta`` dimensionless, of an unconditionally stable scheme only: γ ≥ 1/2 and β ≥ (γ + 1/2)²/4."""
    positive("dt", dt)
    gamma, beta = number("gamma", gamma), number("beta", beta)
    if gamma < 0.5:
        raise InputError(f"gamma: Newmark's scheme is unconditionally stable only for gamma >= 0.5, got {shown(gamma)}")
    if beta < 0.25 * (gamma + 0.5) ** 2 * (1.0 - 1e-12):        # (1 - 1e-12): the bound itself rounds
        raise InputError(f"beta: Newmark's scheme with gamma = {shown(gamma)} is unconditionally stable only for "
                         f"beta >= (gamma + 0.5)²/4 = {0.25 * (gamma + 0.5) ** 2:g}, got {shown(beta)}")
    return _representable(dt, lambda: _newmark(dt, gamma, beta))


def _newmark(dt: float, gamma: float, beta: float) -> Integrator:
    b0, b1, b2 = 1 / (beta * dt * dt), 1 / (beta * dt), 1 / (2 * beta) - 1
    c0, c1, c2 = gamma / (beta * dt), gamma / beta - 1, dt * (gamma / (2 * beta) - 1)
    # x = u_{n+1}; a_{n+1} = b0 (x - u) - b1 v - b2 a; v_{n+1} = v + dt((1-γ) a + γ a_{n+1})
    acc0, acc1 = b0, np.array([-b0, -b1, -b2])
    L0 = np.array([1.0, dt * gamma * acc0, acc0])
    L1 = np.vstack([
        np.zeros(3),
        np.array([0.0, 1.0, dt * (1 - gamma)]) + dt * gamma * acc1,
        acc1,
    ])
    return Integrator("newmark", float(dt), 0.0, (0.0, 1.0), b0, c0,
                      np.array([b0, b1, b2]), np.array([c0, c1, c2]), L0, L1)


def _representable(dt: float, build) -> Integrator:
    """``build()``, or :class:`InputError` naming ``dt`` when the scheme's coefficients (powers of 1/Δt up to
    the second and of Δt) overflow or vanish in double precision."""
    try:
        scheme = build()
    except (ZeroDivisionError, OverflowError):
        scheme = None
    if scheme is None or not all(np.all(np.isfinite(np.asarray(value, dtype=float))) for value in (
            scheme.load_weights, scheme.A_M, scheme.A_C, scheme.m_coef, scheme.c_coef, scheme.L0, scheme.L1)):
        raise InputError(f"dt: {shown(dt)} s is out of the range whose scheme coefficients (1/Δt², Δt², …) double "
                         f"precision can hold")
    return scheme


def make_integrator(method: str = "wilson", dt: float = 0.002, theta: float = WILSON_THETA) -> Integrator:
    """Integrator by name: ``"wilson"`` (θ as given) or ``"newmark"`` (average acceleration)."""
    if method == "wilson":
        return wilson(dt, theta)
    if method == "newmark":
        return newmark(dt)
    raise InputError(f"integrator: unknown method {method!r} (choose from {', '.join(METHODS)})")
