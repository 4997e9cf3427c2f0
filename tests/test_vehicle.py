"""Tests of engine.vehicle: matrices and frequencies from the tables of docs/model.md §2, static loads,
the contact-force output, and momentum balance of the vehicle in coupled runs."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import solve_ivp

from engine.bridge import Bridge, build_bridge_model
from engine.errors import InputError
from engine.integrators import newmark, wilson
from engine.presets import load_vehicle
from engine.road import bump_profile, smooth_profile
from engine.simulation import path_extent, simulate
from engine.vehicle import GRAVITY, sprung_mass

# docs/model.md §2 tables ------------------------------------------------------------
TWO_AXLE = dict(ms=26750.0, Is=154320.0, mu=(700.0, 1100.0), ks=(4e5, 10e5), cs=(10e3, 20e3),
                kt=(1.75e6, 3.5e6), ct=(3e3, 5e3), P=(90e3, 190e3), spacing=4.5, x_cg=3.07)
TRUCK = dict(ms=25200.0, Is=86410.0, mu=(700.0, 1100.0), ks=(4e5, 10e5), cs=(10e3, 20e3),
             kt=(1.75e6, 3.5e6), ct=(3e3, 5e3), P=(90e3, 180e3), offsets=(0.0, 4.8), x_cg=3.22)
TRAILER = dict(ms=30700.0, Is=112440.0, mu=(1100.0,) * 3, ks=(10e5,) * 3, cs=(20e3,) * 3,
               kt=(3.5e6,) * 3, ct=(5e3,) * 3, P=(120e3, 110e3, 110e3), offsets=(8.4, 12.8, 14.1),
               x_cg=8.4 + 3.26)


def _body_model(ms, Is, mu, ks, cs, kt, ct, offsets, x_cg, **_):
    """Bounce–pitch–axle-hop model written out entry by entry.

    DOFs (y_s, θ, y_u1..y_un), θ positive front-up; axle i is a_i = x_cg − offset_i
    ahead of the centre of gravity, so the suspension stretch is y_s + a_i θ − y_ui.
    Returns (M, C, K) on a rigid road.
    """
    n = len(mu)
    a = x_cg - np.asarray(offsets, float)
    M = np.diag([ms, Is, *mu])

    def assemble(s, t):
        s, t = np.asarray(s, float), np.asarray(t, float)
        K = np.zeros((n + 2, n + 2))
        K[0, 0] = s.sum()
        K[0, 1] = K[1, 0] = np.sum(s * a)
        K[1, 1] = np.sum(s * a**2)
        for i in range(n):
            K[0, 2 + i] = K[2 + i, 0] = -s[i]
            K[1, 2 + i] = K[2 + i, 1] = -s[i] * a[i]
            K[2 + i, 2 + i] = s[i] + t[i]
        return K

    return M, assemble(cs, ct), assemble(ks, kt)


def _two_axle_reference():
    return _body_model(offsets=(0.0, TWO_AXLE["spacing"]), **TWO_AXLE)


def _block(*mats):
    return scipy.linalg.block_diag(*mats)


def _five_axle_reference():
    """Truck and trailer independent (drawbar carries no vertical force); engine DOF order:
    bodies first (y_s1, θ1, y_s2, θ2), then the 5 axles."""
    Mt, Ct, Kt = _body_model(**TRUCK)
    Mr, Cr, Kr = _body_model(**TRAILER)
    order = [0, 1, 4, 5, 2, 3, 6, 7, 8]   # block-diag order (ys1, θ1, yu1, yu2, ys2, θ2, yu3..5) → engine order
    return tuple(_block(a, b)[np.ix_(order, order)] for a, b in ((Mt, Mr), (Ct, Cr), (Kt, Kr)))


def _freqs(M, K):
    return np.sqrt(scipy.linalg.eigh(K, M, eigvals_only=True)) / (2 * np.pi)


# ---------------------------------------------------------------------------
# frequencies and matrices
# ---------------------------------------------------------------------------
def test_sprung_mass_frequency_exact():
    for m, k in ((20000.0, 3.158e6), (1234.5, 6.7e5)):
        veh = sprung_mass(m, k, 100.0)
        assert veh.frequencies_hz.shape == (1,)
        assert veh.frequencies_hz[0] == pytest.approx(np.sqrt(k / m) / (2 * np.pi), rel=1e-14)
        assert veh.static_loads[0] == pytest.approx(m * GRAVITY, rel=1e-15)
    preset = load_vehicle("sprung-mass")
    assert preset.frequencies_hz[0] == pytest.approx(2.0, abs=1e-3)
    M, C, K = preset.matrices
    assert C[0, 0] / (2 * np.sqrt(K[0, 0] * M[0, 0])) == pytest.approx(0.0995, abs=1e-3)


def test_two_axle_frequencies_from_independent_model():
    veh = load_vehicle("2-axle")
    M, C, K = _two_axle_reference()
    ref = _freqs(M, K)
    assert veh.frequencies_hz.shape == (4,)
    assert np.allclose(veh.frequencies_hz, ref, rtol=1e-12)
    # the matrices themselves, in the engine's DOF order (y_s, θ, y_u1, y_u2)
    Me, Ce, Ke = veh.matrices
    assert np.allclose(Me, M, rtol=1e-14) and np.allclose(Ce, C, rtol=1e-14) and np.allclose(Ke, K, rtol=1e-14)
    # plausibility of the numbers themselves: body bounce/pitch ~1 Hz, axle hop ~9-10 Hz
    assert 0.5 < ref[0] < ref[1] < 2.0 and 8.0 < ref[2] < ref[3] < 12.0


def test_five_axle_frequencies_from_independent_model():
    veh = load_vehicle("5-axle")
    M, C, K = _five_axle_reference()
    assert veh.n_dof == 9
    assert np.allclose(veh.frequencies_hz, _freqs(M, K), rtol=1e-12)
    Me, Ce, Ke = veh.matrices
    assert np.allclose(Me, M, rtol=1e-14) and np.allclose(Ce, C, rtol=1e-14) and np.allclose(Ke, K, rtol=1e-14)


def test_moving_force_has_no_dofs():
    veh = load_vehicle("moving-force")
    assert veh.n_dof == 0 and veh.frequencies_hz.size == 0
    assert veh.static_loads.tolist() == [280e3]


def test_static_loads_and_geometry_match_spec():
    two = load_vehicle("2-axle")
    assert two.static_loads.tolist() == [90e3, 190e3]
    assert two.axle_offsets.tolist() == [0.0, 4.5]
    five = load_vehicle("5-axle")
    assert five.static_loads.tolist() == [90e3, 180e3, 120e3, 110e3, 110e3]
    assert np.allclose(np.diff(five.axle_offsets), [4.8, 3.6, 4.4, 1.3])
    assert [b.x_cg for b in five.bodies] == pytest.approx([3.22, 11.66])
    assert two.bodies[0].x_cg == pytest.approx(3.07)


@pytest.mark.parametrize("spec, offsets", [(TWO_AXLE, (0.0, 4.5)), (TRUCK, TRUCK["offsets"]),
                                           (TRAILER, TRAILER["offsets"])])
def test_centre_of_gravity_follows_static_load_split(spec, offsets):
    """The model's x_cg choice (docs/model.md §2): body load at each axle = P_i − m_ui·g; lever rule gives x_cg (±0.01 m)."""
    body_loads = np.array(spec["P"]) - GRAVITY * np.array(spec["mu"])
    x_cg = np.sum(body_loads * np.array(offsets)) / body_loads.sum()
    assert x_cg == pytest.approx(spec["x_cg"], abs=0.01)


