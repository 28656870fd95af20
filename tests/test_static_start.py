"""The static initial state of the structure (``eta_init = 'static'``) and the quasi-static FE figure.

* The static state is an equilibrium of the modal equations (eq. 23): a step with the inputs
  held leaves it at rest, and eq. (24) gives ``D = -delta^T delta w_dot`` there (verification).
* The structure's static nodal displacements (modes + static correction) equal the full
  finite-element static solution of :mod:`hooptruss.quasi_static` (hub + rigid boom + truss,
  no modes: validation by an independent model).
* The orbit scenario started static has no start-up kick: the modal rates stay small against
  the zero start over a short window.
* Bad values get one-line errors.
"""

from __future__ import annotations

import numpy as np
import pytest

from components.attitude import Attitude, coupling_data
from components.controller import PDController
from components.errors import ParameterError
from components.structure.component import StructureModal


def _temperatures(seed: int = 1, n_beams: int = 64) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return (330.0 + 120.0 * rng.random(n_beams), 8.0 * rng.standard_normal(n_beams),
            8.0 * rng.standard_normal(n_beams))


def _static_structure(w=(0.0, 0.0, 0.0), w_dot=(0.0, 0.0, 0.0), **params) -> StructureModal:
    s = StructureModal(eta_init="static", zeta=0.005, **params)
    for name, v in zip(("T_mean", "T_y", "T_z"), _temperatures()):
        s.set(name, v)
    s.set("w", np.asarray(w, float))
    s.set("w_dot", np.asarray(w_dot, float))
    s.initialize(0.0)
    return s


@pytest.mark.parametrize("recoil", [True, False])
def test_the_static_state_is_an_equilibrium(recoil):
    s = _static_structure(w=(1e-3, -2e-3, 5e-4), w_dot=(1e-6, 2e-6, -3e-6), recoil=recoil)
    eta = s.state["eta"].copy()
    assert np.all(s.state["eta_dot"] == 0.0) and np.abs(eta).max() > 1e-6
    delta = np.asarray(s.modes.delta)
    np.testing.assert_allclose(s["D"], -delta.T @ delta @ s["w_dot"], rtol=1e-9, atol=1e-18)
    for k in range(20):
        s.step(0.1 * k, 0.1)
    # exact ZOH step of eq. (23) at rest: nothing moves but for round-off
    assert np.abs(s.state["eta"] - eta).max() < 1e-12 * np.abs(eta).max()
    assert np.abs(s.state["eta_dot"]).max() < 1e-12 * np.abs(eta).max()


def test_at_rest_without_acceleration_the_flexible_torque_is_zero():
    s = _static_structure()
    assert np.abs(s["D"]).max() < 1e-12 * np.abs(s.modal_thermal_force()).max() * np.abs(s.modes.delta).max()
    g = StructureModal(zeta=0.005)
    for name, v in zip(("T_mean", "T_y", "T_z"), _temperatures()):
        g.set(name, v)
    g.initialize(0.0)
    assert np.abs(g["D"]).max() > 1e-6  # the zero start: the thermal modal force acts on the hub


def test_the_structures_static_displacements_are_the_full_fe_static_solution():
    """Validation: modes + static correction (the structure) against the full FE model (no modes)."""
    from hooptruss.quasi_static import quasi_static_node_displacements

    s = _static_structure(alpha_T=1.2e-5, centrifugal=False)
    tm, ty, tz = _temperatures()
    u_fe = quasi_static_node_displacements(tm, ty, tz, T_ref=s["T_ref"], alpha_T=1.2e-5)[0]
    u = s["u_nodes"].reshape(-1, 3)
    scale = np.linalg.norm(u_fe, axis=1).max()
    assert scale > 1e-4
    np.testing.assert_allclose(u, u_fe, rtol=0, atol=1e-8 * scale)
    # several rows at once are the rows one by one
    both = quasi_static_node_displacements(np.vstack([tm, tm + 5.0]), np.vstack([ty, ty]), np.vstack([tz, tz]))
    np.testing.assert_allclose(both[0], quasi_static_node_displacements(tm, ty, tz)[0], rtol=1e-12, atol=0)


def test_the_attitude_starts_with_the_rigid_acceleration():
    a = Attitude(eta_init="static")
    T = np.array([2e-4, -1e-4, 3e-4])
    a.set("T_ext", T)
    a.set("D", np.array([1.0, 1.0, 1.0]))   # not used at rest: the loop w_dot -> D is not iterated
    a.initialize(0.0)
    J = coupling_data().J
    np.testing.assert_allclose(a["w_dot"], np.linalg.solve(J, T), rtol=1e-12)


def test_the_controller_starts_from_its_integral():
    c = PDController(Ki=[0.5, 0.25, 1.0], integral0=[2e-3, -4e-3, 1e-3], torque_limit=0.03)
    c.initialize(0.0)
    np.testing.assert_allclose(c["Tc"], [1e-3, -1e-3, 1e-3], rtol=1e-15)


@pytest.mark.parametrize("value", ["hot", "Static", "", "paper_as_written"])
def test_bad_choices_are_one_line_errors(value):
    with pytest.raises(ParameterError) as e:
        StructureModal(eta_init=value)
    assert "eta_init" in str(e.value) and "'given', 'static'" in str(e.value) and "\n" not in str(e.value)


def test_the_old_torque_model_name_is_gone():
    for cls in (StructureModal, Attitude):
        with pytest.raises(ParameterError) as e:
            cls(torque_model="paper_as_written")
        assert "'physical', 'external_torque'" in str(e.value) and "\n" not in str(e.value)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), "x"])
def test_hostile_initial_integral(bad):
    with pytest.raises(ParameterError) as e:
        PDController(integral0=[bad, 0.0, 0.0])
    assert "integral0" in str(e.value) and "\n" not in str(e.value)


def _modal_rates(params, stop=15.0) -> np.ndarray:
    from hooptruss.orbit_scenario import run_scenario

    r, _ = run_scenario(params=params, stop_time=stop, record_every=1)
    return np.column_stack([r.column(f"structure.eta_dot[{i}]") for i in (1, 2, 3)])


@pytest.fixture(scope="module")
def scenario():
    from hooptruss.orbit_scenario import scenario_parameters

    return scenario_parameters()


def test_the_static_start_has_no_startup_kick(scenario):
    zero = {k: dict(v) for k, v in scenario.items()}
    zero["structure"]["eta_init"] = zero["attitude"]["eta_init"] = "given"
    zero["controller"].pop("integral0")
    zero["attitude"]["q0"] = zero["orbit"]["q"]
    kick = np.abs(_modal_rates(zero)).max()
    static = np.abs(_modal_rates(scenario)).max()
    assert kick > 1e-5          # the zero start rings the modes
    assert static < 1e-2 * kick


@pytest.mark.slow
def test_the_static_start_is_the_same_in_both_masters():
    from hooptruss.orbit_scenario import scenario_system

    s = scenario_system(stop_time=3.0, record_every=1)
    out = {}
    for master in ("inprocess", "fmu"):
        with s.build(master) as ex:
            r = ex.run()
        out[master] = np.column_stack([r.column(n) for n in r.columns])
    assert np.array_equal(out["inprocess"], out["fmu"])
