"""The 12-DOF frame element against closed forms: element invariants, cantilever
frequencies (bending in both planes, axial, torsion) and their convergence order."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from components.errors import ParameterError
from components.structure.beam import (Material, global_matrices, local_mass, local_stiffness,
                                       transformation, tube_section)
from components.structure.fem import build_model, modal_analysis, straight_beam

SEC = tube_section()
MAT = Material()
L_BEAM = np.sqrt(1.0 + 4.0 + 9.0)  # skewed cantilever: exercises the transformation
P1 = np.array([1.0, 2.0, 3.0])


def _rigid_local(L):
    """Six rigid-body motions of a beam along local x from 0 to L, as 12-vectors."""
    out = []
    for a in range(3):
        v = np.zeros(12)
        v[a] = v[6 + a] = 1.0
        out.append(v)
    # rotations: theta x r with r = (0,0,0) at i and (L,0,0) at j
    for a in range(3):
        th = np.zeros(3)
        th[a] = 1.0
        v = np.zeros(12)
        v[3:6] = v[9:12] = th
        v[6:9] = np.cross(th, [L, 0.0, 0.0])
        out.append(v)
    return np.array(out).T


def test_element_matrices_invariants():
    L = np.array([0.3, 2.0])
    k = local_stiffness(L, MAT.E, MAT.G, SEC.A, SEC.I, SEC.I, SEC.J)
    m = local_mass(L, MAT.rho, SEC.A, SEC.Ip)
    for e in range(2):
        assert_allclose(k[e], k[e].T, rtol=0, atol=1e-9 * np.abs(k[e]).max())
        assert_allclose(m[e], m[e].T, rtol=0, atol=1e-15)
        ev = np.linalg.eigvalsh(k[e])
        assert np.sum(np.abs(ev) < 1e-9 * ev.max()) == 6  # exactly six rigid-body modes
        assert np.all(ev > -1e-9 * ev.max())
        assert np.all(np.linalg.eigvalsh(m[e]) > 0)
        R = _rigid_local(L[e])
        assert_allclose(k[e] @ R, 0.0, atol=1e-9 * np.abs(k[e]).max())
        # rigid translation: kinetic mass rho A L; rigid axial spin: rho Ip L
        assert_allclose(R[:, 0] @ m[e] @ R[:, 0], MAT.rho * SEC.A * L[e], rtol=1e-13)
        assert_allclose(R[:, 3] @ m[e] @ R[:, 3], MAT.rho * SEC.Ip * L[e], rtol=1e-13)
        # rigid rotation about local z through node i: rho A L^3 / 3 (no bending rotary inertia)
        assert_allclose(R[:, 5] @ m[e] @ R[:, 5], MAT.rho * SEC.A * L[e] ** 3 / 3, rtol=1e-12)


def test_transformation_is_orthogonal_and_invariant():
    rng = np.random.default_rng(0)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    q *= np.sign(np.linalg.det(q))
    t = transformation(q[None])[0]
    assert_allclose(t @ t.T, np.eye(12), atol=1e-14)
    kg, mg = global_matrices(np.array([2.0]), q[None], MAT, SEC)
    kl = local_stiffness([2.0], MAT.E, MAT.G, SEC.A, SEC.I, SEC.I, SEC.J)[0]
    # eigenvalues do not depend on the orientation
    assert_allclose(np.linalg.eigvalsh(kg[0]), np.linalg.eigvalsh(kl), rtol=1e-10, atol=1e-3)


def test_section_properties_table1():
    assert_allclose(SEC.A, 1.228e-5, rtol=2e-3)
    assert_allclose(SEC.I, 5.70e-10, rtol=2e-3)
    assert_allclose(SEC.J, 2 * SEC.I)
    assert_allclose(MAT.G, 210e9 / 2.6)


def _cantilever_exact():
    """Closed-form cantilever frequencies (rad/s) by kind."""
    c = np.sqrt(MAT.E * SEC.I / (MAT.rho * SEC.A * L_BEAM**4))
    bl = np.array([1.875104069, 4.694091133, 7.854757438])
    n = np.arange(1, 3)
    return {
        "bend": bl**2 * c,
        "axial": (2 * n - 1) * np.pi / (2 * L_BEAM) * np.sqrt(MAT.E / MAT.rho),
        "torsion": (2 * n - 1) * np.pi / (2 * L_BEAM) * np.sqrt(MAT.G * SEC.J / (MAT.rho * SEC.Ip)),
    }


def _cantilever_modes(n_el, n_modes):
    model = build_model(straight_beam(p1=P1), n_el, MAT, SEC)
    res = modal_analysis(model, n_modes, method="dense")
    fr = model.mesh.frames[0]
    kinds = []
    for m in range(n_modes):
        d = res.Phi[:, m].reshape(-1, 6)
        u_loc = d[:, :3] @ fr.T
        r_loc = d[:, 3:] @ fr.T
        share = {
            "axial": np.sum(u_loc[:, 0] ** 2),
            "bend_y": np.sum(u_loc[:, 1] ** 2),
            "bend_z": np.sum(u_loc[:, 2] ** 2),
            "torsion": np.sum(r_loc[:, 0] ** 2) * SEC.Ip / SEC.A,
        }
        kinds.append(max(share, key=share.get))
    return res.omega, kinds


def _pick(omega, kinds, kind, k):
    return omega[[i for i, s in enumerate(kinds) if s == kind][k]]


def test_cantilever_20_elements_matches_closed_form():
    omega, kinds = _cantilever_modes(20, 60)
    ex = _cantilever_exact()
    for plane in ("bend_y", "bend_z"):
        for k in range(3):
            assert_allclose(_pick(omega, kinds, plane, k), ex["bend"][k], rtol=5e-3)
    for k in range(2):
        assert_allclose(_pick(omega, kinds, "axial", k), ex["axial"][k], rtol=5e-3)
        assert_allclose(_pick(omega, kinds, "torsion", k), ex["torsion"][k], rtol=5e-3)


def _slope(ns, errs):
    return np.polyfit(np.log(ns), np.log(errs), 1)[0]


def test_convergence_orders():
    """Hermite bending: eigenvalue error O(h^4); linear axial/torsion: O(h^2)."""
    ex = _cantilever_exact()
    ns = np.array([4, 8, 16, 32])
    eb, ea, et = [], [], []
    for n in ns:
        omega, kinds = _cantilever_modes(int(n), min(6 * n, 40))
        eb.append(_pick(omega, kinds, "bend_y", 1) / ex["bend"][1] - 1)
        ea.append(_pick(omega, kinds, "axial", 0) / ex["axial"][0] - 1)
        et.append(_pick(omega, kinds, "torsion", 0) / ex["torsion"][0] - 1)
    eb, ea, et = map(np.asarray, (eb, ea, et))
    assert np.all(eb > 0) and np.all(ea > 0) and np.all(et > 0)  # consistent mass: upper bounds
    assert abs(_slope(ns, eb) + 4.0) < 0.3
    assert abs(_slope(ns, ea) + 2.0) < 0.1
    assert abs(_slope(ns, et) + 2.0) < 0.1


def test_section_errors():
    with pytest.raises(ParameterError, match="r_outer"):
        tube_section(0.0, 0.001)
    with pytest.raises(ParameterError, match="r_inner"):
        tube_section(0.01, -0.001)
    with pytest.raises(ParameterError, match="r_inner.*below r_outer"):
        tube_section(0.01, 0.01)
    with pytest.raises(ParameterError, match=r"material\.E"):
        Material(E=0.0)
    with pytest.raises(ParameterError, match=r"material\.rho"):
        Material(rho=-1.0)
    with pytest.raises(ParameterError, match=r"material\.nu"):
        Material(nu=0.5)