def test_vehicle_validation():
    with pytest.raises(InputError, match="m"):
        sprung_mass(0.0, 1e5, 0.0)
    with pytest.raises(InputError, match="k"):
        sprung_mass(1e3, -1.0, 0.0)


# ---------------------------------------------------------------------------
# contact forces
# ---------------------------------------------------------------------------
SMALL = Bridge(spans=(6.0, 6.0), element_length=1.0)


@pytest.fixture(scope="module")
def small():
    return build_bridge_model(SMALL)


@pytest.mark.parametrize("name", ["2-axle", "5-axle", "sprung-mass"])
def test_contact_forces_static_while_on_smooth_approach(small, name):
    """Smooth rigid road, vehicle at rest in static equilibrium: no dynamics until an axle reaches the deck."""
    veh = load_vehicle(name)
    speed, approach = 20.0, 30.0
    integ = wilson(0.005)
    road = smooth_profile(*path_extent(small.length, veh, speed, approach, integ.dt))
    run = simulate(small, veh, speed, road, approach=approach, integrator=integ)
    before = run.front_position < 0.0      # no axle has reached the deck (the front is the first)
    assert np.count_nonzero(before) > 100
    assert np.all(run.contact_forces[0, before] == veh.static_loads)
    assert np.all(run.vehicle_displacements[0, before] == 0.0)
    assert np.all(run.moments[0, before] == 0.0)
    # once on the deck the bridge deflects and the tyre forces change
    after = run.front_position > 3.0
    assert np.max(np.abs(run.contact_forces[0, after] - veh.static_loads)) > 1.0
    assert np.min(run.deflection[0, after]) < 0.0


