"""Tests of engine.integrators on a single-DOF oscillator m ü + c u̇ + k u = f.

References are exact solutions of the oscillator and a textbook (Bathe) Wilson-θ
step written out independently here.
"""

from __future__ import annotations

import numpy as np
import pytest

from engine.errors import InputError
from engine.integrators import WILSON_THETA, newmark, wilson

MASS = 2.0
OMEGA = 2.0 * np.pi * 1.3  # rad/s


def _sdof(zeta=0.0, omega=OMEGA, mass=MASS):
    M = np.array([[mass]])
    K = np.array([[mass * omega**2]])
    C = np.array([[2.0 * zeta * omega * mass]])
    return M, C, K


def _run(integrator, M, C, K, u0, v0, n_steps, force=0.0):
    """March n_steps; returns arrays u, v, a of length n_steps + 1 (index 0 = initial state)."""
    f = np.array([force])
    a0 = (f - C @ np.array([v0]) - K @ np.array([u0])) / M[0, 0]   # consistent initial acceleration
    state = (np.array([u0], float), np.array([v0], float), a0)
    out = np.empty((n_steps + 1, 3))
    out[0] = [state[0][0], state[1][0], state[2][0]]
    for n in range(n_steps):
        state = integrator.step(M, C, K, f, f, state)
        out[n + 1] = [state[0][0], state[1][0], state[2][0]]
    return out[:, 0], out[:, 1], out[:, 2]


def _exact(t, zeta, u0, v0, force=0.0, omega=OMEGA, mass=MASS):
    """Exact displacement and velocity of the (under-)damped oscillator with a constant force."""
    u_static = force / (mass * omega**2)
    wd = omega * np.sqrt(1.0 - zeta**2)
    s = zeta * omega
    A = u0 - u_static
    B = (v0 + s * A) / wd
    e = np.exp(-s * t)
    u = u_static + e * (A * np.cos(wd * t) + B * np.sin(wd * t))
    v = e * ((-s * A + wd * B) * np.cos(wd * t) + (-s * B - wd * A) * np.sin(wd * t))
    return u, v


# ---------------------------------------------------------------------------
# order of accuracy
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("make", [wilson, newmark], ids=["wilson", "newmark"])
@pytest.mark.parametrize(
    "zeta, u0, v0, force",
    [(0.0, 0.01, 0.0, 0.0), (0.08, 0.01, 0.3, 0.0), (0.05, 0.0, 0.0, 40.0)],
    ids=["free-undamped", "free-damped", "step-load-damped"],
)
def test_second_order_convergence(make, zeta, u0, v0, force):
    """Error at a fixed time T shrinks as Δt²: observed order from three step sizes in (1.8, 2.3)."""
    T = 2.37  # ~3 periods, not a special phase
    M, C, K = _sdof(zeta)
    errors = []
    for n_steps in (150, 300, 600):
        dt = T / n_steps
        u, v, _ = _run(make(dt), M, C, K, u0, v0, n_steps, force)
        ue, ve = _exact(T, zeta, u0, v0, force)
        # energy-like error norm: insensitive to where in the cycle T falls
        errors.append(np.hypot(u[-1] - ue, (v[-1] - ve) / OMEGA))
    errors = np.array(errors)
    orders = np.log2(errors[:-1] / errors[1:])
    assert np.all((orders > 1.8) & (orders < 2.3)), (errors, orders)
    # and the solution is actually close (the schemes are consistent, not just convergent)
    scale = max(abs(u0), abs(v0) / OMEGA, force / K[0, 0])
    assert errors[-1] < 1e-2 * scale


def test_order_test_detects_a_first_order_scheme():
    """Sanity check of the order measurement: Newmark with γ = 0.6 (first order) fails it."""
    M, C, K = _sdof(0.0)
    T = 2.37
    errors = []
    for n_steps in (150, 300, 600):
        u, v, _ = _run(newmark(T / n_steps, gamma=0.6, beta=0.3025), M, C, K, 0.01, 0.0, n_steps)
        ue, ve = _exact(T, 0.0, 0.01, 0.0)
        errors.append(np.hypot(u[-1] - ue, (v[-1] - ve) / OMEGA))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders < 1.3), orders


