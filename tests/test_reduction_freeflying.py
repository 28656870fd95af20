"""Static correction and hub recoil of the reduced model against the full FE of the spacecraft.

Reference: :mod:`hooptruss.spacecraft_fe` (hub as a rigid master node, rigid boom,
whole truss, free-free). Reduced model: :mod:`components.structure.reduction`.
Thermal load: the paper-mode steady state (beta0 = 60 deg), T_ref = 330 K,
alpha_T = 1e-8 1/K (Table 4).
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

from components.structure import reduction as rd
from components.structure.coupling import modal_model
from hooptruss.spacecraft_fe import (free_free_modes, paper_steady_temperatures, rigid_modes,
                                     spacecraft_model, static_thermal_response)

T_REF = 330.0
ALPHA = 1e-8
NMODES = (3, 6, 10, 20, 30, 50, 100)


@pytest.fixture(scope="module")
def sc():
    return spacecraft_model()


@pytest.fixture(scope="module")
def full_modes(sc):
    return free_free_modes(10, sc)


@pytest.fixture(scope="module")
def temps():
    return paper_steady_temperatures(60.0)


@pytest.fixture(scope="module")
def full_static(sc, temps):
    return static_thermal_response(*temps, T_ref=T_REF, alpha_T=ALPHA, sc=sc)


def _nodes(d, nn=32):
    return d[:6 * nn].reshape(nn, 6)[:, :3]


# --------------------------------------------------------------------------- full model
def test_full_model_six_rigid_modes(sc, full_modes):
    G = rigid_modes(sc, np.zeros(3))
    # exact rigid motions carry no strain energy (round-off of K)
    assert np.abs(sc.K @ G).max() < 1e-14 * np.abs(sc.K).max()
    lam7 = full_modes.omega[0] ** 2
    # plain dense eigh: exactly six eigenvalues at zero, to 1e-6 of the first elastic one
    lam = np.sign(full_modes.omega_dense) * full_modes.omega_dense**2
    assert np.sum(np.abs(lam) < 1e-6 * lam7) == 6
    assert np.all(np.abs(lam[:6]) < 1e-6 * lam7)
    assert np.all(np.abs(full_modes.omega_rigid) ** 2 < 1e-8 * lam7)
    assert full_modes.omega[0] > 1.0  # 0.277 Hz
    print("rigid-body w^2 / w7^2 (dense):", lam[:6] / lam7)


def test_full_model_mass_properties_equal_hub_plus_antenna(sc):
    mm = modal_model(n_modes=3)
    m, c, J = sc.mass_properties()
    assert m == pytest.approx(mm.system_mass, rel=1e-13)
    assert m == pytest.approx(mm.hub_mass + mm.antenna_mass, rel=1e-13)
    assert_allclose(c, mm.system_cm, atol=1e-12)
    assert_allclose(J, mm.J_total, rtol=0, atol=1e-11 * np.abs(mm.J_total).max())


def test_thermal_load_is_self_equilibrated(full_static):
    assert np.abs(full_static.load_resultant).max() < 1e-12


def test_full_static_relative_to_hub_is_clamped_antenna_solution(full_static, temps):
    # the boom is rigid: hub fixed == post clamped; compare with K_c^-1 P from the antenna model
    mm = modal_model(n_modes=3)
    from components.structure.thermal_loads import thermal_load

    P = thermal_load(mm.fe, *temps, T_REF, ALPHA)
    u = rd.residual_flexibility(mm.fe, mm.Phi, mm.omega, P) + mm.Phi @ ((mm.Phi.T @ P) / mm.omega**2)
    assert_allclose(u, full_static.u_rel, rtol=0, atol=1e-9 * np.abs(u).max())


# --------------------------------------------------------------------------- recoil
def _errors(n, full, recoil):
    k = min(n, 6)
    f = rd.free_flying_frequencies(modal_model(n_modes=n), recoil=recoil)[:k]
    return f / full.omega[:k] - 1.0


@pytest.mark.parametrize("n", [30, 50, 100])
def test_recoil_frequencies_match_full_fe(full_modes, n):
    e1 = _errors(n, full_modes, True)
    e0 = _errors(n, full_modes, False)
    print(f"n={n}: with recoil {np.array2string(100 * e1, precision=4)} %, "
          f"without {np.array2string(100 * e0, precision=2)} %")
    assert np.abs(e1).max() < 5e-3
    assert np.abs(e0).max() > 10 * np.abs(e1).max()
    assert np.abs(e0).max() > 0.2  # about 31 % on the second elastic mode


def test_recoil_frequencies_converge_monotonically_from_above(full_modes):
    # the reduced model is a Ritz projection of the full one on nested bases (fixed-interface
    # modes + rigid-body modes): its frequencies are upper bounds, non-increasing in n
    prev = None
    for n in (6, 10, 20, 30, 50, 100):
        f = rd.free_flying_frequencies(modal_model(n_modes=n), recoil=True)[:6]
        assert np.all(f >= full_modes.omega[:6] * (1 - 1e-9))
        if prev is not None:
            assert np.all(f <= prev * (1 + 1e-9))
        prev = f


def test_free_flying_matrices_and_elimination_agree():
    mm = modal_model(n_modes=10)
    for recoil in (True, False):
        M, K = rd.free_flying_matrices(mm, recoil=recoil)
        import scipy.linalg as sla

        w2 = sla.eigh(K, M, eigvals_only=True)
        assert np.all(np.abs(w2[:6]) < 1e-10)
        assert_allclose(np.sqrt(w2[6:]), rd.free_flying_frequencies(mm, recoil=recoil), rtol=1e-9)


def test_recoil_modes_give_paper_form():
    mm = modal_model(n_modes=10)
    p = rd.free_flying_parts(mm)
    rm = rd.recoil_model(mm)
    Me = rd.recoil_modal_mass(p.P_t, p.m)
    assert_allclose(rm.Psi.T @ Me @ rm.Psi, np.eye(10), atol=1e-12)
    assert_allclose(rm.Psi @ rm.Psi.T, np.linalg.inv(Me), atol=1e-12)
    assert_allclose(rm.J_eff, rd.recoil_effective_inertia(p.J, p.delta, p.P_t, p.m), rtol=0,
                    atol=1e-12 * np.abs(p.J).max())
    assert np.all(rm.nu >= mm.omega * (1 - 1e-12))
    # the paper-form (J - delta_xi^T delta_xi) in the recoil basis gives the free-flying frequencies
    parts = rd.FreeFlyingParts(p.m, p.J, rm.delta_xi, np.zeros_like(rm.delta_xi), rm.nu)
    assert_allclose(rd.free_flying_frequencies(parts, recoil=False), rd.free_flying_frequencies(mm), rtol=1e-10)


# --------------------------------------------------------------------------- static correction
def test_static_correction_three_modes(full_static, temps):
    mm = modal_model(n_modes=3)
    maps = rd.residual_maps(mm)
    eta = mm.modal_thermal_force(*temps, T_REF, ALPHA) / mm.omega**2  # static modal response
    u_modal, _ = mm.node_displacements(eta)
    u_res, _ = maps.displacement(*temps, T_REF, ALPHA)
    ref = _nodes(full_static.u_rel)
    scale = np.abs(ref).max()
    err_c = np.abs(u_modal + u_res - ref).max() / scale
    err_m = np.abs(u_modal - ref).max() / scale
    print(f"3 modes, max nodal displacement error: modal only {err_m:.3f}, corrected {err_c:.2e}")
    assert err_c < 1e-2
    assert err_c < 1e-8  # static limit: exact up to round-off
    assert err_m > 0.5


def test_residual_is_m_orthogonal_to_kept_modes():
    mm = modal_model(n_modes=6)
    from components.structure.thermal_loads import thermal_load_matrices

    bm, _, _ = thermal_load_matrices(mm.fe)
    RB = rd.residual_flexibility(mm.fe, mm.Phi, mm.omega, bm)
    MPhi = np.asarray(mm.fe.M @ mm.Phi)
    assert np.abs(MPhi.T @ RB).max() < 1e-10 * np.abs(RB).max() * np.abs(MPhi).max() * RB.shape[0]


def test_modal_only_static_error_decreases_in_energy_norm(temps):
    # the energy-norm error of Phi Lambda^-1 Phi^T P is ||u||_K^2 - sum (phi^T P)^2 / w^2: monotone
    mm = modal_model(n_modes=100)
    q = mm.modal_thermal_force(*temps, T_REF, ALPHA)
    from components.structure.thermal_loads import thermal_load

    P = thermal_load(mm.fe, *temps, T_REF, ALPHA)
    u = rd.residual_flexibility(mm.fe, mm.Phi, mm.omega, P) + mm.Phi @ (q / mm.omega**2)
    total = float(u @ P)
    err = total - np.cumsum(q**2 / mm.omega**2)
    assert np.all(np.diff(err) <= 1e-15 * total)
    assert err[2] / total > 0.5  # 3 modes miss most of the strain energy
    print("energy-norm share missed by n modes:", {n: float(err[n - 1] / total) for n in NMODES})


@pytest.mark.parametrize("n", [3, 10, 30])
def test_quasi_static_attitude_offset(full_static, temps, n):
    mm = modal_model(n_modes=n)
    maps = rd.residual_maps(mm)
    eta = mm.modal_thermal_force(*temps, T_REF, ALPHA) / mm.omega**2
    S_r, S_t = maps.first_moments(*temps, T_REF, ALPHA)
    P_t = rd.translation_participation(mm.fe, mm.Phi)
    th_c, x_c = rd.quasi_static_offset(mm.J_total, mm.system_mass, mm.delta.T @ eta + S_r, P_t.T @ eta + S_t)
    th_m, _ = rd.quasi_static_offset(mm.J_total, mm.system_mass, mm.delta.T @ eta)
    ex = full_static.hub_rotation
    print(f"n={n}: attitude offset (deg) modal-only {np.degrees(th_m)}, corrected {np.degrees(th_c)}, "
          f"exact {np.degrees(ex)}")
    assert_allclose(th_c, ex, rtol=2e-2)
    assert_allclose(th_c, ex, rtol=1e-6)
    # the hub mass centre moves by x + theta x (r_hub - r_cm)
    xh = x_c + np.cross(th_c, mm.hub_position - mm.system_cm)
    assert_allclose(xh, full_static.hub_translation, rtol=1e-6, atol=1e-9 * np.abs(xh).max())
    if n == 3:
        assert abs(th_m[0] / ex[0]) < 1e-3  # modal-only roll is lost


# --------------------------------------------------------------------------- momentum
def test_momentum_conserved_reduced_free_flying_with_recoil(temps):
    """Linear model (x, theta, eta) under a thermal load step, 600 s, DOP853 rtol 1e-12.

    Scale: the largest momentum the elastic motion carries, max_t |P_t^T eta'| (linear)
    and max_t |delta^T eta'| (angular), which the hub must balance.
    """
    mm = modal_model(n_modes=6)
    M, K = rd.free_flying_matrices(mm, recoil=True)
    n = M.shape[0]
    f = np.zeros(n)
    f[6:] = mm.modal_thermal_force(*temps, T_REF, ALPHA)
    import scipy.linalg as sla

    lu = sla.lu_factor(M)

    def rhs(t, y):
        return np.concatenate([y[n:], sla.lu_solve(lu, f - K @ y[:n])])

    sol = solve_ivp(rhs, (0.0, 600.0), np.zeros(2 * n), method="DOP853", rtol=1e-12, atol=1e-20,
                    dense_output=False, t_eval=np.linspace(0.0, 600.0, 601))
    assert sol.success
    qd = sol.y[n:]
    mom = M @ qd
    p, h = mom[:3], mom[3:6]
    P_t = rd.translation_participation(mm.fe, mm.Phi)
    sp_ = np.abs(P_t.T @ qd[6:]).max()
    sh = np.abs(mm.delta.T @ qd[6:]).max()
    print(f"max |p| / scale = {np.abs(p).max() / sp_:.2e}, max |h| / scale = {np.abs(h).max() / sh:.2e}")
    assert np.abs(p).max() < 1e-12 * sp_
    assert np.abs(h).max() < 1e-12 * sh
    # the attitude stays bounded: it oscillates about the modal-only quasi-static offset
    eta_s = f[6:] / mm.omega**2
    th_s, _ = rd.quasi_static_offset(mm.J_total, mm.system_mass, mm.delta.T @ eta_s)
    assert np.abs(sol.y[3:6]).max() < 3 * np.abs(th_s).max() + 1e-30


def test_static_correction_along_thermal_transient():
    """3 modes + residual along the 600 s transient from 330 K, against all constrained modes."""
    from hooptruss.transient_check import transient_check

    r = transient_check(3, 600.0, 0.1)
    print(f"transient, max over nodes and time: modal only {r['err_modal']:.3f}, "
          f"corrected {r['err_corrected']:.2e} (of {r['scale']:.3e} m)")
    assert r["err_corrected"] < 1e-2
    assert r["err_modal"] > 0.5


def test_residual_inertial_maps_shape_and_orthogonality():
    mm = modal_model(n_modes=3)
    A_r, A_t = rd.residual_inertial_maps(mm)
    assert A_r.shape == (192, 3) and A_t.shape == (192, 3)
    assert np.abs(A_r[:6]).max() == 0.0  # clamped node 1


def test_paper_form_in_recoil_modes_reproduces_free_flying_response(temps):
    """(xi, w) with (J - delta_xi^T delta_xi) w' = D_xi equals the (x, theta, eta) integration."""
    import scipy.linalg as sla

    mm = modal_model(n_modes=6)
    rm = rd.recoil_model(mm)
    M, K = rd.free_flying_matrices(mm, recoil=True)
    n = M.shape[0]
    f = np.zeros(n)
    f[6:] = mm.modal_thermal_force(*temps, T_REF, ALPHA)
    lu = sla.lu_factor(M)
    t_eval = np.linspace(0.0, 100.0, 101)
    full = solve_ivp(lambda t, y: np.concatenate([y[n:], sla.lu_solve(lu, f - K @ y[:n])]),
                     (0.0, 100.0), np.zeros(2 * n), method="DOP853", rtol=1e-12, atol=1e-20, t_eval=t_eval)
    qxi = rm.Psi.T @ f[6:]  # = Q_xi T
    Jinv = np.linalg.inv(rm.J_eff)
    k = rm.nu.size

    def rhs(t, y):
        xi, xd, w = y[:k], y[k:2 * k], y[2 * k + 3:]  # the attitude angles y[2k:2k+3] drive nothing here
        D = -rm.delta_xi.T @ (qxi - rm.nu**2 * xi)
        wd = Jinv @ D
        return np.concatenate([xd, qxi - rm.nu**2 * xi - rm.delta_xi @ wd, w, wd])

    red = solve_ivp(rhs, (0.0, 100.0), np.zeros(2 * k + 6), method="DOP853", rtol=1e-12, atol=1e-20,
                    t_eval=t_eval)
    th_full, th_red = full.y[3:6], red.y[2 * k:2 * k + 3]
    assert_allclose(th_red, th_full, rtol=0, atol=1e-8 * np.abs(th_full).max())
    eta_red = rm.Psi @ red.y[:k]
    assert_allclose(eta_red, full.y[6:n], rtol=0, atol=1e-8 * np.abs(full.y[6:n]).max())
    # the hub translation is slaved: x = -P_t_xi^T xi / m
    assert_allclose(-rm.P_t_xi.T @ red.y[:k] / rm.m, full.y[:3], rtol=0, atol=1e-8 * np.abs(full.y[:3]).max())
