"""Elastic supports and damage (docs/model.md §1.1): limits that are closed forms, an independent
eigen-analysis, the pinned bridge as the stiff-spring limit, and the input rules."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import scipy.linalg

from engine.bridge import Bridge, Damage, build_bridge_model
from engine.errors import InputError
from engine.presets import bridge_from_dict, load_bridge, load_vehicle
from engine.scenario import KMH, RoadSpec, Scenario, run_scenario
from explorer.cli import main

SPAN = 15.0
MU, E, I = 28125.0, 35e9, 0.5273


def test_very_stiff_supports_are_the_pinned_bridge():
    pinned = load_bridge("continuous-2x15")
    stiff = dataclasses.replace(pinned, support_stiffness=1e16)
    a, b = build_bridge_model(pinned), build_bridge_model(stiff)
    assert b.n_free == a.n_free + 3
    np.testing.assert_allclose(b.frequencies_hz[:10], a.frequencies_hz[:10], rtol=1e-6)
    crossing = Scenario(bridge=pinned, vehicle=load_vehicle("5-axle"), speed=90 * KMH,
                        road=RoadSpec(roughness="A", seed=2), approach=10.0)
    reference = run_scenario(crossing).factors.values
    on_springs = run_scenario(dataclasses.replace(crossing, bridge=stiff)).factors.values
    for name, value in reference.items():
        assert on_springs[name] == pytest.approx(value, rel=1e-6), name


def test_a_stiff_beam_on_two_soft_springs_bounces_and_pitches_as_a_rigid_bar():
    """A rigid bar of mass m = μL on end springs k: bounce ω² = 2k/m, pitch ω² = (k L²/2)/(m L²/12) = 6k/m.
    The beam is made 100 times stiffer, so that its first bending mode (128 Hz) is far above both
    (0.35 and 0.6 Hz): to 1e-4, the beam's own flexibility (about (0.35/128)², 1e-5) and the
    eigen-solver's rounding of such small eigenvalues beside the stiff beam's large ones (3e-5)."""
    k = 1.0e6
    bar = Bridge(spans=(SPAN,), E=E * 100, support_stiffness=k)
    model = build_bridge_model(bar)
    m = MU * SPAN
    np.testing.assert_allclose(model.omega[:2] ** 2, [2 * k / m, 6 * k / m], rtol=1e-4)
    assert model.omega[2] > 100 * model.omega[1]


def test_stiff_rotational_springs_give_the_fixed_fixed_beam():
    """Clamped ends: ω₁ = (4.730041)² √(EI/(μL⁴)) (β₁L of the clamped–clamped beam)."""
    beam = Bridge(spans=(SPAN,), rotational_stiffness=1e16)
    omega = build_bridge_model(beam).omega[0]
    assert omega == pytest.approx(4.730040745**2 * math.sqrt(E * I / (MU * SPAN**4)), rel=1e-6)
    free = build_bridge_model(Bridge(spans=(SPAN,), rotational_stiffness=0.0)).omega[0]
    assert free == pytest.approx(math.pi**2 * math.sqrt(E * I / (MU * SPAN**4)), rel=1e-6)


def _independent_frequencies(spans, le, ei_of_element):
    """An eigen-analysis written out element by element, without engine.bridge's assembly."""
    n_el = int(round(sum(spans) / le))
    n = 2 * (n_el + 1)
    K, M = np.zeros((n, n)), np.zeros((n, n))
    for e in range(n_el):
        ei = ei_of_element(e)
        k = ei / le**3 * np.array([[12, 6 * le, -12, 6 * le], [6 * le, 4 * le**2, -6 * le, 2 * le**2],
                                   [-12, -6 * le, 12, -6 * le], [6 * le, 2 * le**2, -6 * le, 4 * le**2]])
        mm = MU * le / 420 * np.array([[156, 22 * le, 54, -13 * le], [22 * le, 4 * le**2, 13 * le, -3 * le**2],
                                       [54, 13 * le, 156, -22 * le], [-13 * le, -3 * le**2, -22 * le, 4 * le**2]])
        d = slice(2 * e, 2 * e + 4)
        K[d, d] += k
        M[d, d] += mm
    supports = [0] + list(np.cumsum([int(round(s / le)) for s in spans]))
    keep = [i for i in range(n) if i not in {2 * s for s in supports}]
    return np.sqrt(scipy.linalg.eigh(K[np.ix_(keep, keep)], M[np.ix_(keep, keep)], eigvals_only=True)) / (2 * np.pi)