@pytest.mark.parametrize("name", ["2-axle", "5-axle"])
def test_vehicle_alone_over_bump_matches_ode_solution(small, name):
    """Bump on the approach (the vehicle never reaches the deck during the check):
    contact forces vs an independent ODE integration of M ÿ + C ẏ + K y = f_road."""
    veh = load_vehicle(name)
    if name == "2-axle":
        M, C, K = _two_axle_reference()
    else:
        M, C, K = _five_axle_reference()
    speed, approach, height, length, start = 15.0, 40.0, 0.02, 2.0, -38.0
    integ = newmark(0.001)
    x0, x1 = path_extent(small.length, veh, speed, approach, integ.dt)
    road = bump_profile(height, length, x0, x1, position=start, spacing=0.005)
    run = simulate(small, veh, speed, road, approach=approach, integrator=integ)

    kt, ct = veh.tyre_stiffness, veh.tyre_damping
    offsets = veh.axle_offsets
    n_v = veh.n_dof
    axle_dof = np.arange(n_v - veh.n_axles, n_v)

    def bump(x):
        s = (x - start) / length
        inside = (s >= 0) & (s <= 1)
        r = np.where(inside, 0.5 * height * (1 - np.cos(2 * np.pi * s)), 0.0)
        dr = np.where(inside, 0.5 * height * 2 * np.pi / length * np.sin(2 * np.pi * s), 0.0)
        return r, dr

    Minv = np.linalg.inv(M)

    def rhs(t, z):
        y, yd = z[:n_v], z[n_v:]
        r, dr = bump(-approach + speed * t - offsets)
        f = np.zeros(n_v)
        f[axle_dof] = kt * r + ct * speed * dr
        return np.concatenate([yd, Minv @ (f - C @ yd - K @ y)])

    check = run.front_position < 0.0   # vehicle on the rigid approach only
    t = run.time[check]
    sol = solve_ivp(rhs, (0, t[-1]), np.zeros(2 * n_v), t_eval=t, rtol=1e-10, atol=1e-12,
                    method="DOP853", max_step=0.002)
    y, yd = sol.y[:n_v].T, sol.y[n_v:].T
    r, dr = bump(run.axle_positions[check])
    ref = veh.static_loads + kt * (r - y[:, axle_dof]) + ct * (speed * dr - yd[:, axle_dof])
    got = run.contact_forces[0, check]
    dyn = np.max(np.abs(ref - veh.static_loads))
    assert dyn > 5e3                                    # the bump really excites the vehicle
    assert np.max(np.abs(got - ref)) < 0.01 * dyn       # Δt = 1 ms, road sampled at 5 mm
    assert np.max(np.abs(run.vehicle_displacements[0, check] - y)) < 0.01 * np.max(np.abs(y))


def _vertical_mass_row(veh):
    """Row vector m such that m·v is the vehicle's total vertical momentum (pitch excluded)."""
    n = veh.n_dof
    m_vert = np.zeros(n)
    M = veh.matrices[0]
    for b in range(len(veh.bodies)):
        m_vert[2 * b] = M[2 * b, 2 * b]
    m_vert[veh.axle_dof] = [a.unsprung_mass for a in veh.axles]
    return m_vert


