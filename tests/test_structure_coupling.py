"""Coupling data for the attitude model: delta, mass properties, J_total (eq. 22-24)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from components.errors import ParameterError
from components.spacecraft import SpacecraftConfig
from components.structure.coupling import modal_model, rigid_body_modes


@pytest.fixture(scope="module")
def mm():
    return modal_model(n_modes=6)


def test_cached_same_object():
    assert modal_model() is modal_model()
    assert modal_model(hub_inertia=None) is modal_model()


def test_antenna_mass_and_cm_match_line_mass(mm):
    tr = mm.truss
    A = np.pi * (9.733e-3**2 - 9.53e-3**2)
    m_line = 7860.0 * A * tr.lengths.sum()
    assert_allclose(mm.antenna_mass, m_line, rtol=1e-12)
    assert_allclose(mm.antenna_mass, 13.6394, rtol=1e-4)
    mid = 0.5 * (tr.nodes[tr.beams[:, 0]] + tr.nodes[tr.beams[:, 1]])
    c = (mid * tr.lengths[:, None]).sum(0) / tr.lengths.sum()
    assert_allclose(mm.antenna_cm, c, atol=1e-12)


def test_antenna_inertia_matches_line_integral(mm):
    # exact rigid inertia of straight uniform rods about the antenna cm (+ torsional rho Ip L)
    tr = mm.truss
    A = np.pi * (9.733e-3**2 - 9.53e-3**2)
    Ip = np.pi / 2 * (9.733e-3**4 - 9.53e-3**4)
    J = np.zeros((3, 3))
    for (i, j), L, fr in zip(tr.beams, tr.lengths, tr.frames):
        a = tr.nodes[i] - mm.antenna_cm
        b = tr.nodes[j] - mm.antenna_cm
        m = 7860.0 * A * L
        # second moment of a segment: m (a a + (a b + b a)/2 + b b) / 3
        S = m * (np.outer(a, a) + 0.5 * (np.outer(a, b) + np.outer(b, a)) + np.outer(b, b)) / 3
        J += np.trace(S) * np.eye(3) - S
        J += 7860.0 * Ip * L * np.outer(fr[0], fr[0])
    assert_allclose(mm.antenna_inertia_about_cm, J, rtol=1e-10, atol=1e-9)


def test_system_cm_and_J_total(mm):
    cfg = SpacecraftConfig()
    hub = cfg.hub_position(mm.truss.radius, mm.truss.height)
    assert_allclose(mm.hub_position, hub)
    cs = (mm.antenna_mass * mm.antenna_cm + 100.0 * hub) / (100.0 + mm.antenna_mass)
    assert_allclose(mm.system_cm, cs, atol=1e-12)
    assert_allclose(mm.system_cm_body, cs - hub, atol=1e-12)
    # J_total is the rigid inertia of everything about the system cm: check via G^T M G + hub
    _, G = rigid_body_modes(mm.fe.mesh.nodes, mm.system_cm)
    Ja = G.T @ (mm.fe.M @ G)
    d = hub - mm.system_cm
    Jh = cfg.hub_inertia + 100.0 * (d @ d * np.eye(3) - np.outer(d, d))
    assert_allclose(mm.J_total, Ja + Jh, rtol=1e-12, atol=1e-9)
    assert_allclose(mm.J_total, mm.J_total.T)


def test_delta_definition_and_effective_inertia(mm):
    _, G = rigid_body_modes(mm.fe.mesh.nodes, mm.system_cm)
    assert_allclose(mm.delta, mm.Phi.T @ (mm.fe.M @ G), atol=1e-12)
    # with all modes of the clamped antenna sum delta^T delta would reach the antenna's share of J;
    # with a few modes J - delta^T delta must stay positive definite (eq. 24)
    assert np.all(np.linalg.eigvalsh(mm.J_total - mm.delta.T @ mm.delta) > 0)


def test_delta_complete_mode_set_bounded_by_flexible_inertia():
    # with every mode, delta^T delta = G^T M_ff... <= antenna inertia about the system cm
    m = modal_model(n_bays=4, n_modes=6 * 8 - 12)
    dd = m.delta.T @ m.delta
    assert np.all(np.linalg.eigvalsh(m.antenna_inertia_about_system_cm - dd) > -1e-9)


def test_modal_thermal_force_is_phi_t_p(mm):
    from components.structure.thermal_loads import thermal_load

    rng = np.random.default_rng(1)
    nb = mm.truss.n_beams
    tm, ty, tz = 330 + 50 * rng.random(nb), rng.normal(size=nb), rng.normal(size=nb)
    P = thermal_load(mm.fe, tm, ty, tz, 330.0, 1e-8)
    assert_allclose(mm.modal_thermal_force(tm, ty, tz, 330.0, 1e-8), mm.Phi.T @ P, rtol=1e-9, atol=1e-15)


def test_bad_hub_inertia():
    with pytest.raises(ParameterError, match="hub_inertia"):
        modal_model(hub_inertia=[1.0] * 8)
    with pytest.raises(ParameterError, match="hub_inertia"):
        modal_model(hub_inertia=[-1.0, 0, 0, 0, 1, 0, 0, 0, 1])
    with pytest.raises(ParameterError, match="hub_mass"):
        modal_model(hub_mass=0.0)


def test_modal_centrifugal_force(mm):
    w = np.array([0.01, -0.02, 0.03])
    r = mm.fe.mesh.nodes - mm.system_cm
    a = -np.cross(w, np.cross(w, r))
    field = np.zeros((r.shape[0], 6))
    field[:, :3] = a
    assert_allclose(mm.modal_centrifugal_force(w), mm.Phi.T @ (mm.fe.M @ field.ravel()), rtol=1e-10,
                    atol=1e-14)
    assert_allclose(mm.modal_centrifugal_force(-w), mm.modal_centrifugal_force(w))  # quadratic


@pytest.mark.parametrize("hub", [
    {"hub_mass": 150.0},
    {"hub_mass": 80.0, "boom_length": 4.0},
    {"hub_mass": 120.0, "hub_inertia": [30.0, 1.0, 0.0, 1.0, 25.0, 0.5, 0.0, 0.5, 18.0], "boom_length": 1.0},
])
def test_structure_and_attitude_describe_one_spacecraft(hub):
    """The structure component's coupling data and the attitude's agree for non-default hubs.

    Before the defaults had one source, ``modal_model`` scaled the default hub
    inertia with ``hub_mass`` and ``attitude.coupling_data`` did not (10 kg m^2
    apart at 150 kg). Both components are built as a system would build them.
    """
    from components.attitude import Attitude
    from components.structure.component import StructureModal

    st = StructureModal(instance_name="structure")
    at = Attitude(instance_name="attitude")
    for c in (st, at):
        for k, v in hub.items():
            c.set(k, v)
        c.initialize(0.0)
    mm = st.model
    cd = at.coupling()
    np.testing.assert_allclose(cd.J, mm.J_total, rtol=1e-14, atol=0.0)
    np.testing.assert_allclose(cd.J, st.modes.J, rtol=1e-14, atol=0.0)
    np.testing.assert_allclose(cd.delta, st.modes.delta, rtol=1e-14, atol=0.0)
    np.testing.assert_allclose(cd.omega, st.modes.omega, rtol=1e-14, atol=0.0)
    # and the hub itself is the one asked for, not a default
    from components.spacecraft import HUB

    want = np.asarray(hub.get("hub_inertia", HUB.hub_inertia.ravel()), dtype=float).reshape(3, 3)
    np.testing.assert_array_equal(mm.hub_inertia, want)
    assert mm.hub_mass == hub["hub_mass"]


def test_modal_model_default_hub_inertia_does_not_scale_with_mass():
    from components.spacecraft import HUB

    a = modal_model(hub_mass=150.0)
    b = modal_model(hub_mass=150.0, hub_inertia=HUB.hub_inertia.ravel())
    assert a is b
    from components.attitude import coupling_data

    # the two library entry points, with their defaults, give one spacecraft (they differed by ~10 kg m^2)
    np.testing.assert_allclose(coupling_data(hub_mass=150.0).J, a.J_total, rtol=1e-14, atol=0.0)
