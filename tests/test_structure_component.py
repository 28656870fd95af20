"""StructureModal: ports, exact ZOH step, energy conservation, flexible torque D (eq. 24)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from components.errors import ParameterError, PortError
from components.structure.component import StructureModal, discrete_modal_step
from components.structure.coupling import modal_model


def test_ports_and_sizes():
    c = StructureModal()
    p = c.ports
    assert [n for n in ("n_bays", "n_modes", "elements_per_beam") if p[n].structural] == [
        "n_bays", "n_modes", "elements_per_beam"]
    assert p["T_mean"].size == 64 and p["T_y"].size == 64 and p["T_z"].size == 64
    assert p["T_mean"].unit == "K" and p["w"].size == 3 and p["w_dot"].unit == "rad/s2"
    assert p["eta"].size == 3 and p["D"].unit == "N.m"
    assert p["u_nodes"].size == 96 and p["rot_nodes"].size == 96 and p["hub_inertia"].size == 9
    assert c["T_ref"] == 330.0 and c["zeta"] == 0.0 and c["alpha_T"] == 1e-8
    c2 = StructureModal(n_bays=8, n_modes=5, elements_per_beam=2)
    assert c2.ports["T_y"].size == 32 and c2.ports["eta"].size == 5 and c2.ports["u_nodes"].size == 48
    c2.initialize(0.0)
    assert c2.get("u_nodes").shape == (48,)


def test_bad_parameters():
    with pytest.raises(ParameterError, match="n_bays"):
        StructureModal(n_bays=2)
    with pytest.raises(ParameterError, match=r"n_modes = 30: expected at most 24"):
        StructureModal(n_bays=3, n_modes=30)
    with pytest.raises(ParameterError, match=r"\.E"):
        StructureModal(E=0.0)
    with pytest.raises(ParameterError, match="hub_inertia"):
        StructureModal(hub_inertia=[1, 2, 0, 0, 1, 0, 0, 0, 1])
    with pytest.raises(ParameterError, match="structural"):
        StructureModal().set("n_modes", 4)
    c = StructureModal(r_inner=0.02)
    with pytest.raises(ParameterError, match="r_inner.*less than r_outer"):
        c.initialize(0.0)
    with pytest.raises(PortError, match="length 64"):
        StructureModal().set("T_mean", np.zeros(3))


@pytest.mark.parametrize("frac", [1 / 37, 0.93, 13.7])
def test_energy_conserved_1000_periods(frac):
    c = StructureModal(eta0=[1e-3, -2e-3, 5e-4], eta_dot0=[1e-3, 5e-4, 2e-4])
    c.initialize(0.0)
    T1 = 2 * np.pi / c.model.omega[0]
    h = frac * T1
    e0 = c.modal_energy()
    n = int(np.ceil(1000 * T1 / h))
    for k in range(n):
        c.step(k * h, h)
    assert abs(c.modal_energy() / e0 - 1) < 1e-9


def test_step_exact_for_held_inputs():
    """One big step equals many small ones and the closed form of a held force."""
    nb = 64
    rng = np.random.default_rng(3)
    ins = {"T_mean": 330 + 60 * rng.random(nb), "T_y": 8 * rng.random(nb), "T_z": rng.normal(size=nb),
           "w_dot": [1e-3, -2e-3, 4e-3]}

    def run(h, n, zeta):
        c = StructureModal(zeta=zeta, alpha_T=1e-5)
        for k, v in ins.items():
            c.set(k, v)
        c.initialize(0.0)
        for k in range(n):
            c.step(k * h, h)
        return c

    for zeta in (0.0, 0.02):
        big = run(7.3, 1, zeta)
        small = run(7.3 / 200, 200, zeta)
        assert_allclose(big.get("eta"), small.get("eta"), rtol=1e-9, atol=1e-18)
        assert_allclose(big.get("eta_dot"), small.get("eta_dot"), rtol=1e-9, atol=1e-18)
    # closed form for zeta = 0 from rest: eta = f / w^2 (1 - cos w t)
    c = big if False else run(7.3, 1, 0.0)
    mm = c.modes  # the coordinates the component integrates (recoil modes by default)
    f = mm.modal_thermal_force(ins["T_mean"], ins["T_y"], ins["T_z"], 330.0, 1e-5) - mm.delta @ ins["w_dot"]
    w = mm.omega
    assert_allclose(c.get("eta"), f / w**2 * (1 - np.cos(w * 7.3)), rtol=1e-10)
    assert_allclose(c.get("eta_dot"), f / w * np.sin(w * 7.3), rtol=1e-10)


def test_discrete_map_matches_rotation():
    w = np.array([0.5, 2.0])
    F = discrete_modal_step(w, 0.0, 0.3)
    assert_allclose(F[:, 0, 0], np.cos(0.3 * w), rtol=1e-14)
    assert_allclose(F[:, 0, 1], np.sin(0.3 * w) / w, rtol=1e-14)
    assert_allclose(F[:, 1, 0], -w * np.sin(0.3 * w), rtol=1e-14)
    assert_allclose(F[:, 0, 2], (1 - np.cos(0.3 * w)) / w**2, rtol=1e-12)


@pytest.mark.parametrize("static_correction", [False, True])
def test_flexible_torque_eq24_and_static_balance(static_correction):
    c = StructureModal(zeta=0.5, alpha_T=1e-5)
    c.set("T_y", np.full(64, 10.0))
    c.set("T_mean", np.full(64, 400.0))
    c.set("static_correction", static_correction)
    c.initialize(0.0)
    mm = c.modes
    q = c.modal_thermal_force()
    assert_allclose(c.get("D"), -mm.delta.T @ q)  # eta = 0 at start
    for k in range(50):
        c.step(k * 20.0, 20.0)
    # heavily damped: settles to the static deflection eta = q / w^2, so D -> 0
    assert_allclose(c.get("eta"), q / mm.omega**2, rtol=1e-6)
    assert np.abs(c.get("D")).max() < 1e-6 * np.abs(mm.delta.T @ q).max()
    u = (mm.Phi @ c.get("eta")).reshape(-1, 6)[:32]
    if not static_correction:  # node outputs are Phi eta at the truss nodes
        assert_allclose(c.get("u_nodes"), u[:, :3].ravel())
        assert_allclose(c.get("rot_nodes"), u[:, 3:].ravel())
    else:  # at the static state they are the static FE solution K^-1 P of the clamped truss
        import scipy.sparse.linalg as spla

        from components.structure.thermal_loads import thermal_load

        fe = c.model.fe
        P = thermal_load(fe, c["T_mean"], c["T_y"], c["T_z"], 330.0, 1e-5)
        free = fe.mesh.free_dofs()
        d = np.zeros(fe.mesh.n_dof)
        d[free] = spla.spsolve(fe.K[free][:, free].tocsc(), np.asarray(P)[free])
        d = d.reshape(-1, 6)[:32]
        scale = np.abs(d[:, :3]).max()
        assert_allclose(c.get("u_nodes"), d[:, :3].ravel(), rtol=0, atol=1e-6 * scale)
        assert_allclose(c.get("rot_nodes"), d[:, 3:].ravel(), rtol=0, atol=1e-6 * np.abs(d[:, 3:]).max())
        assert np.abs(u[:, :3] - d[:, :3]).max() > 0.5 * scale  # the three modes alone are far off
    assert_allclose(c.get("u_nodes")[0:3], 0.0)  # node 1 is clamped


def test_angular_momentum_exchange():
    """Rigid hub driven by w_dot: the modal momentum delta^T eta' is what D feeds back.

    Integrate the coupled pair of eq. (22)-(24) with no external torque: with the exact
    modal step and an explicit attitude update over small steps, J w + delta^T eta' stays
    constant to the attitude integrator's accuracy."""
    c = StructureModal(eta_dot0=[2e-3, -1e-3, 1e-3])
    c.initialize(0.0)
    mm = c.modes
    J = mm.J
    Jeff = J - mm.delta.T @ mm.delta
    w = np.zeros(3)
    h = 0.01
    L0 = J @ w + mm.delta.T @ c.get("eta_dot")
    for k in range(2000):
        wd = np.linalg.solve(Jeff, c.get("D"))  # eq. (24), w x Jw ~ 0 at these rates
        c.set("w_dot", wd)
        c.step(k * h, h)
        w = w + h * wd
    L1 = J @ w + mm.delta.T @ c.get("eta_dot")
    assert np.linalg.norm(L1 - L0) < 1e-3 * np.linalg.norm(mm.delta.T @ [2e-3, -1e-3, 1e-3])