# ---------------------------------------------------------------------------
# independent textbook Wilson-θ step
# ---------------------------------------------------------------------------
def _bathe_wilson_step(m, c, k, f0, f1, u, v, a, dt, theta):
    """Wilson-θ as in Bathe, *Finite Element Procedures*, Table 9.2 (scalar)."""
    tau = theta * dt
    a0, a1 = 6.0 / tau**2, 3.0 / tau
    a2, a3 = 2.0 * a1, tau / 2.0
    a4, a5, a6 = a0 / theta, -a2 / theta, 1.0 - 3.0 / theta
    a7, a8 = dt / 2.0, dt * dt / 6.0
    k_hat = k + a0 * m + a1 * c
    r_hat = f0 + theta * (f1 - f0) + m * (a0 * u + a2 * v + 2.0 * a) + c * (a1 * u + 2.0 * v + a3 * a)
    u_tau = r_hat / k_hat
    a_new = a4 * (u_tau - u) + a5 * v + a6 * a
    v_new = v + a7 * (a_new + a)
    u_new = u + dt * v + a8 * (a_new + 2.0 * a)
    return u_new, v_new, a_new


@pytest.mark.parametrize("theta", [WILSON_THETA, 1.4, 2.0])
def test_wilson_matches_textbook_algorithm(theta):
    m, c, k, dt = 3.0, 1.7, 250.0, 0.013
    f = 10.0 * np.sin(np.arange(60) * 0.37)  # a varying load history
    integ = wilson(dt, theta)
    M, C, K = np.array([[m]]), np.array([[c]]), np.array([[k]])
    ref = (0.02, -0.1, (f[0] - c * -0.1 - k * 0.02) / m)
    state = tuple(np.array([x]) for x in ref)
    for n in range(len(f) - 1):
        ref = _bathe_wilson_step(m, c, k, f[n], f[n + 1], *ref, dt, theta)
        state = integ.step(M, C, K, np.array([f[n]]), np.array([f[n + 1]]), state)
        for got, want in zip(state, ref):
            assert got[0] == pytest.approx(want, rel=1e-11, abs=1e-13)


# ---------------------------------------------------------------------------
# stability at large ω·Δt
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("omega_dt", [0.5, 100.0, 1000.0])
def test_newmark_stable_and_energy_conserving(omega_dt):
    """Average acceleration: ½mv² + ½ku² is an exact invariant of undamped free vibration."""
    M, C, K = _sdof(0.0)
    u, v, _ = _run(newmark(omega_dt / OMEGA), M, C, K, 0.01, 0.05, 1000)
    energy = 0.5 * MASS * v**2 + 0.5 * K[0, 0] * u**2
    assert np.max(np.abs(energy / energy[0] - 1.0)) < 1e-10
    amplitude = np.sqrt(2.0 * energy[0] / K[0, 0])
    assert np.max(np.abs(u)) <= amplitude * (1.0 + 1e-10)


def _wilson_first_step_free(u0, omega_dt, theta):
    """u1/u0 of Wilson-θ from rest-velocity initial displacement, derived by hand.

    With v0 = 0 and a0 = −ω²u0 the θ-point equilibrium gives
    u_τ = u0 (1 − Ω_τ²/3)/(1 + Ω_τ²/6), Ω_τ = θΩ; then a_τ = −ω²u_τ,
    a1 = a0 + (a_τ − a0)/θ and u1 = u0 + Δt²(a1 + 2a0)/6.
    For large Ω this is ≈ u0·Ω²(1/(2θ) − 1/2): the well-known displacement
    *overshoot* of Wilson-θ (Hilber & Hughes 1978), ≈ −0.148 Ω² u0 for θ = 1.420815.
    """
    W2 = (theta * omega_dt) ** 2
    u_tau = u0 * (1.0 - W2 / 3.0) / (1.0 + W2 / 6.0)
    # in units of ω² (dt² ω² = Ω²)
    a0 = -u0
    a_tau = -u_tau
    a1 = a0 + (a_tau - a0) / theta
    return u0 + omega_dt**2 * (a1 + 2.0 * a0) / 6.0


@pytest.mark.parametrize("omega_dt", [100.0, 1000.0])
def test_wilson_stable_at_large_omega_dt(omega_dt):
    """Bounded response for ω·Δt = 100 and 1000 over 1000 steps.

    Wilson-θ overshoots on the first step from an initial displacement (by a
    factor ∝ Ω², derived in ``_wilson_first_step_free``), so "bounded" means:
    the first step equals the hand-derived overshoot, no later step exceeds it,
    and the response then decays geometrically (spectral radius < 1).
    """
    M, C, K = _sdof(0.0)
    u0 = 0.01
    u, v, _ = _run(wilson(omega_dt / OMEGA), M, C, K, u0, 0.0, 1000)
    assert u[1] == pytest.approx(_wilson_first_step_free(u0, omega_dt, WILSON_THETA), rel=1e-9)
    assert np.all(np.isfinite(u))
    assert np.max(np.abs(u[2:])) <= np.abs(u[1])
    # geometric decay after the first step
    assert np.max(np.abs(u[100:])) < 1e-12 * np.abs(u[1])
    # a velocity initial condition: no growth either
    u, v, _ = _run(wilson(omega_dt / OMEGA), M, C, K, 0.0, 0.05, 1000)
    assert np.all(np.isfinite(u)) and np.max(np.abs(u[100:])) < 1e-12 * np.max(np.abs(u))


