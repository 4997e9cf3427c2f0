"""Long bridges (engine/eigen.py): the sparse model — only the lowest modes, by shift-invert Lanczos,
and banded static solves — equals the dense one; a 100-span bridge answers ``vbi info``."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from engine import limits
from engine.bridge import build_bridge_model
from engine.eigen import DENSE_DOF_LIMIT
from engine.errors import InputError
from engine.factors import amplification_factors, static_envelope
from engine.presets import load_bridge, load_vehicle
from engine.scenario import KMH, RoadSpec, Scenario, build_road
from engine.simulation import Envelope, simulate
from explorer.cli import main

SIX_SPANS = dataclasses.replace(load_bridge("continuous-3x15"), spans=(15.0,) * 6, name="six-spans")


@pytest.fixture(scope="module")
def models():
    return build_bridge_model(SIX_SPANS, "dense"), build_bridge_model(SIX_SPANS, "sparse")


def test_the_sparse_model_has_the_dense_models_lowest_modes(models):
    """Shift-invert Lanczos resolves the lowest modes to about ε relative and the dense model refines LAPACK's
    (``engine.eigen.refine_modes``): two independent solutions, equal to 1e-11 (measured 3e-13; LAPACK's
    unrefined frequencies were 3.2e-10 off)."""
    dense, sparse = models
    assert not dense.sparse and sparse.sparse and sparse.n_solved == 12 and dense.n_solved == dense.n_free
    np.testing.assert_allclose(sparse.omega, dense.omega[:12], rtol=1e-11)
    assert sparse.alpha == pytest.approx(dense.alpha, rel=1e-11) and sparse.beta == pytest.approx(dense.beta, rel=1e-11)
    M = dense.M
    np.testing.assert_allclose(np.einsum("ij,ij->j", sparse.modes, M @ sparse.modes), 1.0, rtol=1e-12)   # mass-normalised
    np.testing.assert_allclose(np.abs(np.einsum("ij,ij->j", sparse.modes, M @ dense.modes[:, :12])), 1.0, atol=1e-9)
    sparse.solve_modes(40)
    assert sparse.n_solved == 40
    np.testing.assert_allclose(sparse.omega, dense.omega[:40], rtol=1e-11)


def test_the_sturm_count_counts_the_modes_below_a_frequency(models):
    dense, sparse = models
    for limit in (1.0, 5.0, 20.0, 60.0, 250.0, 1000.0):
        assert sparse.count_modes_below(limit) == int(np.count_nonzero(dense.frequencies_hz <= limit)), limit
    # six equal spans: a first band of six modes (one per span) between the single span's simply supported
    # and clamped frequencies (f1 and 2.27 f1), then nothing up to the second band (4 f1)
    f1 = dense.frequencies_hz[0]
    assert sparse.count_modes_below(0.999 * f1) == 0 and sparse.count_modes_below(3.0 * f1) == 6


def test_the_sparse_models_static_tables_and_envelope_equal_the_dense_ones(models):
    dense, sparse = models
    scale = np.abs(dense.dof_moment_flexibility).max()
    np.testing.assert_allclose(sparse.dof_moment_flexibility, dense.dof_moment_flexibility, rtol=0, atol=1e-10 * scale)
    scale = np.abs(dense.dof_shear_flexibility).max()
    np.testing.assert_allclose(sparse.dof_shear_flexibility, dense.dof_shear_flexibility, rtol=0, atol=1e-10 * scale)
    vehicle = load_vehicle("5-axle")
    a, b = static_envelope(dense, vehicle), static_envelope(sparse, vehicle)
    for name in ("moment_max", "moment_min", "shear_max", "shear_min"):
        reference = getattr(a, name)
        np.testing.assert_allclose(getattr(b, name), reference, rtol=0, atol=1e-9 * np.abs(reference).max(), err_msg=name)


@pytest.mark.parametrize("modes", ["auto", 20])
def test_a_crossing_on_the_sparse_model_equals_the_dense_one(models, modes):
    dense, sparse = models
    vehicle = load_vehicle("5-axle")
    scenario = Scenario(bridge=SIX_SPANS, vehicle=vehicle, speed=90 * KMH, road=RoadSpec(roughness="B", seed=3),
                        approach=10.0)
    road = build_road(scenario, dense, 2)
    runs = [simulate(m, vehicle, scenario.speed, road, scenario.approach, scenario.make_integrator(), modes)
            for m in (dense, sparse)]
    assert runs[0].n_modes == runs[1].n_modes == (36 if modes == "auto" else 20)
    scale = np.abs(runs[0].moments).max()
    np.testing.assert_allclose(runs[1].moments, runs[0].moments, rtol=0, atol=1e-10 * scale)   # measured 1.6e-12
    factors = [amplification_factors(m, Envelope.from_run(r), static_envelope(m, vehicle)).values
               for m, r in zip((dense, sparse), runs)]
    for name, values in factors[0].items():
        np.testing.assert_allclose(factors[1][name], values, rtol=1e-10, err_msg=name)


def test_a_hundred_span_bridge_answers_vbi_info(tmp_path, capsys):
    """3001 nodes, 5901 DOF: the sparse model. The first band of a bridge of equal continuous spans starts
    at the single simply supported span's frequency (every span a half sine, the supports points of
    contraflexure): f1 = (π / 2L²) √(EI/μ); and the first span's static maximum is the six-span
    (dense) bridge's, since a continuous beam's influence lines die out within a few spans."""
    b = SIX_SPANS
    path = tmp_path / "hundred.toml"
    path.write_text(f"spans = [{', '.join(['15.0'] * 100)}]\nelement_length = {b.element_length}\nE = {b.E}\n"
                    f"I = {b.I}\nmass_per_length = {b.mass_per_length}\ndamping_ratio = {b.damping_ratio}\n")
    assert limits.model_dofs(dataclasses.replace(b, spans=(15.0,) * 100))[1] > DENSE_DOF_LIMIT
    status = main(["info", "--bridge", str(path), "--vehicle", "5-axle", "--json"])
    captured = capsys.readouterr()
    assert status == 0 and captured.err == ""               # no "takes ≈ 10 min" any more
    data = json.loads(captured.out)
    assert data["bridge"]["n_free_dofs"] == 5901
    f = np.array(data["bridge"]["frequencies_hz"])
    f_span = math.pi / (2 * 15.0**2) * math.sqrt(b.E * b.I / b.mass_per_length)
    assert f[0] == pytest.approx(f_span, rel=1e-6) and len(f) == 10 and np.all(np.diff(f) >= 0)
    assert f[-1] < 1.1 * f_span                              # the ten lowest all lie in the first band
    six = build_bridge_model(b)
    reference = static_envelope(six, load_vehicle("5-axle")).moment_max[six.sections[0].node]
    assert data["sections"]["C1"]["static_max_moment"] == pytest.approx(reference, rel=1e-6)


def test_the_solver_choice_is_checked():
    with pytest.raises(InputError, match="eigen_solver: must be auto, dense or sparse, got 'lanczos'"):
        build_bridge_model(SIX_SPANS, "lanczos")