def test_a_damaged_zone_lowers_the_frequencies_as_a_direct_eigen_analysis_says():
    damaged = load_bridge("continuous-2x15-damaged")
    assert [(d.x_start, d.x_end, d.factor) for d in damaged.damage] == [(6.5, 8.5, 0.7)]
    expected = _independent_frequencies((15.0, 15.0), 0.5, lambda e: E * I * (0.7 if 13 <= e < 17 else 1.0))
    model = build_bridge_model(damaged)
    np.testing.assert_allclose(model.frequencies_hz, expected, rtol=1e-9)
    intact = build_bridge_model(load_bridge("continuous-2x15"))
    assert model.frequencies_hz[0] == pytest.approx(5.50, abs=0.005)
    assert np.all(model.frequencies_hz[:6] < intact.frequencies_hz[:6])
    # the moments use the element's own EI: a static load reproduces M = EI·w'' of the damaged beam
    x = np.array([7.5])
    moments = model.moment_influence(x)[0]
    assert moments[15] != pytest.approx(intact.moment_influence(x)[0][15], rel=1e-3)


def test_the_bridge_toml_keys_and_the_rules_for_them():
    base = {"spans": [15.0, 15.0], "element_length": 0.5, "E": E, "I": I, "mass_per_length": MU,
            "damping_ratio": 0.03}
    bridge = bridge_from_dict(base | {"support_stiffness": [1e9, 2e9, 1e9], "rotational_stiffness": 5e8,
                                      "damage": [{"x_start": 20.0, "x_end": 21.0, "factor": 0.5},
                                                 {"x_start": 2.0, "x_end": 4.0, "factor": 0.9}]})
    assert bridge.support_stiffness == (1e9, 2e9, 1e9) and bridge.rotational_stiffness == (5e8,) * 3
    assert [d.x_start for d in bridge.damage] == [2.0, 20.0]           # kept in x order
    for changes, message in [
        ({"support_stiffness": -1e9}, "support_stiffness: must be > 0 N/m, got -1000000000"),
        ({"support_stiffness": [1e9, 1e9]}, "support_stiffness: give one number for every support or a list of 3"),
        ({"rotational_stiffness": [0, -1, 0]}, "rotational_stiffness 2: must be >= 0 N·m/rad, got -1"),
        ({"damage": [{"x_start": 2.0, "x_end": 4.0, "factor": 0.0}]}, "damage: factor: must be in (0, 1]"),
        ({"damage": [{"x_start": 2.0, "x_end": 4.0, "factor": 1.5}]}, "damage: factor: must be in (0, 1]"),
        ({"damage": [{"x_start": 2.0, "x_end": 4.0, "factor": 0.5}, {"x_start": 3.0, "x_end": 5.0, "factor": 0.5}]},
         "damage: the ranges 2..4 m and 3..5 m overlap"),
        ({"damage": [{"x_start": 2.2, "x_end": 4.0, "factor": 0.5}]}, "not an element boundary"),
        ({"damage": [{"x_start": 28.0, "x_end": 31.0, "factor": 0.5}]}, "must lie on the bridge"),
        ({"damage": [{"x_start": 2.0, "x_end": 4.0}]}, "damage 1: missing key 'factor'"),
    ]:
        with pytest.raises(InputError, match=f"^bridge: .*{message.replace('(', '.').replace(')', '.')}"):
            bridge_from_dict(base | changes)


