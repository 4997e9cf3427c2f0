"""Static envelope and amplification factors against closed forms and their definitions."""

from __future__ import annotations

import numpy as np
import pytest

from engine.bridge import Bridge, build_bridge_model
from engine.factors import amplification_factors, factor_names, static_envelope
from engine.presets import load_bridge, load_vehicle
from engine.scenario import KMH, RoadSpec, Scenario, run_scenario
from engine.simulation import Envelope
from engine.vehicle import moving_force

P = 100e3


def test_static_midspan_maximum_of_a_single_force_is_PL_over_4():
    model = build_bridge_model(load_bridge("simply-supported-15"))
    static = static_envelope(model, moving_force(P))
    c1 = model.sections[0]
    assert static.moment_max[c1.node] == pytest.approx(P * 15.0 / 4, rel=1e-10)


def test_static_hogging_envelope_of_two_spans_matches_three_moment_equation():
    L = 15.0
    model = build_bridge_model(load_bridge("continuous-2x15"))
    static = static_envelope(model, moving_force(P))
    b1 = next(s for s in model.sections if s.name == "B1")
    # unit load at a in span 1: M_B = -a (L² - a²) / (4 L²); maximum magnitude at a = L/√3
    exact = P * L / (6 * np.sqrt(3))
    assert -static.moment_min[b1.node] == pytest.approx(exact, rel=1e-4)


def test_static_envelope_of_a_truck_is_exhaustive():
    """The sampled positions find the maximum of the FE influence lines; the closed form agrees to FE accuracy."""
    L = 15.0
    truck = load_vehicle("2-axle")
    model = build_bridge_model(load_bridge("simply-supported-15"))
    static = static_envelope(model, truck)
    node = model.sections[0].node
    front = np.linspace(0, L + truck.length, 20001)                       # 1.2 mm spacing
    fe_line = model.moment_influence(np.linspace(-truck.length, L + truck.length, 40001))[:, node]
    x_line = np.linspace(-truck.length, L + truck.length, 40001)
    fe_total = sum(p * np.interp(front - d, x_line, fe_line) for p, d in zip(truck.static_loads, truck.axle_offsets))
    assert static.moment_max[node] >= fe_total.max() * (1 - 1e-9)
    assert static.moment_max[node] == pytest.approx(fe_total.max(), rel=1e-5)
    # closed form: heavy axle at mid-span, 190 kN·7.5/2 + 90 kN·(15 - 12)/2 = 847.5 kN·m; the FE moment
    # recovery (element-end curvature, docs/model.md §1) is exact for loads on nodes and within 0.2 % otherwise
    assert static.moment_max[node] == pytest.approx(847.5e3, rel=2e-3)
    on_nodes = truck.static_loads[1] * 7.5 / 2 + truck.static_loads[0] * 1.5
    x_axles = np.array([[12.0, 7.5]])
    assert (model.moment_influence(x_axles[0]).T @ truck.static_loads)[node] == pytest.approx(on_nodes, rel=1e-10)


def crawl(bridge_name, vehicle, speed_kmh=2.0):
    scenario = Scenario(bridge=load_bridge(bridge_name), vehicle=vehicle, speed=speed_kmh * KMH,
                        road=RoadSpec(roughness="smooth"), approach=0.0)
    return run_scenario(scenario)


def test_crawling_force_gives_unit_factors_on_a_simply_supported_beam():
    run = crawl("simply-supported-15", moving_force(P))
    assert run.factors.values["DAF"][0] == pytest.approx(1.0, abs=1e-3)
    assert run.factors.values["FDAF"][0] == pytest.approx(1.0, abs=1e-3)
    assert run.factors.max_total_sagging_x[0] == pytest.approx(7.5, abs=0.5)


def test_crawling_sprung_mass_gives_unit_section_factors_on_two_spans():
    run = crawl("continuous-2x15", load_vehicle("sprung-mass"))
    values = run.factors.values
    for name in ("SDAF1", "SDAF2", "HDAF"):
        assert values[name][0] == pytest.approx(1.0, abs=1e-3), name
    # FSDAF compares the largest sagging moment anywhere on the span with the static maximum at
    # mid-span: for one load on two equal spans L (three-moment equation, M_B = a(L²-a²)/(4L²) for
    # a load at a in span 1) the largest sagging moment is under the load near a = 0.43 L.
    L = 15.0
    a = np.linspace(0, L, 300001)
    m_b = a * (L**2 - a**2) / (4 * L**2)
    under_load = a * (L - a) / L - m_b * a / L
    at_mid = np.minimum(a, L - a) / 2 - m_b / 2
    assert values["FSDAF1"][0] == pytest.approx(under_load.max() / at_mid.max(), rel=2e-3)
    assert values["FHDAF"][0] == pytest.approx(1.0, abs=1e-3)


def test_factors_follow_their_definitions_on_a_rough_run():
    scenario = Scenario(bridge=load_bridge("continuous-2x15"), vehicle=load_vehicle("2-axle"), speed=90 * KMH,
                        road=RoadSpec(roughness="C", seed=4), approach=20.0)
    run = run_scenario(scenario)
    r, model, static = run.result, run.model, run.static
    moments = r.moments[0]
    c1, c2, b1 = (next(s for s in model.sections if s.name == n) for n in ("C1", "C2", "B1"))
    span1 = model.x_nodes <= 15.0 + 1e-9
    f = run.factors.values
    assert f["SDAF1"][0] == pytest.approx(moments[:, c1.node].max() / static.moment_max[c1.node], rel=1e-12)
    assert f["SDAF2"][0] == pytest.approx(moments[:, c2.node].max() / static.moment_max[c2.node], rel=1e-12)
    assert f["FSDAF1"][0] == pytest.approx(moments[:, span1].max() / static.moment_max[c1.node], rel=1e-12)
    assert f["HDAF"][0] == pytest.approx(-moments[:, b1.node].min() / -static.moment_min[b1.node], rel=1e-12)
    assert f["FHDAF"][0] == pytest.approx(-moments.min() / -static.moment_min[b1.node], rel=1e-12)
    node = np.unravel_index(np.argmax(moments), moments.shape)[1]
    assert run.factors.max_total_sagging_x[0] == model.x_nodes[node]
    # the static history inside the run never exceeds the exact static envelope
    assert np.all(r.static_moments.max(axis=0) <= static.moment_max + 1e-6)
    assert list(f) == factor_names(model)


def test_factor_names_for_layouts():
    names = lambda spans: factor_names(build_bridge_model(Bridge(spans=spans, element_length=1.0)))  # noqa: E731
    assert names((10.0,)) == ["DAF", "FDAF"]
    assert names((10.0, 10.0)) == ["SDAF1", "SDAF2", "FSDAF1", "FSDAF2", "HDAF", "FHDAF"]
    assert names((10.0, 12.0, 10.0))[-4:] == ["HDAF1", "HDAF2", "FHDAF1", "FHDAF2"]


def test_non_finite_envelope_is_an_error():
    model = build_bridge_model(load_bridge("simply-supported-15"))
    static = static_envelope(model, moving_force(P))
    bad = Envelope(np.full((1, model.n_nodes), np.nan), np.zeros((1, model.n_nodes)),
                   np.zeros((1, model.n_nodes)), np.zeros((1, 1)))
    with pytest.raises(FloatingPointError):
        amplification_factors(model, bad, static)
