"""Tests of engine.bridge: natural frequencies, Rayleigh damping and static influence lines.

All references are closed-form Euler–Bernoulli results derived in this file.
Units SI; a downward unit load gives negative deflection; moments sagging positive.
"""

from __future__ import annotations

import dataclasses
import os
import re
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
from scipy.optimize import brentq

from engine import eigen
from engine.bridge import Bridge, build_bridge_model, start_bridge_model
from engine.errors import InputError
from engine.presets import load_bridge

E, I, MU = 35e9, 0.5273, 28125.0
EI = E * I
L = 15.0


@pytest.fixture(scope="module")
def single():
    return build_bridge_model(load_bridge("simply-supported-15"))


@pytest.fixture(scope="module")
def double():
    return build_bridge_model(load_bridge("continuous-2x15"))


def _f_ss(n, span=L):
    """Simply supported beam: f_n = n²π/(2L²)·sqrt(EI/μ) (Hz)."""
    return n**2 * np.pi / (2.0 * span**2) * np.sqrt(EI / MU)


# ---------------------------------------------------------------------------
# natural frequencies
# ---------------------------------------------------------------------------
def test_preset_properties(single, double):
    for model, spans in ((single, (15.0,)), (double, (15.0, 15.0))):
        b = model.bridge
        assert b.spans == spans and b.element_length == 0.5
        assert (b.E, b.I, b.mass_per_length, b.damping_ratio) == (E, I, MU, 0.03)
    assert single.n_nodes == 31 and double.n_nodes == 61
    # free DOFs: 2 per node minus one vertical DOF per support
    assert single.n_free == 62 - 2 and double.n_free == 122 - 3


def test_simply_supported_frequencies_match_closed_form(single):
    f = single.frequencies_hz
    assert f[0] == pytest.approx(5.65, abs=0.01)
    # 30 Hermite elements: mode 1 within 0.1 % (it is in fact within 1e-6)
    assert abs(f[0] / _f_ss(1) - 1) < 1e-3
    assert abs(f[0] / _f_ss(1) - 1) < 1e-6
    for n, tol in ((2, 1e-5), (3, 5e-5), (4, 1e-4)):
        assert abs(f[n - 1] / _f_ss(n) - 1) < tol, n
    # consistent mass + conforming elements: Rayleigh–Ritz upper bounds
    assert np.all(f[:4] >= np.array([_f_ss(n) for n in range(1, 5)]) * (1 - 1e-12))


def test_frequency_error_converges_with_mesh():
    """Error of mode 3 falls ~h⁴ when the element length is halved (Hermite cubic, consistent mass)."""
    errs = []
    for le in (1.5, 0.75):
        f = build_bridge_model(Bridge(spans=(L,), element_length=le)).frequencies_hz
        errs.append(f[2] / _f_ss(3) - 1)
    assert errs[0] > 0 and errs[1] > 0
    assert 12 < errs[0] / errs[1] < 20  # 2⁴ = 16


def test_mode_shapes_mass_normalised(single):
    phi = single.modes
    assert np.allclose(phi.T @ single.M @ phi, np.eye(single.n_free), atol=1e-9)
    assert np.allclose(phi.T @ single.K @ phi, np.diag(single.omega**2), rtol=0, atol=1e-6 * single.omega[-1] ** 2)
    # mode 1 deflection is a half sine
    w = single.deflection_matrix @ phi[:, 0]
    shape = np.sin(np.pi * single.x_nodes / L)
    w = w / w[15]
    assert np.max(np.abs(w - shape)) < 1e-5