@pytest.mark.parametrize("name", ["2-axle", "5-axle", "sprung-mass"])
def test_tyre_forces_balance_vehicle_momentum(small, name):
    """Rigorous discrete identity (Newmark average acceleration, equilibrium at every step):

    the suspension forces are internal, so Σ_j m_j ÿ_j = Σ_i (F_i − P_i) (vertical) and, about a
    body's CG, I θ̈ + Σ_(axles of the body) m_ui a_i ÿ_ui = Σ a_i (F_i − P_i). With the trapezoidal
    velocity update v_{n+1} − v_n = Δt(a_n + a_{n+1})/2 the momentum change over a step equals the
    trapezoidal impulse of the output contact forces — to round-off, for a crossing with a bump on
    the deck (so the deck motion under the tyres enters the contact forces).
    """
    veh = load_vehicle(name)
    speed, approach = 12.0, 4.0
    integ = newmark(0.002)
    x0, x1 = path_extent(small.length, veh, speed, approach, integ.dt)
    road = bump_profile(0.01, 1.0, x0, x1, position=4.3)
    run = simulate(small, veh, speed, road, approach=approach, integrator=integ)
    dt = integ.dt
    F = run.contact_forces[0] - veh.static_loads            # (n_t, n_axles)
    V = run.vehicle_velocities[0]
    scale = np.max(np.abs(F)) * dt
    assert np.max(np.abs(F)) > 1e3

    m_vert = _vertical_mass_row(veh)
    impulse = 0.5 * dt * (F[1:] + F[:-1]).sum(axis=1)
    dp = np.diff(V @ m_vert)
    assert np.max(np.abs(dp - impulse)) < 1e-8 * scale

    for b, body in enumerate(veh.bodies):
        axles = [i for i, a in enumerate(veh.axles) if a.body == b]
        lever = np.array([body.x_cg - veh.axles[i].offset for i in axles])
        mom = body.pitch_inertia * V[:, 2 * b + 1] + V[:, veh.axle_dof[axles]] @ (
            lever * np.array([veh.axles[i].unsprung_mass for i in axles]))
        ang_impulse = 0.5 * dt * ((F[1:, axles] + F[:-1, axles]) @ lever)
        assert np.max(np.abs(np.diff(mom) - ang_impulse)) < 1e-8 * scale * np.max(np.abs(lever))

    # Wilson-θ enforces equilibrium at t + θΔt only: the same balance holds approximately
    run_w = simulate(small, veh, speed, road, approach=approach, integrator=wilson(0.002))
    Fw = run_w.contact_forces[0] - veh.static_loads
    p_w = run_w.vehicle_velocities[0] @ m_vert
    total = 0.5 * dt * np.cumsum((Fw[1:] + Fw[:-1]).sum(axis=1))
    assert np.max(np.abs(p_w[1:] - total)) < 0.02 * np.max(np.abs(p_w))


def test_static_moments_superpose_axle_loads_at_their_positions():
    """2-axle truck on a 15 m simple span: static mid-span moment = Σ P_i·m(x_i), with the rear
    axle 4.5 m behind the front, m(a) = a/2 (a ≤ L/2), (L − a)/2 beyond, 0 off the deck.
    Δt and speed chosen so that every axle position is a node (0.5 m steps): FE exact there."""
    span = 15.0
    model = build_bridge_model(Bridge(spans=(span,), element_length=0.5))
    veh = load_vehicle("2-axle")
    speed, integ = 25.0, wilson(0.02)          # 0.5 m per step
    road = smooth_profile(*path_extent(span, veh, speed, 3.0, integ.dt))
    run = simulate(model, veh, speed, road, approach=3.0, integrator=integ)
    X = run.axle_positions
    assert np.allclose(X[:, 0] - X[:, 1], 4.5)
    assert np.allclose(X[:, 0], run.front_position)
    infl = np.where((X >= 0) & (X <= span), np.where(X <= span / 2, X / 2, (span - X) / 2), 0.0)
    expected = infl @ veh.static_loads
    assert np.allclose(run.static_moments[:, 15], expected, rtol=0, atol=1e-9 * expected.max())
    # maximum: front axle at mid-span is not the worst; rear (190 kN) at mid-span with front at 12 m
    assert expected.max() == pytest.approx(190e3 * 7.5 / 2 + 90e3 * 3.0 / 2)
    assert run.static_moments[:, 15].max() == pytest.approx(expected.max(), rel=1e-9)
