"""A constant force crossing a simply supported beam: FE + time stepping vs Frýba's modal series
(engine.references, derived here; a sprung mass against an independent modal model at the end).

Derivation of the reference (downward force P, w upward positive):
    μ w_tt + EI w_xxxx = −P δ(x − vt),   0 ≤ vt ≤ L,
with w = Σ q_n(t) sin(nπx/L) and orthogonality (∫ sin² = L/2):
    q̈_n + ω_n² q_n = −(2P/(μL)) sin(Ω_n t),   ω_n = (nπ/L)² sqrt(EI/μ),  Ω_n = nπv/L.
From rest:  q_n = −(2P/(μL)) [sin Ω_n t − (Ω_n/ω_n) sin ω_n t] / (ω_n² − Ω_n²),
so w(L/2, t) = Σ q_n sin(nπ/2) and M(L/2, t) = EI w'' = −EI Σ (nπ/L)² q_n sin(nπ/2).
"""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from engine import references
from engine.bridge import Bridge, build_bridge_model
from engine.integrators import newmark, wilson
from engine.road import smooth_profile
from engine.simulation import path_extent, simulate, static_moment_history
from engine.vehicle import moving_force

L, E, I, MU = 15.0, 35e9, 0.5273, 28125.0
EI = E * I
P = 280e3
MID = 15  # node at x = 7.5 m (element length 0.5 m)


@pytest.fixture(scope="module")
def model():
    return build_bridge_model(Bridge(spans=(L,), element_length=0.5, damping_ratio=0.0))


def fryba_midspan_deflection(t, v, n_modes=40):
    return references.moving_force_midspan_deflection(t, v, P, L, EI, MU, n_modes)


def fryba_midspan_moment(t, v, n_modes=400):
    return references.moving_force_midspan_moment(t, v, P, L, EI, MU, n_modes)


def _run(model, v, integrator):
    veh = moving_force(P)
    x0, x1 = path_extent(L, veh, v, 0.0, integrator.dt)
    return simulate(model, veh, v, smooth_profile(x0, x1), approach=0.0, integrator=integrator)


def test_reference_series_is_sane():
    """Very slow crossing: the series tends to the static deflection P·L³/(48EI) at mid-span."""
    v = 0.001  # Ω1/ω1 ~ 6e-6: the dynamic term is negligible
    t = np.array([L / 2 / v])
    assert fryba_midspan_deflection(t, v, 200)[0] == pytest.approx(-P * L**3 / (48 * EI), rel=1e-5)
    # and the number of modes is enough: 40 vs 80 modes differ by < 1e-4 of the peak at 40 m/s
    t = np.linspace(0, L / 40, 200)
    a, b = fryba_midspan_deflection(t, 40, 40), fryba_midspan_deflection(t, 40, 80)
    assert np.max(np.abs(a - b)) < 1e-4 * np.max(np.abs(b))


@pytest.mark.parametrize("v", [20.0, 40.0])
def test_midspan_deflection_matches_fryba(model, v):
    """Whole time on the beam, default Wilson-θ Δt = 0.002 s: within 1 % of the peak deflection."""
    run = _run(model, v, wilson())
    t, x = run.time, run.front_position
    assert x[0] == 0.0 and x[-1] >= L
    on = x <= L
    ref = fryba_midspan_deflection(t[on], v)
    w = run.deflection[0, on, MID]
    peak = np.max(np.abs(ref))
    assert peak > 1.0e-3  # ~1.2-1.3 mm: the dynamic peak exceeds the static P·L³/(48EI) = 1.15 mm
    assert np.max(np.abs(w - ref)) < 0.01 * peak
    # downward while the force is on the middle half (sign convention; near the supports
    # higher modes and the free vibration can lift mid-span slightly, in the series too)
    middle = (x[on] > L / 4) & (x[on] < 3 * L / 4)
    assert np.all(w[middle] < 0) and np.all(ref[middle] < 0)
    # peak dynamic increment is captured: FE peak within 1 % of the series peak
    assert np.min(w) == pytest.approx(np.min(ref), rel=0.01)


@pytest.mark.parametrize("v", [20.0, 40.0])
def test_deflection_error_shrinks_with_time_step(model, v):
    """The 1 % above is time-discretisation dominated: Δt = 0.0005 s is ~4x closer (Newmark too)."""
    errs = {}
    for name, integ in (("w2", wilson(0.002)), ("w05", wilson(0.0005)), ("n05", newmark(0.0005))):
        run = _run(model, v, integ)
        on = run.front_position <= L
        ref = fryba_midspan_deflection(run.time[on], v)
        errs[name] = np.max(np.abs(run.deflection[0, on, MID] - ref)) / np.max(np.abs(ref))
    assert errs["w05"] < 0.4 * errs["w2"]
    assert errs["w05"] < 2e-3 and errs["n05"] < 2e-3