def test_state_roundtrip_and_default_model_shared():
    c = StructureModal(eta_dot0=[1e-3, 0, 0])
    c.initialize(0.0)
    c.step(0.0, 1.0)
    s = c.get_state()
    c.step(1.0, 1.0)
    a = c.get("eta")
    c.set_state(s)
    c.step(1.0, 1.0)
    assert_allclose(c.get("eta"), a, rtol=0, atol=0)
    assert c.model is modal_model()


def test_centrifugal_switch():
    on = StructureModal()
    off = StructureModal(centrifugal=False)
    for c in (on, off):
        c.set("w", [0.0, 0.0, 0.05])
        c.initialize(0.0)
        c.step(0.0, 3.0)
    assert np.all(off.get("eta") == 0.0)
    q = on.modes.modal_centrifugal_force([0.0, 0.0, 0.05])
    w = on.modes.omega
    assert_allclose(on.get("eta"), q / w**2 * (1 - np.cos(3.0 * w)), rtol=1e-10)


def test_parameter_change_after_initialize_rebuilds_model():
    c = StructureModal(eta_dot0=[1e-3, 0, 0])
    c.initialize(0.0)
    w1 = c.model.omega.copy()
    c.set("E", 4 * 210e9)  # frequencies scale with sqrt(E)
    assert_allclose(c.model.omega, 2 * w1, rtol=1e-9)
    assert_allclose(c.get("eta_dot"), [1e-3, 0, 0])  # state kept
    c.set("zeta", 0.1)
    c.step(0.0, 1.0)
    assert c.modal_energy() < 0.5 * 1e-6