def _wilson_amplification(omega_dt, theta):
    """Amplification matrix of the textbook Wilson-θ step (unit mass, unit ω, no load), columns (u, v, a)."""
    dt = omega_dt
    cols = []
    for e in np.eye(3):
        cols.append(_bathe_wilson_step(1.0, 0.0, 1.0, 0.0, 0.0, *e, dt, theta))
    return np.array(cols).T


@pytest.mark.parametrize("omega_dt", [2.0, 10.0, 100.0, 1000.0])
def test_wilson_dissipates_high_frequencies(omega_dt):
    """θ = 1.420815 damps large ω·Δt: the energy falls at the rate of the spectral radius ρ < 1."""
    A = _wilson_amplification(omega_dt, WILSON_THETA)
    rho = np.max(np.abs(np.linalg.eigvals(A)))
    assert rho < 0.9
    M, C, K = _sdof(0.0)
    u, v, _ = _run(wilson(omega_dt / OMEGA), M, C, K, 0.01, 0.0, 60)
    energy = 0.5 * MASS * v**2 + 0.5 * K[0, 0] * u**2
    # observed decay over 40 steps matches ρ^(2·40) within a factor 100 either way
    ratio = energy[60] / energy[20]
    assert ratio < 1e-3
    assert 1e-2 * rho**80 < ratio < 1e2 * rho**80


def test_wilson_nearly_conservative_at_small_omega_dt():
    """Numerical damping is negligible when ω·Δt ≪ 1 (it vanishes like (ω·Δt)³)."""
    M, C, K = _sdof(0.0)
    dt = 0.01 / OMEGA
    n = int(round(2 * np.pi / 0.01))  # one period
    u, v, _ = _run(wilson(dt), M, C, K, 0.01, 0.0, n)
    energy = 0.5 * MASS * v**2 + 0.5 * K[0, 0] * u**2
    assert abs(energy[-1] / energy[0] - 1.0) < 1e-4
    assert energy[-1] < energy[0]  # but dissipative, not amplifying


# ---------------------------------------------------------------------------
# input validation
# ---------------------------------------------------------------------------
def test_wilson_rejects_unstable_theta():
    with pytest.raises(InputError, match="theta"):
        wilson(0.002, theta=1.3)


@pytest.mark.parametrize("dt", [0.0, -0.001])
@pytest.mark.parametrize("make", [wilson, newmark], ids=["wilson", "newmark"])
def test_rejects_non_positive_dt(make, dt):
    with pytest.raises(InputError, match="dt"):
        make(dt)


@pytest.mark.parametrize("gamma, beta, field", [(0.4, 0.25, "gamma"), (float("nan"), 0.25, "gamma"),
                                                (0.5, 0.0, "beta"), (0.5, -1.0, "beta"), (0.6, 0.25, "beta")])
def test_newmark_takes_only_an_unconditionally_stable_gamma_and_beta(gamma, beta, field):
    """γ ≥ 1/2 and β ≥ (γ + 1/2)²/4, or an error naming the parameter (not a division by zero reported as dt)."""
    with pytest.raises(InputError, match=f"^{field}: "):
        newmark(0.002, gamma, beta)


def test_newmark_at_its_stability_bound_is_stable():
    """β = (γ + 1/2)²/4 exactly, γ = 0.6: the free response of an undamped oscillator stays bounded over many
    periods at a large ω Δt (the scheme's spectral radius is at most 1)."""
    scheme = newmark(0.01, 0.6, 0.25 * 1.1 ** 2)
    omega = 2000.0                                            # ω Δt = 20
    M, C, K = np.eye(1), np.zeros((1, 1)), np.array([[omega ** 2]])
    state = (np.ones(1), np.zeros(1), -omega ** 2 * np.ones(1))
    for _ in range(2000):
        state = scheme.step(M, C, K, np.zeros(1), np.zeros(1), state)
    assert np.all(np.isfinite(state[0])) and abs(state[0][0]) <= 1.0 + 1e-9
