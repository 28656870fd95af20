"""The eclipse scenario (examples/orbit): system file, FMU = in-process, controller margins, the section.

* ``examples/orbit/eclipse.toml`` is the system :func:`hooptruss.orbit_scenario.scenario_system` builds;
* the Orbit and Wheels FMUs (and the whole scenario as FMUs) give the in-process results bit for bit;
* the orbit controller's margins on a plant with 10 flexible modes: stable with half a sample and with
  1.5 samples of delay at the scenario's 0.1 s sample, crossover below the first flexible mode;
* the reproduce section (one orbit, ~90 s) reports the eclipse, temperature, displacement, pointing and
  wheel keys. Both slow (margins: ~60 s).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cosim.system.system import System
from hooptruss.orbit_scenario import (MACRO_STEP, orbit_controller_gains, orbit_margins, scenario_parameters,
                                      scenario_system)
from hooptruss.reference_orbit import u0_before_eclipse

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def params():
    return scenario_parameters()


def test_the_system_file_is_the_scenario(params):
    a = System.from_toml(ROOT / "examples" / "orbit" / "eclipse.toml")
    b = scenario_system(params)
    assert (a.start_time, a.stop_time, a.macro_step, a.algorithm, a.order, a.record_every, a.initialization) == \
        (b.start_time, b.stop_time, b.macro_step, b.algorithm, b.order, b.record_every, b.initialization)
    assert a.initialization == {"cycles": "sweep"}
    assert [(c.source, c.target) for c in a.connections] == [(c.source, c.target) for c in b.connections]
    assert list(a.components) == list(b.components)
    for name, spec in b.components.items():
        other = a.components[name]
        assert (other.model, other.step_multiple) == (spec.model, spec.step_multiple)
        assert set(other.parameters) == set(spec.parameters), name
        for k, v in spec.parameters.items():
            if isinstance(v, str):
                assert other.parameters[k] == v
            else:  # the periodic state is recomputed here: the same deterministic relaxation
                assert np.allclose(other.parameters[k], v, rtol=1e-12, atol=1e-12), (name, k)


def test_fmus_give_the_in_process_results_bit_for_bit_across_the_penumbra():
    """The whole scenario as FMUs, through the penumbra entry: the thermal FMU declares
    canInterpolateInputs and takes the linear extrapolation's slopes (fmi2SetRealInputDerivatives),
    so it equals the in-process run bit for bit; with the derivatives withheld the temperatures
    differ (the slopes do reach the thermal)."""
    params = scenario_parameters(u0_deg=u0_before_eclipse(2.0))
    runs = {}
    # held (the held means of the extrapolation): over the penumbra only, the mean of the last
    # ramp overshoots below 0 at the umbra entry (t = 10 s here), a lit fraction the thermal refuses
    for master, derivatives, stop in (("fmu", True, 12.0), ("inprocess", True, 12.0), ("inprocess", False, 9.0)):
        s = scenario_system(params, stop_time=stop, record_every=1)
        assert s.algorithm_options.get("extrapolation") == "linear"
        s.algorithm_options = {**s.algorithm_options, "input_derivatives": derivatives}
        with s.build(master) as ex:
            runs[master, derivatives] = ex.run()
    a, b, held = runs["fmu", True], runs["inprocess", True], runs["inprocess", False]
    assert a.columns == b.columns and any(c.startswith("orbit.") for c in a.columns) \
        and any(c.startswith("thermal.") for c in a.columns)
    shadow = a.values[:, a.columns.index("orbit.shadow")]
    assert shadow[0] == 1.0 and shadow[-1] < 1.0  # the window enters the penumbra
    assert np.array_equal(a.time, b.time) and np.array_equal(a.values, b.values)
    temps = [k for k, c in enumerate(a.columns) if c.startswith("thermal.T_mean")]
    assert temps and held.columns == a.columns
    n = len(held.values)
    assert np.array_equal(a.time[:n], held.time)  # the same instants
    assert not np.array_equal(a.values[:n, temps], held.values[:, temps])


@pytest.mark.slow
def test_orbit_controller_is_stable_below_the_first_flexible_mode_at_the_scenario_sample():
    m = orbit_margins(n_modes=10)
    w1 = m["first_mode_rad_s"]
    for key in ("half_sample", "one_and_half_samples"):
        for axis in m[key]:
            assert axis["closed_loop_stable"], (key, axis)
    for axis in m["half_sample"]:
        assert axis["phase_margin_deg"] > 40.0 and axis["stability_margin"] > 0.5
    # the rigid-body loop's crossover (the design bandwidth's) sits at a fifth of the first mode:
    # the LQR rate gain over the inertia, Kd / J
    g = orbit_controller_gains()
    from components.attitude import coupling_data

    J = np.diag(coupling_data().J)
    assert np.all(g.Kd / J < w1 / 4.0)
    assert np.all(g.Ki > 0)  # integral action against the gravity-gradient bias
    assert MACRO_STEP * np.max(g.Kd / J) < 0.05  # 0.1 s is far below the loop's time scale


@pytest.mark.slow
def test_reproduce_orbit_section_reports_its_keys():
    from hooptruss.reproduce.orbit import report, run
    from hooptruss.orbit_scenario import eclipse_closed_form

    r = run("orbit")
    for k in ("eclipse_duration_s", "penumbra_duration_s", "eclipse_duration_closed_form_s",
              "penumbra_duration_closed_form_s", "T_mean_min_K", "T_mean_max_K", "tubes_at_eclipse_exit",
              "max_node_disp_m", "max_attitude_error_deg", "max_attitude_error_time_from_eclipse_exit_s",
              "max_wheel_momentum_Nms", "srp_torque_max_Nm", "wall_s", "T_beam_min_K", "T_beam_max_K",
              "T_exit_convergence", "coating_cases"):
        assert k in r
    # per-beam extremes bound the class means; the surface extremes bound the beam means
    lo, hi = r["T_beam_min_K"], r["T_beam_max_K"]
    assert lo["surface"]["K"] <= lo["mean"]["K"] <= min(r["T_mean_min_K"].values())
    assert hi["surface"]["K"] >= hi["mean"]["K"] >= max(r["T_mean_max_K"].values())
    # the eclipse exit converges to 0.05 K with the thermal step (input ramps), the default step too
    cv = r["T_exit_convergence"]
    assert cv["finest_two_max_beam_diff_K"] < 0.05 and cv["default_max_beam_diff_from_finest_K"] < 0.05
    assert set(r["coating_cases"]) >= {"table4", "white_silicate"}
    for case in r["coating_cases"].values():
        assert set(case) >= {"T_mean_min_K", "T_mean_max_K", "tubes_at_eclipse_exit", "T_beam_min_K", "T_beam_max_K"}
    # the scenario's own run and the thermal-only table4 case agree (same thermal, same orbit)
    assert abs(r["coating_cases"]["table4"]["T_beam_max_K"]["mean"]["K"] - hi["mean"]["K"]) < 0.05
    umbra, pen = eclipse_closed_form(685e3, 0.0)
    assert abs(r["eclipse_duration_s"] - umbra) < 1.0 and abs(r["penumbra_duration_s"] - pen) < 1.0
    for c in r["T_mean_min_K"]:
        assert r["T_mean_min_K"][c] < r["tubes_at_eclipse_exit"][c]["T_mean_K"] + 1.0 < r["T_mean_max_K"][c]
    assert 0.0 < r["max_wheel_momentum_Nms"] < 12.0 and not r["wheel_momentum_saturated"]
    # sun-pointing: the torque of the sun at its held body direction, to the pointing error
    from components.attitude import DEFAULT_SUN_INERTIAL
    from components.orbit import SRP_OPTICS
    from components.srp import spacecraft_geometry, srp_force_torque

    _, T = srp_force_torque(np.asarray(DEFAULT_SUN_INERTIAL, float), spacecraft_geometry(), SRP_OPTICS, SRP_OPTICS)
    assert r["srp_torque_max_Nm"] == pytest.approx(float(np.linalg.norm(T)), rel=1e-3)
    c = r["convergence_to_reference"]   # against the monolithic reference (tests/test_reference_orbit.py)
    assert len(c["errors"]) == len(c["steps_s"]) == 3
    assert all((1.7 <= v <= 2.3) if k == "T_mean" else (0.8 <= v <= 1.3)
               for o in c["orders"] for k, v in o.items()), c["orders"]
    assert "wall" not in "\n".join(report("orbit", r)).lower()


@pytest.mark.slow
def test_the_scenario_converges_at_first_order_as_the_macro_step_shrinks(params):
    """Self-convergence at the scenario's own rates (convergence to the monolithic reference, every
    component at the macro step: tests/test_reference_orbit.py).

    200 s from the scenario's start (the start-up transient, the largest attitude motion of the
    orbit); the attitude error and the wheel momentum at the base steps 0.2, 0.1, 0.05 s against
    0.025 s. Orbit (1 s) and thermal (10 s) keep their rates. The errors fall with the step at the
    first order of the sequential (Gauss-Seidel) coupling.
    """
    def run(h):
        with scenario_system(params, macro_step=h, stop_time=200.0, record_every=max(1, round(10.0 / h))).build(
                "inprocess") as ex:
            r = ex.run()
        e = np.column_stack([r.column(f"attitude.euler[{i}]") for i in (1, 2, 3)])
        w = np.column_stack([r.column(f"wheels.h[{i}]") for i in (1, 2, 3)])
        return r.time, e, w

    t_ref, e_ref, w_ref = run(0.025)
    errs = []
    for h in (0.2, 0.1, 0.05):
        t, e, w = run(h)
        assert np.allclose(t, t_ref)
        errs.append(max(np.max(np.abs(e - e_ref)) / np.max(np.abs(e_ref - e_ref[0])),
                        np.max(np.abs(w - w_ref)) / np.max(np.abs(w_ref))))
    # first order: err(h) ~ C (h - 0.025), so the ratios are (0.2 - 0.025)/(0.1 - 0.025) = 2.33 and 3
    # (measured 2.34 and 3.00)
    ratios = [errs[0] / errs[1], errs[1] / errs[2]]
    assert ratios[0] == pytest.approx(7.0 / 3.0, rel=0.1) and ratios[1] == pytest.approx(3.0, rel=0.1), errs
    assert errs[1] < 0.05  # the scenario's 0.1 s step: 3.3 % of the transient's attitude motion
