"""Modal truncation with static correction: exact statics for every cut-off, the default cut-off
within 1e-3 of all modes on the published study's cases, and the ``modes`` setting."""

from __future__ import annotations

import numpy as np
import pytest

from engine import kernel
from engine.bridge import build_bridge_model
from engine.errors import InputError
from engine.factors import factor_values, static_envelope
from engine.integrators import wilson
from engine.march import _kernel_inputs, make_crossing
from engine.modal import AUTO_STEPS_PER_PERIOD, ModalBasis, mode_count, modal_basis
from engine.presets import load_bridge, load_vehicle
from engine.road import iso8608_profiles, smooth_profile
from engine.simulation import moment_envelope, path_extent, simulate

PAPER = [("simply-supported-15", "2-axle"), ("simply-supported-15", "5-axle"),
         ("continuous-2x15", "2-axle"), ("continuous-2x15", "5-axle")]


@pytest.fixture(scope="module")
def two_span():
    return build_bridge_model(load_bridge("continuous-2x15"))


@pytest.mark.parametrize("cut_off", [1, 3, 12, 60, 118])
def test_static_loads_are_exact_for_every_cut_off(two_span, cut_off):
    """Kept modes statically loaded (η = Ω⁻² ψᵀ f) plus the residual influence lines give K⁻¹'s moments
    and deflections, whatever the cut-off."""
    basis = ModalBasis(two_span, cut_off)
    x = np.array([0.3, 7.31, 14.9, 15.0, 22.42, 29.99])
    model = two_span
    deck = _kernel_inputs(make_crossing(basis, load_vehicle("moving-force"), 10.0,
                                        smooth_profile(-1.0, 40.0), 0.0, wilson()))[1]
    element, shape, psi = np.zeros(len(x), dtype=np.int64), np.zeros((len(x), 4)), np.zeros((len(x), cut_off))
    kernel.shapes_under_axles(x, deck, element, shape, psi)
    eta = -psi.T / basis.omega[:, None] ** 2                           # unit downward forces
    for modes, table, exact in ((basis.moment_modes, basis.residual_moments, model.moment_influence(x)),
                                (basis.deflection_modes, basis.residual_deflections, model.deflection_influence(x))):
        lines = np.zeros((len(x), model.n_nodes))
        kernel.residual_lines(table, element, shape, lines)
        total = (modes @ eta).T - lines
        assert np.max(np.abs(total - exact)) <= 1e-9 * np.max(np.abs(exact))


def test_crawl_moments_hardly_depend_on_the_cut_off(two_span):
    """A moving force at 0.1 m/s: the cut-offs differ only by the kept modes' own dynamic lag (∝ speed)."""
    veh, speed = load_vehicle("moving-force"), 0.1
    road = smooth_profile(*path_extent(two_span.length, veh, speed, 0.0, 0.002))
    reference = simulate(two_span, veh, speed, road, 0.0, modes="all").moments
    for cut_off, tolerance in ((1, 5e-4), (6, 3e-5), (12, 3e-6)):
        moments = simulate(two_span, veh, speed, road, 0.0, modes=cut_off).moments
        assert np.max(np.abs(moments - reference)) <= tolerance * np.max(np.abs(reference)), cut_off


def test_default_cut_off_factors_are_within_1e_3_of_all_modes():
    """The published study's bridges and trucks, classes A and B, five speeds, six profiles each: the
    default ("auto") factors against all modes. Prints the largest difference."""
    largest = 0.0
    for bridge, vehicle in PAPER:
        model = build_bridge_model(load_bridge(bridge))
        veh = load_vehicle(vehicle)
        static = static_envelope(model, veh)
        for roughness in ("A", "B"):
            for kmh in (10.0, 37.5, 65.0, 92.5, 120.0):
                speed = kmh / 3.6
                road = iso8608_profiles(roughness, *path_extent(model.length, veh, speed, 100.0, 0.002),
                                        n_profiles=6, seed=1)
                factors = {}
                for modes in ("auto", "all"):
                    extremes = moment_envelope(model, veh, speed, road, 100.0, wilson(), modes)
                    m_max, m_min = extremes.moment_max, extremes.moment_min
                    factors[modes] = factor_values(model, m_max, m_min, static)
                for name, values in factors["all"].items():
                    largest = max(largest, float(np.max(np.abs(factors["auto"][name] - values))))
    print(f"largest |factor(auto) - factor(all)| = {largest:.2e}")
    assert largest <= 1e-3


def test_auto_keeps_the_modes_below_the_time_steps_nyquist_frequency(two_span):
    single = build_bridge_model(load_bridge("simply-supported-15"))
    assert AUTO_STEPS_PER_PERIOD == 2.0
    assert mode_count(two_span, "auto", 0.002) == 12 and mode_count(single, "auto", 0.002) == 6
    for model in (two_span, single):
        for dt in (0.001, 0.002, 0.005):
            n = mode_count(model, "auto", dt)
            assert model.frequencies_hz[n - 1] <= 1 / (2 * dt) < model.frequencies_hz[n]
    assert mode_count(two_span, "all", 0.002) == two_span.n_free == 119
    assert modal_basis(two_span, "auto", 0.002) is modal_basis(two_span, 12, 0.002)   # kept with the model
    assert np.all(modal_basis(two_span, "all", 0.002).residual_flexibility == 0.0)


@pytest.mark.parametrize("modes, message", [
    (0, "modes: must be >= 1, got 0"), (-3, "modes: must be >= 1, got -3"),
    ("abc", "modes: must be all, auto or a whole number of modes >= 1, got 'abc'"),
    (200, "modes: 200 is more than the 119 modes of bridge 'continuous-2x15' (use all)"),
    (2.5, "modes: must be all, auto or a whole number of modes >= 1, got 2.5"),
])
def test_bad_modes_setting(two_span, modes, message):
    with pytest.raises(InputError) as error:
        mode_count(two_span, modes, 0.002)
    assert str(error.value) == message