@pytest.mark.parametrize("argv, message", [
    (["run", "--support-stiffness", "-5"], "support_stiffness: must be > 0 N/m, got -5"),
    (["run", "--damage", "1:5:0.5", "--damage", "4:6:0.5"], "damage: the ranges 1..5 m and 4..6 m overlap"),
    (["run", "--damage", "1:5"], "damage: expected X_START:X_END:FACTOR, got '1:5'"),
    (["sweep", "--damage", "1:5:0"], "damage: factor: must be in (0, 1]"),
    (["info", "--rotational-stiffness", "abc"], "rotational-stiffness: must be a number, got 'abc'"),
])
def test_bad_bridge_options_are_one_line_and_exit_2(capsys, argv, message):
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.startswith("vbi: error: ") and message in err and err.count("\n") == 1, err


def test_the_options_reach_the_run(capsys):
    import json

    assert main(["run", "--roughness", "smooth", "--speed", "60", "--approach", "5", "--support-stiffness", "2e9",
                 "--damage", "6.5:8.5:0.7", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["bridge"]["support_stiffness_n_per_m"] == [2e9] * 3
    assert data["bridge"]["damage"] == [{"x_start_m": 6.5, "x_end_m": 8.5, "factor": 0.7}]
    bridge = dataclasses.replace(load_bridge("continuous-2x15"), support_stiffness=2e9, damage=(Damage(6.5, 8.5, 0.7),))
    assert data["bridge"]["frequencies_hz"][0] == pytest.approx(build_bridge_model(bridge).frequencies_hz[0], rel=1e-12)


@pytest.mark.parametrize("solver", ["dense", "sparse"])
def test_a_stiffness_matrix_singular_to_working_precision_is_an_input_error_naming_its_cause(solver):
    """Supports so soft (or a damaged range so weak) that the beam's stiffness matrix is not positive
    definite in double precision: a clear error naming the setting, on both eigen-solver paths and from both
    ways of building a model — not LAPACK's error from somewhere inside the first static solve."""
    from engine.bridge import start_bridge_model

    soft = Bridge(spans=(15.0, 15.0), support_stiffness=1e-4)
    weak = Bridge(spans=(15.0, 15.0), damage=(Damage(6.0, 8.0, 0.5), Damage(10.0, 11.0, 1e-20)))
    for bridge, message in ((soft, r"support_stiffness: 0.0001 N/m \(support 1\): the bridge's stiffness matrix is "
                                   r"singular to working precision \(not positive definite\): give stiffer supports$"),
                            (weak, r"damage 2: factor 1e-20: .* singular .*: give a milder damage$")):
        with pytest.raises(InputError, match=message):
            build_bridge_model(bridge, eigen_solver=solver)
        with pytest.raises(InputError, match=message):
            start_bridge_model(bridge, eigen_solver=solver).result()
    # soft but real bearings (10 MN/m) are positive definite: the model builds and its K⁻¹ is K's inverse
    model = build_bridge_model(dataclasses.replace(soft, support_stiffness=1e7), eigen_solver=solver)
    K = model.K.toarray() if solver == "sparse" else model.K
    assert np.abs(K @ model.static_flexibility - np.eye(model.n_free)).max() < 1e-8


def test_properties_whose_modes_double_precision_cannot_hold_are_an_input_error():
    """A mass per length of 1e-300 kg/m gives frequencies beyond a double: an error naming the properties,
    not NaN modes that a run reports later as a time step too coarse for an infinite frequency."""
    with pytest.raises(InputError, match=r"^bridge: E 35000000000 Pa, I 0.5273 m⁴ and mass_per_length 1e-300 kg/m "
                                         r"give natural frequencies or modes that double precision cannot hold"):
        build_bridge_model(Bridge(spans=(15.0,), mass_per_length=1e-300))
