"""Hoop-truss FE model and modes: Table 2, invariants, solvers, labels, bad input."""

import numpy as np
import pytest
import scipy.linalg as sla
from numpy.testing import assert_allclose

from components.errors import ParameterError
from components.structure.coupling import modal_model
from components.structure.fem import build_mesh, build_model, modal_analysis, mode_labels
from components.structure.geometry import hoop_truss

TABLE2_HZ = np.array([0.0956, 0.1450, 0.2656, 0.5135, 0.5621, 0.9534])


@pytest.fixture(scope="module")
def paper_model():
    return build_model(hoop_truss())


def test_table2_within_1p5_percent(paper_model):
    res = modal_analysis(paper_model, 6)
    assert_allclose(res.frequencies_hz, TABLE2_HZ, rtol=0.015)
    # refining the mesh changes them by far less than the tolerance
    fine = modal_analysis(build_model(hoop_truss(), 4), 6, method="sparse")
    assert_allclose(fine.frequencies_hz, res.frequencies_hz, rtol=2e-3)


def test_uniform_diagonals_lower_mode1(paper_model):
    # with all diagonals one way mode 1 is ~3.6 % below Table 2
    f1 = modal_analysis(build_model(hoop_truss(pattern="uniform")), 1).frequencies_hz[0]
    assert -0.05 < f1 / TABLE2_HZ[0] - 1 < -0.025


def test_mass_with_sqrt2_diagonals(paper_model):
    A = np.pi * (9.733e-3**2 - 9.53e-3**2)
    L = 16 * 3 * 2.0 + 16 * 2.0 * np.sqrt(2.0)
    assert_allclose(paper_model.mass(), 7860 * A * L, rtol=1e-12)
    assert_allclose(paper_model.mass(), 13.64, atol=0.01)
    # the paper's 12.3595 kg is 128 m of tube
    assert_allclose(7860 * A * 128.0, 12.3595, rtol=2e-3)


@pytest.mark.parametrize("epb", [1, 2])
def test_matrix_invariants(epb):
    m = build_model(hoop_truss(5, clamped=()), epb)
    K, M = m.K.toarray(), m.M.toarray()
    assert_allclose(K, K.T, rtol=0, atol=1e-12 * np.abs(K).max())
    assert_allclose(M, M.T, rtol=0, atol=1e-15)
    ek = sla.eigvalsh(K, M)
    assert np.all(ek > -1e-9 * ek.max())  # K positive semi-definite
    assert np.all(sla.eigvalsh(M) > 0)  # M positive definite
    # an unconstrained truss has exactly six zero-frequency (rigid-body) modes
    assert np.sum(ek < 1e-9 * ek.max()) == 6
    assert ek[6] > 1e-3  # first elastic (rad^2/s^2)


@pytest.mark.parametrize("method", ["dense", "sparse"])
def test_free_free_six_rigid_modes(method):
    m = build_model(hoop_truss(8, clamped=()), 2)
    res = modal_analysis(m, 10, constrained=False, method=method)
    assert np.all(res.frequencies_hz[:6] < 1e-4)
    assert res.frequencies_hz[6] > 0.1
    assert_allclose(res.Phi.T @ (m.M @ res.Phi), np.eye(10), atol=1e-10)


@pytest.mark.parametrize("method", ["dense", "sparse"])
def test_modes_m_orthonormal_and_eigen(paper_model, method):
    res = modal_analysis(paper_model, 8, method=method)
    Phi = res.Phi
    assert_allclose(Phi.T @ (paper_model.M @ Phi), np.eye(8), atol=1e-10)
    assert_allclose(Phi.T @ (paper_model.K @ Phi), np.diag(res.omega**2), atol=1e-9)
    assert_allclose(Phi[paper_model.mesh.fixed_dofs()], 0.0)
    # K phi = w^2 M phi on the free DOFs
    free = paper_model.mesh.free_dofs()
    r = (paper_model.K @ Phi - paper_model.M @ Phi * res.omega**2)[free]
    assert np.abs(r).max() < 1e-8 * np.abs(paper_model.K @ Phi).max()


def test_sparse_equals_dense_on_refined_mesh():
    m = build_model(hoop_truss(), 3)
    d = modal_analysis(m, 10, method="dense")
    s = modal_analysis(m, 10, method="sparse")
    # K's condition number (axial vs bending stiffness, ~1e12) limits both to ~1e-9
    assert_allclose(s.omega, d.omega, rtol=1e-8)
    # same modes up to sign (distinct frequencies)
    assert_allclose(np.abs(np.sum(s.Phi * (m.M @ d.Phi), axis=0)), 1.0, atol=1e-7)


def test_mesh_numbering():
    t = hoop_truss(4)
    mesh = build_mesh(t, 3)
    assert mesh.n_nodes == 8 + 16 * 2
    assert mesh.n_elements == 48
    assert_allclose(mesh.nodes[:8], t.nodes)
    # the elements of a beam chain from node i to node j
    for b in range(t.n_beams):
        e = mesh.elements[3 * b:3 * b + 3]
        assert e[0, 0] == t.beams[b, 0] and e[-1, 1] == t.beams[b, 1]
        assert np.all(e[1:, 0] == e[:-1, 1])
    assert_allclose(np.bincount(mesh.element_beam, mesh.lengths), t.lengths)


def test_labels_from_energy_shares(paper_model):
    res = modal_analysis(paper_model, 6)
    labels, shares = mode_labels(paper_model, res.Phi)
    assert_allclose(shares.sum(axis=1), 1.0)
    # Table 2 says roll, bend, respiration, torsion, respiration, respiration; our energy
    # rule agrees except mode 4, which it finds dominated by axial (out-of-plane) motion;
    # of the six it is the one with the largest torsion (section twist) share
    assert labels == ["roll", "bend", "respiration", "bend", "respiration", "respiration"]
    assert np.argmax(shares[:, 3]) == 3 and shares[3, 3] > 0.1
    # the labels do not depend on the subdivision
    fine = build_model(hoop_truss(), 3)
    lf, sf = mode_labels(fine, modal_analysis(fine, 6, method="sparse").Phi)
    assert lf == labels
    assert_allclose(sf, shares, atol=2e-3)


def test_bad_input_errors():
    with pytest.raises(ParameterError, match="n_bays.*>= 3"):
        hoop_truss(2)
    with pytest.raises(ParameterError, match=r"clamped.*\[33\] do not exist"):
        hoop_truss(16, clamped=(1, 33))
    with pytest.raises(ParameterError, match=r"material\.E"):
        modal_model(E=-1.0)
    with pytest.raises(ParameterError, match=r"material\.rho"):
        modal_model(rho=0.0)
    with pytest.raises(ParameterError, match="r_outer"):
        modal_model(r_outer=0.0)
    with pytest.raises(ParameterError, match="r_inner"):
        modal_model(r_inner=0.02)
    m = build_model(hoop_truss(3))
    n_free = 6 * 6 - 12
    with pytest.raises(ParameterError, match=rf"n_modes = {n_free + 1}.*1\.\.{n_free}"):
        modal_analysis(m, n_free + 1)
    with pytest.raises(ParameterError, match="no clamped node"):
        modal_analysis(build_model(hoop_truss(4, clamped=())), 3)
    with pytest.raises(ParameterError, match="elements_per_beam"):
        build_mesh(hoop_truss(4), 0)
    with pytest.raises(ParameterError, match="method"):
        modal_analysis(m, 3, method="lobpcg")