def _between_node_correction(x, le=0.5, node=MID):
    """Static FE error of the nodal moment at ``node`` for a unit load at x (see test_bridge):
    half the fixed-end moment of the loaded element if x lies inside an element adjacent to node."""
    out = np.zeros_like(x)
    e = np.floor(x / le + 1e-12)
    ap = x - e * le
    bp = le - ap
    inside = (ap > 1e-12) & (bp > 1e-12)
    left = inside & (e == node)          # node is the element's left end
    right = inside & (e == node - 1)     # node is the element's right end
    out[left] = 0.5 * (ap * bp**2 / le**2)[left]
    out[right] = 0.5 * (ap**2 * bp / le**2)[right]
    return out


@pytest.mark.parametrize("v", [20.0, 40.0])
def test_static_moments_follow_the_influence_line(model, v):
    run = _run(model, v, wilson())
    x = run.front_position
    on = x <= L
    exact = P * np.where(x <= L / 2, x / 2, (L - x) / 2)
    expected = np.where(on, exact + P * _between_node_correction(x), 0.0)
    assert np.allclose(run.static_moments[:, MID], expected, rtol=0, atol=1e-9 * P * L)
    # a moving force has no dynamics: the contact force is P throughout
    assert np.all(run.contact_forces == P)
    assert run.vehicle_displacements.shape[-1] == 0


def test_static_histories_are_formed_when_first_read_and_travel_pickled_with_the_run(model):
    run = _run(model, 20.0, wilson())
    assert "shears" not in run.static_histories.__dict__       # not formed by the run itself
    shears = run.static_shears
    assert np.array_equal(shears, static_moment_history(model, moving_force(P), run.axle_positions, "shear"))
    copy = pickle.loads(pickle.dumps(run))                     # a background run's result, without the model
    assert not hasattr(copy.static_histories, "model")
    assert np.array_equal(copy.static_moments, run.static_moments) and np.array_equal(copy.static_shears, shears)


@pytest.mark.parametrize("v", [20.0, 40.0])
def test_midspan_moment_matches_fryba(model, v):
    """Moments converge more slowly (series ~1/n², FE modes above ~15 inaccurate): 2.5 % of peak.

    The local static error of the nodal moment when the force is inside one of the two
    elements next to mid-span (derived in test_bridge) is removed from the FE value first.
    """
    run = _run(model, v, wilson())
    x = run.front_position
    on = x <= L
    ref = fryba_midspan_moment(run.time[on], v)
    fe = run.moments[0, on, MID] - P * _between_node_correction(x[on])
    peak = np.max(np.abs(ref))
    assert 0.9 * P * L / 4 < peak < 1.3 * P * L / 4  # of the order of the static P·L/4
    assert np.max(np.abs(fe - ref)) < 0.025 * peak


# ---------------------------------------------------------------------------
# a moving sprung mass: the coupling itself, against an independent modal model
# ---------------------------------------------------------------------------
def test_sprung_mass_crossing_matches_independent_modal_model(model):
    from engine.vehicle import sprung_mass

    m, k, c, v = 20000.0, 1.2632e7, 50e3, 25.0   # 4 Hz oscillator, 20 t on a 422 t span
    veh = sprung_mass(m, k, c)
    integ = wilson()
    run = simulate(model, veh, v, smooth_profile(*path_extent(L, veh, v, 0.0, integ.dt)),
                   approach=0.0, integrator=integ)
    on = run.front_position <= L
    t = run.time[on]
    w_ref, y_ref, F_ref = references.sprung_mass_crossing(t, v, m, k, c, L, EI, MU)
    w = run.deflection[0, on, MID]
    peak = np.max(np.abs(w_ref))
    assert np.max(np.abs(w - w_ref)) < 0.01 * peak
    assert np.max(np.abs(run.vehicle_displacements[0, on, 0] - y_ref)) < 0.01 * np.max(np.abs(y_ref))
    P = veh.static_loads[0]
    dyn = np.max(np.abs(F_ref - P))
    assert dyn > 0.01 * P
    assert np.max(np.abs(run.contact_forces[0, on, 0] - F_ref)) < 0.05 * dyn
    # the interaction matters at this level: a constant force m·g is > 3 % off
    mf = simulate(model, moving_force(P), v, smooth_profile(*path_extent(L, veh, v, 0.0, integ.dt)),
                  approach=0.0, integrator=integ)
    assert np.max(np.abs(mf.deflection[0, on, MID] - w_ref)) > 0.03 * peak
