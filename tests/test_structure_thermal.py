"""Thermal loads (eq. 19-21): free expansion without stress, thermal curvature alpha_T Tm / R."""

import numpy as np
import pytest
import scipy.sparse.linalg as spla
from numpy.testing import assert_allclose

from components.structure.beam import global_matrices, thermal_load_local, tube_section
from components.structure.fem import build_model, straight_beam
from components.structure.geometry import hoop_truss
from components.structure.thermal_loads import thermal_load

ALPHA = 1e-8
SEC = tube_section()


def _solve_fixed_node(model, P, node):
    """Static solution with one node's six DOFs fixed (a statically determinate support)."""
    n = model.mesh.n_dof
    fixed = 6 * node + np.arange(6)
    free = np.setdiff1d(np.arange(n), fixed)
    u = np.zeros(n)
    u[free] = spla.spsolve(model.K[free][:, free].tocsc(), P[free])
    return u


def _element_forces(model, u):
    """Element end forces k_e (T u_e) - f_thermal,e in local axes: zero means no stress."""
    mesh = model.mesh
    ke, _ = global_matrices(mesh.lengths, mesh.frames, model.material, model.section)
    dofs = (6 * mesh.elements[:, :, None] + np.arange(6)).reshape(-1, 12)
    return np.einsum("eij,ej->ei", ke, u[dofs])


@pytest.mark.parametrize("epb", [1, 3])
def test_uniform_rise_is_free_expansion(epb):
    truss = hoop_truss(8, clamped=())
    model = build_model(truss, epb)
    nb = truss.n_beams
    dT = 150.0
    P = thermal_load(model, np.full(nb, 330.0 + dT), 0.0, 0.0, 330.0, ALPHA)
    # self-equilibrated: no net force and no net moment
    d = P.reshape(-1, 6)
    x = model.mesh.nodes
    assert_allclose(d[:, :3].sum(0), 0.0, atol=1e-9)
    assert_allclose((np.cross(x, d[:, :3]) + d[:, 3:]).sum(0), 0.0, atol=1e-9)
    node0 = 5
    u = _solve_fixed_node(model, P, node0).reshape(-1, 6)
    assert_allclose(u[:, :3], ALPHA * dT * (x - x[node0]), rtol=0, atol=1e-9 * ALPHA * dT * 10)
    assert_allclose(u[:, 3:], 0.0, atol=1e-12)
    # no stress: the elastic forces equal the thermal loads element by element
    fe = _element_forces(model, u.ravel())
    ne = model.mesh.n_elements
    fl = thermal_load_local(model.material.E, model.section, ALPHA, np.full(ne, dT), 0.0, 0.0)
    fg = np.einsum("eji,ebj->ebi", model.mesh.frames, fl.reshape(ne, 4, 3)).reshape(ne, 12)
    assert_allclose(fe, fg, atol=1e-9 * np.abs(fg).max())


@pytest.mark.parametrize("axis", ["y", "z"])
def test_cantilever_perturbation_curvature(axis):
    """A positive Tm along ey (ez) makes the +ey (+ez) side hotter and longer: the beam
    curves away from it with curvature alpha_T Tm / R (so the tip moves towards -ey/-ez)."""
    p1 = np.array([0.5, -1.2, 2.0])
    truss = straight_beam(p1=p1)
    model = build_model(truss, 10)
    Tm = 8.0
    ty, tz = (Tm, 0.0) if axis == "y" else (0.0, Tm)
    P = thermal_load(model, 330.0, ty, tz, 330.0, ALPHA)
    free = np.arange(6, model.mesh.n_dof)
    u = np.zeros(model.mesh.n_dof)
    u[free] = spla.spsolve(model.K[free][:, free].tocsc(), P[free])
    d = u.reshape(-1, 6)
    ex, ey, ez = truss.frames[0]
    n_axis = ey if axis == "y" else ez
    kappa = ALPHA * Tm / SEC.r_outer
    x = (model.mesh.nodes - model.mesh.nodes[0]) @ ex  # arc length of every node
    # deflection towards -n_axis: v(x) = -kappa x^2 / 2 (exact for constant curvature)
    assert_allclose(d[:, :3] @ n_axis, -0.5 * kappa * x**2, rtol=1e-9, atol=1e-18)
    assert_allclose(d[:, :3] @ ex, 0.0, atol=1e-18)
    # section rotation grows linearly: |theta| = kappa x about the other section axis
    other = ez if axis == "y" else ey
    sign = 1.0 if axis == "z" else -1.0  # rz = dv/dx, ry = -dw/dx
    assert_allclose(d[:, 3:] @ other, sign * kappa * x, rtol=1e-9, atol=1e-18)
    curvature = np.gradient(np.gradient(d[:, :3] @ n_axis, x), x)[2:-2]
    assert_allclose(np.abs(curvature), kappa, rtol=1e-6)


def test_mean_rise_cantilever_elongates():
    model = build_model(straight_beam(p1=(0.0, 3.0, 0.0)), 4)
    P = thermal_load(model, 400.0, 0.0, 0.0, 330.0, ALPHA)
    free = np.arange(6, model.mesh.n_dof)
    u = np.zeros(model.mesh.n_dof)
    u[free] = spla.spsolve(model.K[free][:, free].tocsc(), P[free])
    assert_allclose(u.reshape(-1, 6)[1, :3], [0.0, ALPHA * 70.0 * 3.0, 0.0], atol=1e-18)


def test_eq19_axial_force_value():
    f = thermal_load_local(210e9, SEC, ALPHA, np.array([10.0]), 0.0, 0.0)[0]
    nt = 210e9 * SEC.A * ALPHA * 10.0
    assert_allclose(f[[0, 6]], [-nt, nt])
    assert_allclose(np.delete(f, [0, 6]), 0.0)
    f = thermal_load_local(210e9, SEC, ALPHA, np.array([0.0]), 3.0, 0.0)[0]
    mt = 210e9 * SEC.I * ALPHA * 3.0 / SEC.r_outer  # eq. (20)-(21): E I alpha Tm / R
    assert_allclose(np.abs(f[[5, 11]]), mt)
    assert f[5] == -f[11]