def test_two_equal_spans_share_first_frequency(single, double):
    """The 2-span's first mode is antisymmetric (zero moment at B): a single-span mode per span."""
    f2 = double.frequencies_hz
    assert abs(f2[0] / _f_ss(1) - 1) < 1e-3
    # the FE antisymmetric mode is exactly the FE single-span mode
    assert f2[0] == pytest.approx(single.frequencies_hz[0], rel=1e-9)
    w = double.deflection_matrix @ double.modes[:, 0]
    assert np.allclose(w, -w[::-1], atol=1e-9 * np.abs(w).max())
    # second mode: symmetric, the propped-cantilever mode, tan(λL) = tanh(λL)
    lam_L = brentq(lambda z: np.tan(z) - np.tanh(z), 3.5, 4.5)
    assert lam_L == pytest.approx(3.9266, abs=1e-4)
    f_sym = lam_L**2 / (2 * np.pi * L**2) * np.sqrt(EI / MU)
    assert abs(f2[1] / f_sym - 1) < 1e-4
    w = double.deflection_matrix @ double.modes[:, 1]
    assert np.allclose(w, w[::-1], atol=1e-9 * np.abs(w).max())


def test_three_equal_spans_share_first_frequency(single):
    f3 = build_bridge_model(load_bridge("continuous-3x15")).frequencies_hz
    assert f3[0] == pytest.approx(single.frequencies_hz[0], rel=1e-9)
    assert abs(f3[0] / _f_ss(1) - 1) < 1e-3


def test_dense_modes_are_scipys_divide_and_conquer_modes_exactly(double):
    omega, modes = eigen.dense_modes(double.K, double.M)
    omega2, reference = scipy.linalg.eigh(double.K, double.M, driver="gvd")
    assert np.array_equal(omega, np.sqrt(omega2)) and np.array_equal(modes, reference)


@pytest.mark.parametrize("name", ["simply-supported-15", "continuous-2x15", "continuous-3x15"])
def test_the_modes_static_response_is_the_stiffness_inverse_to_its_own_accuracy(name):
    """``Φ Ω⁻² Φᵀ = K⁻¹`` (every mode kept). LAPACK's eigenvalues carry absolute errors of about ε·λ_max, so
    unrefined the lowest modes' frequencies are off by ε·λ_max/λ₁ relative (λ_max/λ₁ ≈ 2e7 here) and the
    modes' flexibility missed ``K⁻¹`` by 5–9e-10 (measured); refined (``engine.eigen.refine_modes``) it is as
    accurate as the Cholesky solve itself. The reference is ``K⁻¹`` from a Cholesky factor, improved by one
    step of iterative refinement (residual ``I − K X`` in double)."""
    model = build_bridge_model(load_bridge(name))
    K = model.K
    inverse = scipy.linalg.cho_solve(scipy.linalg.cho_factor(K), np.eye(K.shape[0]))
    inverse += scipy.linalg.cho_solve(scipy.linalg.cho_factor(K), np.eye(K.shape[0]) - K @ inverse)
    modal = (model.modes / model.omega**2) @ model.modes.T
    scale = np.abs(inverse).max()
    assert np.abs(modal - inverse).max() < 3e-11 * scale
    raw_omega, raw_modes = eigen.dense_modes(K, model.M)
    raw = (raw_modes / raw_omega**2) @ raw_modes.T
    assert np.abs(raw - inverse).max() > 5 * np.abs(modal - inverse).max()   # what the refinement is for (measured: 60–430x)


def test_the_refinement_helps_most_where_lapack_is_worst():
    """Unequal long spans (60, 20 and 60 m, 558 free DOFs): LAPACK's modal flexibility misses ``K⁻¹`` by
    1.6e-7 (measured), the refined one by 4e-10 — the rounding of the products themselves, ``cond K`` ≈ 6e7."""
    bridge = dataclasses.replace(load_bridge("simply-supported-15"), spans=(60.0, 20.0, 60.0), name="unequal")
    model = build_bridge_model(bridge)
    K = model.K
    inverse = scipy.linalg.cho_solve(scipy.linalg.cho_factor(K), np.eye(K.shape[0]))
    scale = np.abs(inverse).max()
    refined = np.abs((model.modes / model.omega**2) @ model.modes.T - inverse).max()
    raw_omega, raw_modes = eigen.dense_modes(K, model.M)
    raw = np.abs((raw_modes / raw_omega**2) @ raw_modes.T - inverse).max()
    assert refined < 2e-9 * scale and raw > 20 * refined


