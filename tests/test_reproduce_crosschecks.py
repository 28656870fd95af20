"""`cosim reproduce`'s static correction, external_torque reading and convergence study, checked
by independent means.

* vibration: the static correction makes the 3-mode structure component's steady deformation
  and attitude offset those of the full FE; the modal-only ones are far off. The steady state is
  reached here by stepping the StructureModal component itself (damped), not by the section's
  closed form, and the reference is the free-spacecraft FE (hooptruss.spacecraft_fe), a
  different assembly from the section's clamped-antenna solve.
* uncontrolled: the external_torque model's attitude is the double integral of
  J_eff^-1 D (D acts as an external torque); its momentum balance; the physical model
  conserves angular and linear momentum to round-off over 600 s.
* modal: the convergence study's trends, and its full-FE frequencies against a plain dense
  eigensolution of the free-free pencil.

Timings on an idle machine: the whole file ~15 s (the 600 s physical run ~4 s, the 100 s
external_torque run ~1 s, the sections ~1-2 s each).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
from numpy.testing import assert_allclose
from scipy.integrate import cumulative_trapezoid

from hooptruss.reproduce import attitude as rep_att
from hooptruss.reproduce import modal as rep_modal
from hooptruss.reproduce import vibration as rep_vib


@pytest.fixture(scope="module")
def vib():
    return rep_vib.run("vibration")


@pytest.fixture(scope="module")
def conv():
    return rep_modal.convergence()


# --------------------------------------------------------------------------- vibration
def _steady_temperatures():
    return rep_vib._temperatures(20000.0, 20.0)[-1]


def test_static_correction_matches_full_fe_and_modal_only_does_not(vib):
    from hooptruss.spacecraft_fe import static_thermal_response

    d = vib["static_correction"]["max_node_disp_m"]
    st = static_thermal_response(*_steady_temperatures(), T_ref=rep_vib.T0, alpha_T=1e-8)
    u_fe = st.u_rel[:6 * 32].reshape(32, 6)[:, :3]         # free-spacecraft FE, relative to the hub
    peak_fe = np.linalg.norm(u_fe, axis=1).max()
    assert_allclose(d["static_fe"], peak_fe, rtol=1e-6)     # two FE assemblies agree
    assert abs(d["corrected"] / peak_fe - 1) < 0.01
    assert d["modal_only"] < 0.5 * peak_fe                  # 3 modes carry a third of it
    assert vib["static_correction"]["max_node_disp_error_m"]["corrected"] < 0.01 * peak_fe


def test_structure_component_settles_to_the_corrected_deformation(vib):
    """Step the component (damped, constant steady temperatures) to its steady state."""
    from components.structure.component import StructureModal
    from hooptruss.spacecraft_fe import static_thermal_response

    tm, ty, tz = _steady_temperatures()
    s = StructureModal("structure", zeta=0.2)
    s.initialize(0.0)
    s["T_mean"], s["T_y"], s["T_z"] = tm, ty, tz
    for k in range(400):                                    # 400 s >> 1 / (zeta omega_1) ~ 3 s
        s.step(float(k), 1.0)
    u = np.asarray(s["u_nodes"]).reshape(-1, 3)
    st = static_thermal_response(tm, ty, tz, T_ref=rep_vib.T0, alpha_T=1e-8)
    u_fe = st.u_rel[:6 * 32].reshape(32, 6)[:, :3]
    assert np.abs(u - u_fe).max() < 0.01 * np.abs(u_fe).max()
    assert_allclose(np.linalg.norm(u, axis=1).max(), vib["static_correction"]["max_node_disp_m"]["corrected"],
                    rtol=1e-6)
    # its attitude output: modal part -J^-1 delta^T eta plus theta_res, against the exact offset
    mm = s.modes
    th = -mm.J_inv @ (mm.delta.T @ np.asarray(s["eta"])) + np.asarray(s["theta_res"])
    assert np.abs(th - st.hub_rotation).max() < 0.02 * np.abs(st.hub_rotation).max()


def test_quasi_static_attitude_corrected_within_2_percent_modal_only_far_off(vib):
    qa = {k: np.array(v) for k, v in vib["quasi_static_attitude_deg"].items()}
    big = np.abs(qa["exact"]).max()
    assert np.abs(qa["corrected"] - qa["exact"]).max() < 0.02 * big
    assert np.abs(qa["modal_only"] - qa["exact"]).max() > 0.5 * big   # misses the roll
    # the exact offset conserves momentum: published value (READING.md section 6)
    assert_allclose(qa["exact"], [6.343e-5, 8.224e-6, 1.834e-6], rtol=1e-3)


# --------------------------------------------------------------------------- uncontrolled
@pytest.fixture(scope="module")
def paw100():
    from hooptruss.reference import MonolithicReference

    pa = {"torque_model": "external_torque"}
    ref = MonolithicReference(attitude=pa, structure=pa, controller=None)
    return ref, ref.run(100.0, t_segment=0.25)


def test_external_torque_attitude_is_the_double_integral_of_the_torque(paw100):
    ref, r = paw100
    J, de = r.extra["J"], r.extra["delta"]
    acc = np.linalg.solve(J - de.T @ de, r.D.T).T            # J_eff w' = D (linear, w x J w dropped)
    w = cumulative_trapezoid(acc, r.t, axis=0, initial=0.0)
    th = cumulative_trapezoid(w, r.t, axis=0, initial=0.0)
    pitch = r.euler[:, 1]
    assert np.abs(pitch - th[:, 1]).max() < 1e-3 * np.abs(pitch).max()
    # diverges: pitch(100 s) / pitch(50 s) ~ 4 or more (t^2 and a rising D)
    i50 = np.argmin(np.abs(r.t - 50.0))
    assert pitch[-1] / pitch[i50] > 3.9


def test_external_torque_momentum_balance(paw100):
    ref, r = paw100
    b = rep_att.momentum_balance(ref, r)
    # exact identity dH/dt = R (D - D_phys + w x delta^T eta'), up to the quadrature at 0.25 s
    assert b["H_vs_integral_R_dropped_torque_rel"] < 1e-4
    # the paper's attitude equation: d/dt (R J_eff w) = R D up to w x delta^T delta w, small at 100 s
    assert b["J_eff_w_vs_integral_RD_rel"] < 1e-2
    # the total momentum is not conserved at all
    assert r.momentum_drift()[1] > 0.5


def test_physical_model_conserves_momentum_over_600_s():
    from hooptruss.reference import run_reference

    r = run_reference(600.0, None, t_segment=0.5)
    assert r.momentum_drift()[1] < 1e-12
    assert r.linear_momentum_drift()[1] < 1e-12
    assert np.abs(r.p).max() > 0 or np.abs(r.x_hub).max() > 0   # the recoil is actually exercised
    assert np.degrees(np.abs(r.euler)).max() < 1e-3             # bounded, far below Figure 14


@pytest.mark.slow
def test_uncontrolled_section_external_torque_diverges():
    res = rep_att.run("uncontrolled")
    p = res["external_torque"]
    assert p["peak_pitch_deg_600s"] > 30 * p["peak_pitch_deg_100s"] > 1.0
    assert res["angular_momentum_drift_rel"] < 1e-12 and res["linear_momentum_drift_rel"] < 1e-12
    assert p["H_vs_integral_R_dropped_torque_rel"] < 1e-4
    text = "\n".join(rep_att.report("uncontrolled", res))
    assert "external_torque" in text and "t^2" in text


# --------------------------------------------------------------------------- modal convergence
def test_convergence_with_recoil_monotone_and_below_half_percent(conv):
    rows = conv["rows"]
    assert [r["n_modes"] for r in rows] == list(rep_modal.CONVERGENCE_MODES)
    for j in range(6):
        e = [r["freq_rel_error_recoil"][j] for r in rows if len(r["freq_rel_error_recoil"]) > j]
        assert all(x > -1e-9 for x in e)                      # from above (Ritz)
        assert all(b <= a * (1 + 1e-6) + 1e-12 for a, b in zip(e, e[1:])), (j, e)
    for r in rows:
        if r["n_modes"] >= 30:
            assert max(map(abs, r["freq_rel_error_recoil"])) < 5e-3


def test_convergence_without_recoil_never_converges(conv):
    for r in conv["rows"]:
        assert max(map(abs, r["freq_rel_error_pinned"])) > 0.10


def test_convergence_static_correction_and_attitude(conv):
    exact = np.array(conv["attitude_deg_exact"])
    for r in conv["rows"]:
        assert r["disp_rel_error_corrected"] < 1e-6 < 0.3 < r["disp_rel_error_modal_only"]
        assert np.abs(np.array(r["attitude_deg_corrected"]) - exact).max() < 0.02 * np.abs(exact).max()
    assert np.abs(np.array(conv["rows"][0]["attitude_deg_modal_only"]) - exact).max() > 0.5 * np.abs(exact).max()


def test_convergence_full_frequencies_against_dense_pencil(conv):
    from hooptruss.spacecraft_fe import spacecraft_model

    sc = spacecraft_model()
    w2 = sla.eigh(sc.K, sc.M, eigvals_only=True)
    f = np.sqrt(w2[6:12]) / (2 * np.pi)                       # six rigid-body modes first
    assert_allclose(conv["full_frequencies_hz"], f, rtol=1e-7)


def test_reports_render_the_static_correction_and_convergence_tables(vib, conv):
    text = "\n".join(rep_vib.report("vibration", vib))
    assert "Static correction" in text and "attitude offset (deg)" in text
    lines = rep_modal._convergence_report(conv)
    assert sum(ln.startswith("| ") and ln[2].isdigit() for ln in lines) == len(rep_modal.CONVERGENCE_MODES)
