"""Shear forces (V = dM/dx at the nodes, averaged over the two elements as the moments are): statics
against closed forms and equilibrium, the crawl limit of the shear factors, and the sign."""

from __future__ import annotations

import numpy as np
import pytest

from engine.bridge import Bridge, build_bridge_model
from engine.factors import shear_sections, static_envelope
from engine.presets import load_bridge, load_vehicle
from engine.scenario import KMH, RoadSpec, Scenario, run_scenario
from engine.simulation import static_moment_history


def _node_aligned_fronts(model, vehicle, count=40, seed=0):
    """Front-axle positions that put every axle on the deck exactly on a node (axle offsets of the 2-axle
    truck are multiples of the 0.5 m elements), chosen at random."""
    rng = np.random.default_rng(seed)
    le = model.bridge.element_length
    span = model.length - vehicle.axle_offsets[-1]
    return le * rng.integers(0, int(round(span / le)) + 1, count).astype(float) + vehicle.axle_offsets[-1]


def test_static_shear_of_a_simply_supported_span_is_the_closed_form():
    """Loads on nodes: the element shears are exact, so at every node not under a load
    V(x) = R_left − Σ_{x_i < x} P_i, R_left = Σ P_i (L − x_i)/L (downward loads, V = dM/dx)."""
    model = build_bridge_model(load_bridge("simply-supported-15"))
    truck = load_vehicle("2-axle")
    fronts = _node_aligned_fronts(model, truck)
    X = fronts[:, None] - truck.axle_offsets[None, :]
    shears = static_moment_history(model, truck, X, "shear")
    L, x, P = model.length, model.x_nodes, truck.static_loads
    for t in range(len(fronts)):
        left = np.sum(P * (L - X[t]) / L)
        exact = left - np.array([np.sum(P[X[t] < xj - 1e-9]) for xj in x])
        free = ~np.any(np.abs(x[:, None] - X[t][None, :]) < 1e-9, axis=1)      # nodes with no load on them
        free[[0, -1]] = False                                                   # the supports carry a reaction
        np.testing.assert_allclose(shears[t, free], exact[free], rtol=1e-9, atol=1e-6 * P.sum())


def test_support_reactions_from_the_shear_jumps_balance_the_loads():
    """Two spans: with no load within an element of a support, the reaction is the jump of the shear across
    it (V right − V left, the shears one element away), and the reactions add up to the static loads."""
    model = build_bridge_model(load_bridge("continuous-2x15"))
    truck = load_vehicle("2-axle")
    fronts = _node_aligned_fronts(model, truck, count=80, seed=1)
    X = fronts[:, None] - truck.axle_offsets[None, :]
    shears = static_moment_history(model, truck, X, "shear")
    supports = model.support_nodes
    le = model.bridge.element_length
    checked = 0
    for t in range(len(fronts)):
        near = [np.any(np.abs(X[t] - model.x_nodes[s]) <= le + 1e-9) for s in supports]
        if any(near):
            continue
        right = [shears[t, s + 1] if s + 1 < model.n_nodes else 0.0 for s in supports]
        left = [shears[t, s - 1] if s > 0 else 0.0 for s in supports]
        reactions = np.array(right) - np.array(left)
        assert reactions.sum() == pytest.approx(truck.static_loads.sum(), rel=1e-9)
        assert reactions[1] > 0.0             # the middle support always pushes up (an end one may hold down)
        checked += 1
    assert checked > 20


def test_shear_is_the_slope_of_the_moment_between_loads():
    """Where no load acts within two elements of a node the moment is linear there: V = (M₊ − M₋)/(2 le)."""
    model = build_bridge_model(load_bridge("continuous-2x15"))
    truck = load_vehicle("2-axle")
    fronts = _node_aligned_fronts(model, truck, seed=2)
    X = fronts[:, None] - truck.axle_offsets[None, :]
    moments = static_moment_history(model, truck, X)
    shears = static_moment_history(model, truck, X, "shear")
    le, x = model.bridge.element_length, model.x_nodes
    for t in range(len(fronts)):
        for j in range(1, model.n_nodes - 1):
            if np.any(np.abs(X[t] - x[j]) <= le + 1e-9) or j in model.support_nodes:
                continue
            assert shears[t, j] == pytest.approx((moments[t, j + 1] - moments[t, j - 1]) / (2 * le),
                                                 rel=1e-7, abs=1e-6 * truck.static_loads.sum())


def test_shear_sections_sit_next_to_every_support():
    model = build_bridge_model(load_bridge("continuous-3x15"))
    sections = shear_sections(model)
    assert list(sections) == ["V0R", "V1L", "V1R", "V2L", "V2R", "V3L"]
    assert [model.x_nodes[n] for n in sections.values()] == [0.5, 14.5, 15.5, 29.5, 30.5, 44.5]


def test_a_crawl_gives_shear_factors_of_one():
    """At 1 km/h on a smooth road the crossing is quasi-static: the largest shear next to each support is its
    static maximum (the static envelope is sampled finely around the same extremes)."""
    scenario = Scenario(bridge=load_bridge("continuous-2x15"), vehicle=load_vehicle("2-axle"), speed=1 * KMH,
                        road=RoadSpec(roughness="smooth"), approach=0.0)
    run = run_scenario(scenario)
    assert list(run.factors.shear) == ["V0R", "V1L", "V1R", "V2L"]
    for name, result in run.factors.shear.items():
        assert result.factor[0] == pytest.approx(1.0, abs=2e-3), name
        assert result.static_max_shear > 1e5
    static = static_envelope(run.model, scenario.vehicle)
    for s in run.factors.sections.values():
        assert s.static_max_shear == max(static.shear_max[s.section.node], -static.shear_min[s.section.node])
        assert s.total_max_shear.shape == (1,)


def test_a_downward_load_gives_positive_shear_left_of_it_and_negative_right():
    model = build_bridge_model(Bridge(spans=(15.0,)))
    force = load_vehicle("moving-force")
    V = static_moment_history(model, force, np.array([[5.0]]), "shear")[0]
    P = force.static_loads[0]
    assert V[3] == pytest.approx(P * 10 / 15, rel=1e-9) and V[20] == pytest.approx(-P * 5 / 15, rel=1e-9)


def test_vbi_run_reports_the_shear_and_writes_its_histories(capsys, tmp_path):
    import csv
    import json

    from explorer.cli import main

    out = tmp_path / "run.csv"
    assert main(["run", "--speed", "70", "--approach", "5", "--json", "--out", str(out)]) == 0
    data = json.loads(capsys.readouterr().out)
    scenario = Scenario(bridge=load_bridge("continuous-2x15"), vehicle=load_vehicle("2-axle"), speed=70 * KMH,
                        road=RoadSpec(roughness="B", seed=1), approach=5.0)
    run = run_scenario(scenario)
    assert list(data["shear"]) == list(run.factors.shear)
    for name, result in run.factors.shear.items():
        assert data["shear"][name] == {"x": result.x, "static_max_shear": result.static_max_shear,
                                       "total_max_shear": float(result.total_max_shear[0]),
                                       "factor": float(result.factor[0])}
    for name, section in run.factors.sections.items():
        assert data["sections"][name]["static_max_shear"] == section.static_max_shear
        assert data["sections"][name]["total_max_shear"] == float(section.total_max_shear[0])
    with out.open() as handle:
        rows = list(csv.DictReader(handle))
    node = run.factors.shear["V1R"].node
    column = f"shear_N_x{run.model.x_nodes[node]:g}"
    np.testing.assert_allclose([float(row[column]) for row in rows], run.result.shears[0, :, node], rtol=1e-9)