def test_refined_modes_stay_mass_orthonormal_ascending_eigenpairs():
    """The refined set is still an eigendecomposition: ``ΦᵀMΦ = I``, ``ΦᵀKΦ = Ω²`` (to round-off of
    λ_max), ascending, each residual ``Kφ − ω²Mφ`` as small as LAPACK's own; only the low modes changed."""
    model = build_bridge_model(load_bridge("continuous-2x15"))
    K, M, omega, modes = model.K, model.M, model.omega, model.modes
    n = len(omega)
    assert np.all(np.diff(omega) > 0)
    assert np.abs(modes.T @ M @ modes - np.eye(n)).max() < 1e-13
    assert np.abs(modes.T @ K @ modes - np.diag(omega**2)).max() < 1e-13 * omega[-1] ** 2
    raw_omega, raw_modes = eigen.dense_modes(K, M)
    residual = np.abs(K @ modes - (M @ modes) * omega**2).max(axis=0)
    raw_residual = np.abs(K @ raw_modes - (M @ raw_modes) * raw_omega**2).max(axis=0)
    assert np.all(residual <= 2 * raw_residual.max())
    changed = np.flatnonzero(omega != raw_omega)
    assert 0 < len(changed) < n // 2 and changed.max() < n // 2      # the lowest modes, whose error is relative
    assert np.array_equal(modes[:, n // 2:], raw_modes[:, n // 2:])


def test_refinement_of_repeated_eigenvalues_keeps_the_modes_orthonormal():
    """Two identical, uncoupled beams: every eigenvalue twice, so LAPACK returns some basis of each
    two-dimensional eigenspace. The refined set is still an orthonormal set of eigenpairs (each pair the
    single beam's), its flexibility ``K⁻¹``."""
    single = build_bridge_model(load_bridge("simply-supported-15"))
    K, M = scipy.linalg.block_diag(single.K, single.K), scipy.linalg.block_diag(single.M, single.M)
    omega, modes = eigen.refine_modes(K, M, *eigen.dense_modes(K, M))
    n = len(omega)
    assert np.all(np.isfinite(modes)) and np.all(np.diff(omega) >= 0)
    assert np.allclose(omega[0::2], omega[1::2], rtol=1e-12) and np.allclose(omega[0::2], single.omega, rtol=1e-11)
    assert np.abs(modes.T @ M @ modes - np.eye(n)).max() < 1e-13
    assert np.abs(K @ modes - (M @ modes) * omega**2).max() < 1e-13 * np.abs(K).max()
    inverse = scipy.linalg.cho_solve(scipy.linalg.cho_factor(K), np.eye(n))
    modal = (modes / omega**2) @ modes.T
    assert np.abs(modal - inverse).max() < 3e-11 * np.abs(inverse).max()


def test_refinement_only_orthogonalises_modes_closer_than_its_own_error():
    """The refinement's corrections divide by the gaps between eigenvalues; two modes closer than the
    products' own error are only made orthogonal. Here an exactly repeated eigenvalue (4, twice) with a
    basis that is not orthogonal: the gap is exactly zero, and dividing by it would give NaN."""
    approx = np.array([[1.0, 1e-9], [0.0, 1.0]])
    omega, modes = eigen.refine_modes(4.0 * np.eye(2), np.eye(2), np.array([2.0, 2.0]), approx, tolerance=0.0)
    assert np.all(np.isfinite(modes)) and np.array_equal(omega, [2.0, 2.0])
    assert np.abs(modes.T @ modes - np.eye(2)).max() < 1e-15


def test_a_started_model_solves_its_modes_beside_the_caller_and_is_the_built_model(monkeypatch):
    """``start_bridge_model`` returns before the modes are solved (a crossing makes its road meanwhile):
    the solve here waits until the caller has gone on, so a solve in the caller's thread fails."""
    bridge = load_bridge("continuous-2x15")
    caller_went_on, solved_in = threading.Event(), []
    dense_modes = eigen.dense_modes

    def solve(K, M):
        solved_in.append(threading.current_thread())
        assert caller_went_on.wait(60), "the caller waited for the modes"
        return dense_modes(K, M)

    monkeypatch.setattr(eigen, "dense_modes", solve)
    pending = start_bridge_model(bridge)
    caller_went_on.set()
    model = pending.result()
    monkeypatch.undo()
    assert solved_in and solved_in[0] is not threading.current_thread()
    built = build_bridge_model(bridge)
    for name in ("x_nodes", "free_dofs", "K", "M", "C", "omega", "modes", "moment_matrix", "static_flexibility"):
        assert np.array_equal(getattr(model, name), getattr(built, name)), name
    assert (model.alpha, model.beta, model.sections) == (built.alpha, built.beta, built.sections)


FORKED_SOLVE = """
import multiprocessing, numpy as np
from engine.bridge import start_bridge_model
from engine.presets import load_bridge

def child(bridge, queue):
    queue.put(start_bridge_model(bridge).result().omega)

if __name__ == "__main__":
    bridge = load_bridge("simply-supported-15")
    parent = start_bridge_model(bridge).result().omega         # the parent's solver thread is running now
    context = multiprocessing.get_context("fork")
    queue = context.Queue()
    process = context.Process(target=child, args=(bridge, queue))
    process.start()
    try:
        print(np.array_equal(queue.get(timeout=60), parent))
    finally:
        process.join(5)
        if process.is_alive():
            process.terminate()
"""


def test_a_forked_process_starts_its_own_solver_thread(tmp_path):
    """A child forked after the parent has solved in the background does not inherit that thread; its
    own solve must not wait on it forever (``queue.get`` fails after 60 s instead). Run in a fresh process
    of its own, which has no threads but the solver's when it forks."""
    root = Path(__file__).resolve().parents[1]
    script = tmp_path / "forked_solve.py"
    script.write_text(FORKED_SOLVE)
    process = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120, cwd=root,
                             env=os.environ | {"PYTHONPATH": str(root)})
    assert process.stdout.strip().splitlines()[-1:] == ["True"], process.stdout + process.stderr


def test_the_solver_thread_can_be_stopped_and_starts_again():
    """The study workers' fork server stops it before it forks (engine.worker_preload)."""
    import threading

    from engine.bridge import start_bridge_model, stop_solver_thread

    bridge = Bridge(spans=(6.0, 9.0), element_length=0.5)
    first = start_bridge_model(bridge).result()
    assert any(t.name.startswith("vbi-modes") for t in threading.enumerate())
    stop_solver_thread()
    assert not any(t.name.startswith("vbi-modes") for t in threading.enumerate())
    again = start_bridge_model(bridge).result()
    np.testing.assert_array_equal(again.modes, first.modes)
    np.testing.assert_array_equal(again.omega, first.omega)


# ---------------------------------------------------------------------------
# Rayleigh damping
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("spans, zeta", [((15.0,), 0.03), ((15.0, 15.0), 0.03), ((6.0, 9.0), 0.07)])
def test_rayleigh_damping_ratio_exact_at_modes_1_and_2(spans, zeta):
    model = build_bridge_model(Bridge(spans=spans, damping_ratio=zeta, element_length=0.5))
    phi, w = model.modes, model.omega
    modal_c = phi.T @ model.C @ phi
    d = np.diag(modal_c)
    off = modal_c - np.diag(d)
    assert np.max(np.abs(off)) < 1e-8 * np.max(np.abs(d))         # classical damping: diagonal
    assert np.allclose(d, model.alpha + model.beta * w**2, rtol=1e-8)
    ratios = d / (2 * w)
    # (ΦᵀCΦ is only as orthogonal as the eigenvectors: ~1e-10 relative)
    assert ratios[0] == pytest.approx(zeta, rel=1e-8)
    assert ratios[1] == pytest.approx(zeta, rel=1e-8)
    assert d[0] == pytest.approx(2 * zeta * w[0], rel=1e-8)
    assert d[1] == pytest.approx(2 * zeta * w[1], rel=1e-8)
    # the Rayleigh curve ζ(ω) = α/(2ω) + βω/2 itself passes exactly through ζ at ω1, ω2
    for wn in w[:2]:
        assert model.alpha / (2 * wn) + model.beta * wn / 2 == pytest.approx(zeta, rel=1e-13)
    # Rayleigh curve: above ζ for the higher modes
    assert np.all(ratios[2:] > zeta)
    # C = αM + βK itself
    assert np.allclose(model.C, model.alpha * model.M + model.beta * model.K, rtol=1e-12, atol=0)


def test_zero_damping_gives_zero_matrix():
    model = build_bridge_model(Bridge(spans=(6.0,), element_length=1.0, damping_ratio=0.0))
    assert model.alpha == 0.0 and model.beta == 0.0 and not np.any(model.C)


# ---------------------------------------------------------------------------
# static influence lines
# ---------------------------------------------------------------------------
def _ss_moment(x, a, span):
    """Moment at x of a simply supported span for a unit downward load at a (sagging +)."""
    x = np.asarray(x, float)
    return np.where(x <= a, x * (span - a) / span, a * (span - x) / span)


def _ss_deflection(x, a, span):
    """Deflection (upward +) at x of a simply supported span, unit downward load at a."""
    x = np.asarray(x, float)
    b = span - a
    left = -b * x * (span**2 - b**2 - x**2) / (6 * EI * span)
    xr = span - x
    right = -a * xr * (span**2 - a**2 - xr**2) / (6 * EI * span)
    return np.where(x <= a, left, right)


def _element_end_correction(a, le, n_nodes):
    """Expected deviation of the FE nodal moments from the exact ones for a load inside an element.

    Nodal displacements and rotations of Hermite beam elements are exact for any
    load (the consistent load vector makes the Green's function nodally exact), so
    only the loaded element is wrong: its cubic misses the fixed-fixed solution of
    the load inside it. Its end curvatures are therefore off by minus the fixed-end
    moments, i.e. by +a'b'²/le² (left end) and +a'²b'/le² (right end) for a unit
    downward load at a' from the element's left end (b' = le − a'). The engine
    averages the two elements meeting at a node (a single element at the beam
    ends), so an interior node gets half the error, an end node all of it.
    """
    corr = np.zeros(n_nodes)
    e = int(np.floor(a / le + 1e-12))
    ap = a - e * le
    if ap < 1e-12 or ap > le - 1e-12:
        return corr
    bp = le - ap
    for node, value in ((e, ap * bp**2 / le**2), (e + 1, ap**2 * bp / le**2)):
        share = 1.0 if node in (0, n_nodes - 1) else 0.5
        corr[node] = share * value
    return corr


def test_simply_supported_midspan_influence_line_at_nodes(single):
    a = single.x_nodes
    Mi = single.moment_influence(a)
    mid = 15
    assert single.x_nodes[mid] == 7.5
    expected_mid = np.where(a <= L / 2, a / 2, (L - a) / 2)
    assert np.allclose(Mi[:, mid], expected_mid, rtol=0, atol=1e-9 * L)
    assert Mi[mid, mid] == pytest.approx(L / 4, rel=1e-10)
    # whole moment diagram for every nodal load position
    for j, aj in enumerate(a):
        assert np.allclose(Mi[j], _ss_moment(single.x_nodes, aj, L), rtol=0, atol=1e-9 * L)


@pytest.mark.parametrize("a", [0.2, 3.1, 3.25, 5.0 + 1 / 3, 7.4, 7.6, 11.11, 14.9])
def test_simply_supported_moments_for_loads_between_nodes(single, a):
    """Between nodes: exact except at the two nodes of the loaded element (correction derived above)."""
    le = single.bridge.element_length
    Mi = single.moment_influence(np.array([a]))[0]
    exact = _ss_moment(single.x_nodes, a, L)
    corr = _element_end_correction(a, le, single.n_nodes)
    assert np.allclose(Mi, exact + corr, rtol=0, atol=1e-9 * L)
    # the justified tolerance: |error| ≤ max fixed-end moment / 2 = (4/27)·le/2 (interior nodes)
    interior = slice(1, -1)
    assert np.max(np.abs(Mi - exact)[interior]) <= 2 * le / 27 + 1e-9
    # mid-span value: a/2 (a ≤ L/2) within that tolerance
    expected_mid = a / 2 if a <= L / 2 else (L - a) / 2
    assert abs(Mi[15] - expected_mid) <= 2 * le / 27 + 1e-9


@pytest.mark.parametrize("a", [0.5, 3.1, 7.5, 9.77, 14.5])
def test_simply_supported_deflections_nodally_exact(single, a):
    """Hermite elements give exact nodal deflections for any load position."""
    wi = single.deflection_influence(np.array([a]))[0]
    exact = _ss_deflection(single.x_nodes, a, L)
    assert np.all(wi <= 1e-20)  # downward load -> downward deflection
    assert np.allclose(wi, exact, rtol=0, atol=1e-9 * np.abs(exact).max())


def test_load_off_the_deck_gives_nothing(single):
    Mi = single.moment_influence(np.array([-0.3, L + 0.2]))
    assert not np.any(Mi)


def _two_span_MB(a, span):
    """Hogging moment over the internal support of two equal spans, unit load at a in span 1.

    Three-moment equation with M_A = M_C = 0:  2·M_B·(L + L) = −P·a·b·(L + a)/L, b = L − a,
    i.e. M_B = −a(L² − a²)/(4L²).
    """
    return -a * (span**2 - a**2) / (4 * span**2)


def _two_span_MB_force_method(a, span):
    """Independent check: remove support B, restore zero deflection there with reaction R."""
    total = 2 * span
    # deflection at B (x = span) of a 2L simply supported beam: load at a (downward) and unit upward force at B
    d_load = _ss_deflection(np.array([span]), a, total)[0]
    d_unit_up = -_ss_deflection(np.array([span]), span, total)[0]
    R = -d_load / d_unit_up                     # upward reaction at B
    return _ss_moment(np.array([span]), a, total)[0] - R * span / 2


def _two_span_moment(x, a, span):
    """Moment diagram of two equal spans for a unit downward load at a (either span)."""
    x = np.asarray(x, float)
    if a > span:  # mirror
        return _two_span_moment(2 * span - x, 2 * span - a, span)
    MB = _two_span_MB(a, span)
    return np.where(x <= span, _ss_moment(np.minimum(x, span), a, span) + MB * x / span,
                    MB * (2 * span - x) / span)


@pytest.mark.parametrize("a", [1.0, 4.5, 15.0 / np.sqrt(3), 7.5, 12.0])
def test_two_span_hogging_formula_is_right(a):
    """The closed form used below, against the force method (guards the reference itself)."""
    assert _two_span_MB(a, L) == pytest.approx(_two_span_MB_force_method(a, L), rel=1e-12)


def test_two_span_support_moment_influence_line_at_nodes(double):
    B = [s for s in double.sections if s.name == "B1"][0]
    assert B.x == 15.0 and B.kind == "hogging"
    a = double.x_nodes
    Mi = double.moment_influence(a)
    exp_B = np.array([_two_span_moment(np.array([15.0]), aj, L)[0] for aj in a])
    assert np.allclose(Mi[:, B.node], exp_B, rtol=0, atol=1e-9 * L)
    assert np.all(Mi[:, B.node] <= 1e-9)  # always hogging
    # the maximum hogging is at a = L/√3: M_B = −L/(6√3)
    a_star = L / np.sqrt(3)
    assert _two_span_MB(a_star, L) == pytest.approx(-L / (6 * np.sqrt(3)))
    Mstar = double.moment_influence(np.array([a_star]))[0]
    corr = _element_end_correction(a_star, 0.5, double.n_nodes)
    assert corr[B.node] == 0.0
    assert Mstar[B.node] == pytest.approx(-L / (6 * np.sqrt(3)), rel=1e-10)
    # full moment diagrams for nodal loads in both spans
    for j in range(0, len(a), 3):
        assert np.allclose(Mi[j], _two_span_moment(double.x_nodes, a[j], L), rtol=0, atol=1e-9 * L)


@pytest.mark.parametrize("a", [2.3, 7.25, 8.66, 16.1, 29.8])
def test_two_span_moments_for_loads_between_nodes(double, a):
    Mi = double.moment_influence(np.array([a]))[0]
    exact = _two_span_moment(double.x_nodes, a, L)
    corr = _element_end_correction(a, 0.5, double.n_nodes)
    assert np.allclose(Mi, exact + corr, rtol=0, atol=1e-9 * L)


def test_sections(single, double):
    assert [(s.name, s.x, s.node) for s in single.sections] == [("C1", 7.5, 15)]
    names = [(s.name, s.kind, s.x) for s in double.sections]
    assert names == [("C1", "sagging", 7.5), ("C2", "sagging", 22.5), ("B1", "hogging", 15.0)]


def test_load_matrix_reproduces_cubics(single):
    """N_b(x)·q interpolates exactly any cubic field that vanishes at the supports (Hermite cubics)."""
    p = lambda x: x * (L - x) * (x - 4.0)
    dp = lambda x: (L - x) * (x - 4.0) - x * (x - 4.0) + x * (L - x)
    q = np.zeros(2 * single.n_nodes)
    q[0::2] = p(single.x_nodes)
    q[1::2] = dp(single.x_nodes)
    assert np.all(q[2 * single.support_nodes] == 0.0)
    x = np.array([0.0, 0.13, 3.3, 7.5, 7.77, 14.6, L])
    N = single.load_matrix(x)
    assert N.shape == (single.n_free, len(x))
    assert np.allclose(N.T @ q[single.free_dofs], p(x), rtol=0, atol=1e-10 * np.abs(p(x)).max())
    # only the 4 DOFs of one element are touched by a point inside it
    assert np.count_nonzero(N[:, 2]) == 4


def test_modal_shapes_equal_modes_times_load_matrix(double):
    """ψ(x) = Φᵀ N_b(x), element by element, for axle paths that cross nodes, supports and both ends."""
    front = np.concatenate([np.arange(-2.0, 45.0, 0.0833), [0.0, 15.0, 30.0, 29.999999]])
    x = front[:, None] - np.array([0.0, 4.8, 8.4])
    psi = double.modal_shapes(x)
    assert psi.shape == x.shape + (double.n_free,)
    for axle in range(x.shape[1]):
        expected = double.load_matrix(x[:, axle]).T @ double.modes
        assert np.allclose(psi[:, axle], expected, rtol=0, atol=1e-13 * np.abs(expected).max())
    assert np.all(psi[x[:, 0] < 0.0, 0] == 0.0) and np.all(psi[x[:, 2] > 30.0, 2] == 0.0)


# ---------------------------------------------------------------------------
# input validation
# ---------------------------------------------------------------------------
def test_span_not_multiple_of_element_length():
    with pytest.raises(InputError, match=r"span 1: "):
        Bridge(spans=(15.2,), element_length=0.5)
    with pytest.raises(InputError, match=r"span 2: "):
        Bridge(spans=(15.0, 15.3), element_length=0.5)
    Bridge(spans=(15.0, 14.0), element_length=0.5)  # fine


def test_a_span_needs_a_node_at_mid_span():
    """An odd number of elements would put the mid-span section C1 off mid-span (one element: on the support)."""
    for spans, element, message in (((0.5,), 0.5, "span 1: 0.5 m is 1 element(s)"),
                                     ((15.0, 14.5), 0.5, "span 2: 14.5 m is 29 element(s)")):
        with pytest.raises(InputError, match=re.escape(message) + ".*a node lies at mid-span"):
            Bridge(spans=spans, element_length=element)
    model = build_bridge_model(Bridge(spans=(1.0,), element_length=0.5))
    assert model.sections[0].name == "C1" and model.x_nodes[model.sections[0].node] == 0.5


@pytest.mark.parametrize("zeta", [1.0, 1.5, -0.01, float("nan")])
def test_bad_damping_ratio(zeta):
    with pytest.raises(InputError, match="damping_ratio"):
        Bridge(spans=(15.0,), damping_ratio=zeta)


@pytest.mark.parametrize("field", ["E", "I", "mass_per_length", "element_length"])
@pytest.mark.parametrize("value", [0.0, -1.0])
def test_non_positive_properties(field, value):
    with pytest.raises(InputError, match=field):
        Bridge(spans=(15.0,), **{field: value})


def test_non_positive_span():
    with pytest.raises(InputError, match=r"span 1: "):
        Bridge(spans=(0.0,))
    with pytest.raises(InputError, match="spans"):
        Bridge(spans=())
