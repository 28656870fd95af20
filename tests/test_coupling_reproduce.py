"""The slew scenario and the ``coupling`` reproduce section (docs/orbit.md, "The slew scenario"; docs/reproduction.md).

* the slew axis is the one whose inertia the flexible modes carry most of (from the model);
* the cycloidal profile (property-based), the slew command component and the PID's rate command and
  feedforward (zero inputs: the regulator's arithmetic exactly);
* the slew controller's design rule and its sampled closed loop on the 10-mode plant;
* the slew stays below wheel saturation in the monolithic reference; the co-simulation converges to
  the reference (sampled controller) at first order; FMUs give the in-process values bit for bit;
* the saturating variant reaches both wheel limits and conserves the total angular momentum (its
  drift is the coupling's, first order in the step);
* the system files are the generated ones; the harness on a short window with two labels and two
  steps, one-line refusal of an unknown label, an unregistered algorithm reported as unavailable;
* slow: the reference over the whole slew, the full section.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from components.controller import PDController, pid_sample
from components.guidance import SlewCommand, cycloidal, slew_duration_for
from cosim.errors import ConfigurationError
from hooptruss.reproduce import coupling
from hooptruss.slew_scenario import (CONTROL_SAMPLE_S, EXAMPLES, SLEW_ANGLE_DEG, TORQUE_BUDGET, WHEEL_TORQUE,
                                     modal_inertia, rate_loop_gain, sampled_loop_radius, slew_axis, slew_gains,
                                     slew_parameters, slew_system, system_files)


def _cols(r, base):
    return coupling._cols(r, base)


# --------------------------------------------------------------------------- the axis and the profile
def test_slew_axis_is_where_the_modes_carry_the_most_inertia():
    m = modal_inertia()
    J, Je, modal = (np.array(m[k]) for k in ("J", "J_eff", "modal"))
    assert np.allclose(J - Je, modal, rtol=1e-12, atol=1e-9)       # J - delta^T delta, per axis
    assert (J[1], Je[1]) == pytest.approx((902.6, 100.9), abs=0.05)  # pitch: the figures usually quoted
    assert (J[2], Je[2]) == pytest.approx((1066.0, 56.4), abs=0.05)  # yaw: more, and a larger ratio
    assert slew_axis() == 2 == int(np.argmax(np.array(m["ratio"])))
    assert modal[0] < 1e-2                                           # no mode in roll


@settings(max_examples=60, deadline=None)
@given(st.floats(0.0, 1.0), st.floats(1.0, 1e3))
def test_cycloidal_profile_is_monotone_symmetric_and_its_derivatives_agree(tau, T):
    s, sd, sdd = cycloidal(tau * T, 0.0, T)
    assert 0.0 <= s <= 1.0 and sd >= 0.0
    s2, _, sdd2 = cycloidal((1.0 - tau) * T, 0.0, T)
    assert s + s2 == pytest.approx(1.0, abs=1e-12)                   # point symmetry about the middle
    assert sdd == pytest.approx(-sdd2, abs=1e-12 / T ** 2)
    assert sd <= 2.0 / T * (1 + 1e-12) and abs(sdd) <= 2 * math.pi / T ** 2 * (1 + 1e-12)
    if 1e-3 < tau < 1 - 1e-3:
        d = 1e-6 * T
        assert sd == pytest.approx((cycloidal(tau * T + d, 0, T)[0] - cycloidal(tau * T - d, 0, T)[0]) / (2 * d),
                                   rel=1e-5, abs=1e-9 / T)


def test_cycloidal_profile_ends_at_rest_and_the_duration_meets_the_torque_budget():
    assert cycloidal(-1.0, 0.0, 10.0) == (0.0, 0.0, 0.0) and cycloidal(11.0, 0.0, 10.0) == (1.0, 0.0, 0.0)
    T = slew_duration_for(0.5, 1000.0, 0.01)
    assert 1000.0 * 0.5 * cycloidal(T / 4, 0.0, T)[2] == pytest.approx(0.01, rel=1e-12)   # peak at tau = 1/4


def test_slew_command_outputs_the_profile_at_the_end_of_each_step():
    c = SlewCommand(euler_start=[0.1, 0.0, 0.0], euler_end=[0.1, 0.0, 0.6], t_start=5.0, duration=50.0,
                    inertia=[1.0, 2.0, 1000.0])
    c.initialize(0.0)
    assert np.array_equal(c["euler_cmd"], [0.1, 0.0, 0.0]) and not np.any(c["torque_ff"])
    c.step(0.0, 17.5)
    s, sd, sdd = cycloidal(17.5, 5.0, 50.0)
    assert np.allclose(c["euler_cmd"], [0.1, 0.0, 0.6 * s], rtol=0, atol=1e-15)
    assert np.allclose(c["rate_cmd"], [0.0, 0.0, 0.6 * sd]) and np.allclose(c["torque_ff"], [0, 0, 600.0 * sdd])
    c.step(17.5, 100.0)
    assert np.array_equal(c["euler_cmd"], [0.1, 0.0, 0.6]) and c["progress"] == 1.0


def test_pid_without_rate_command_or_feedforward_is_the_regulator_bit_for_bit():
    rng = np.random.default_rng(3)
    g = PDController(Ki=[0.01, 0.02, 0.03]).gains()
    for _ in range(50):
        e, w, cmd, integ = (rng.standard_normal(3) * 0.02 for _ in range(4))
        a, ia = pid_sample(e, w, cmd, integ, 0.1, g)
        b, ib = pid_sample(e, w, cmd, integ, 0.1, g, np.zeros(3), np.zeros(3))
        err = cmd - e
        trial = integ + 0.1 * err
        T = g.Kp * err + g.Ki * trial - g.Kd * w          # the law as written before the new inputs
        windup = (np.abs(T) > g.torque_limit) & (np.sign(T) == np.sign(err))
        kept = np.where(windup, integ, trial)
        assert np.array_equal(a["Tc_unsat"], g.Kp * err + g.Ki * kept - g.Kd * w)
        assert np.array_equal(a["Tc"], b["Tc"]) and np.array_equal(ia, ib)
    # with them: Kd acts on the rate error and the feedforward adds to the law
    a, _ = pid_sample(np.zeros(3), np.full(3, 1e-3), np.zeros(3), np.zeros(3), 0.1, g, np.full(3, 1e-3),
                      np.array([1e-3, 0.0, -1e-3]))
    assert np.allclose(a["Tc"], [1e-3, 0.0, -1e-3], rtol=0, atol=1e-18)


# --------------------------------------------------------------------------- the controller's design
def test_slew_controller_design_rule_and_its_sampled_loop():
    g = slew_gains()
    assert np.all(rate_loop_gain(g) < 1.0)                      # Kd Ts / (J - delta^T delta) < 1 on every axis
    first_mode = 0.6158
    assert np.all(g.Kd / np.array(modal_inertia()["J"]) < first_mode / 20)    # rigid crossover far below
    radii = [sampled_loop_radius(g, delay=d) for d in (0.0, 0.1, 1.0, CONTROL_SAMPLE_S)]
    assert max(radii) < 0.99                                    # stable for any delay up to a sample (10 modes)
    from hooptruss.orbit_scenario import orbit_controller_gains

    fast = orbit_controller_gains()                             # the orbit's 0.05 rad/s gains: the rule fails
    assert rate_loop_gain(fast)[2] > 2.0 and sampled_loop_radius(fast) > 1.0


def test_slew_set_up_stays_below_wheel_saturation_at_the_peak_torque():
    p = slew_parameters()
    axis, J = slew_axis(), modal_inertia()["J"][slew_axis()]
    T, angle = p["command"]["duration"], math.radians(SLEW_ANGLE_DEG)
    assert p["command"]["euler_end"][axis] == pytest.approx(angle)
    assert J * angle * 2 * math.pi / T ** 2 <= TORQUE_BUDGET * WHEEL_TORQUE      # feedforward peak
    assert J * angle * 2 / T < 0.25 * 12.0                                        # peak momentum vs capacity
    from hooptruss.reference_orbit import OrbitReference

    # the reference (smooth range checked inside: it raises at a wheel limit) up to past the peak torque
    ref = OrbitReference(p, sampled=True).run(130.0, record_interval=CONTROL_SAMPLE_S)
    assert ref.extra["min_torque_scale"] == 1.0
    assert ref.extra["max_command_Nm"] < 0.6 * WHEEL_TORQUE
    assert np.abs(ref.Tc[:, axis]).max() == pytest.approx(J * angle * 2 * math.pi / T ** 2, rel=0.05)


def test_reference_without_thermal_needs_alpha_t_zero():
    from components.errors import ParameterError
    from hooptruss.reference_orbit import OrbitReference

    p = slew_parameters()
    p["structure"] = {"alpha_T": 1e-8}
    with pytest.raises(ParameterError, match=r"^OrbitReference: without a thermal component structure\.alpha_T "
                                             r"must be 0 \(got 1e-08[^\n]*\)$"):
        OrbitReference(p)


def test_cosim_converges_to_the_sampled_reference_at_first_order():
    from hooptruss.reference_orbit import OrbitReference

    p = slew_parameters()
    ref = OrbitReference(p, sampled=True).run(20.0, record_interval=2.0)
    refd = {"t": ref.t, "euler": ref.euler, "w": ref.w, "eta": ref.eta, "h": ref.h}
    errs = []
    for h in (0.01, 0.005):
        s = slew_system(p, macro_step=h, stop_time=20.0, record_every=round(2.0 / h))
        with s.build("inprocess") as ex:
            r = ex.run()
        run = {k: _cols(r, v) for k, v in coupling.QUANTITIES.items()}
        run["t"] = r.time
        errs.append(coupling.errors_vs_reference(run, refd))
    for k in ("euler", "w", "h"):
        assert 1.7 < errs[0][k] / errs[1][k] < 2.3, (k, errs)     # halving the step halves the error


def test_slew_fmus_give_the_in_process_results_bit_for_bit():
    runs = {}
    for master in ("fmu", "inprocess"):
        with slew_system(macro_step=0.05, stop_time=4.0, record_every=1).build(master) as ex:
            runs[master] = ex.run()
    a, b = runs["fmu"], runs["inprocess"]
    assert a.columns == b.columns and any(c.startswith("command.") for c in a.columns)
    assert np.any(a.column("command.torque_ff[3]") != 0.0)
    assert np.array_equal(a.values, b.values)


# --------------------------------------------------------------------------- the saturating variant
def test_saturating_variant_reaches_both_wheel_limits_and_conserves_momentum():
    p = slew_parameters("saturating")
    drifts = []
    for h in (0.02, 0.01):
        s = slew_system(p, macro_step=h, stop_time=60.0, record_every=1)
        s.record = ["attitude.H", "wheels.torque_saturated", "wheels.momentum_saturated", "wheels.h"]
        with s.build("inprocess") as ex:
            r = ex.run()
        assert r.column("wheels.torque_saturated").any() and r.column("wheels.momentum_saturated").any()
        assert np.abs(_cols(r, "wheels.h")).max() == 12.0                   # held at the capacity
        H = _cols(r, "attitude.H")
        # the initialisation sweep (slew_system's default) starts H with the wheels' momentum
        assert np.linalg.norm(H[0]) == pytest.approx(11.0, rel=1e-12)
        assert np.linalg.norm(H[1]) == pytest.approx(11.0, rel=1e-6)
        drifts.append(coupling.momentum_drift(H[1:]))
    s = slew_system(p, macro_step=0.02, stop_time=0.02, record_every=1, initialization="sequential")
    s.record = ["attitude.H"]
    with s.build("inprocess") as ex:
        H = _cols(ex.run(), "attitude.H")
    assert np.linalg.norm(H[0]) == 0.0 and np.linalg.norm(H[1]) == pytest.approx(11.0, rel=1e-6)  # as before
    assert drifts[0] < 2e-3
    assert 1.8 < drifts[0] / drifts[1] < 2.2       # the coupling's first-order error, no leak at the limits


# --------------------------------------------------------------------------- system files
def test_system_files_are_the_generated_ones():
    for name, text in system_files().items():
        assert (EXAMPLES / name).read_text() == text, "regenerate with `python examples/orbit/slew.py --write-toml`"


def test_tumble_file_is_the_eclipse_scenario_without_external_torque():
    from cosim.system.system import System

    a, b = System.from_toml(EXAMPLES / "eclipse.toml"), System.from_toml(EXAMPLES / "tumble.toml")
    # the eclipse's static start (structure at rest under its thermal load, wheels balancing the
    # environmental torque, the hub turned onto its command) has no load to balance here: dropped
    dropped = {"structure": {"eta_init"}, "attitude": {"eta_init"}, "controller": {"integral0"}}
    assert b.components["attitude"].parameters["q0"] == a.components["orbit"].parameters["q"]
    for name, spec in a.components.items():
        changed = {k: v for k, v in b.components[name].parameters.items()
                   if (k not in spec.parameters or v != spec.parameters[k]) and k != "q0"}
        assert set(spec.parameters) - dropped.get(name, set()) <= set(b.components[name].parameters)
        assert not dropped.get(name, set()) & set(b.components[name].parameters)
        assert changed == {"attitude": {"w0": [0.001, -0.002, 0.0015], "exchange": "mean"},
                           "orbit": {"gravity_gradient": False, "srp": False},
                           "structure": {"alpha_T": 0.0, "exchange": "mean"}}.get(name, {})
    assert a.algorithm == "gauss-seidel" and b.algorithm == "implicit" and b.order == a.order
    assert [(c.source, c.target) for c in a.connections] == [(c.source, c.target) for c in b.connections]


# --------------------------------------------------------------------------- the harness
def test_measures():
    t = np.linspace(0, 1, 5)[:, None]
    ref = {"t": t[:, 0], **{k: np.hstack([np.sin(t), -2 * t, t ** 2]) for k in coupling.QUANTITIES}}
    run = {k: (v * (1 + 1e-3) if k != "t" else v) for k, v in ref.items()}
    e = coupling.errors_vs_reference(run, ref)
    assert e["max"] == pytest.approx(1e-3, rel=1e-9) and set(e) == {*coupling.QUANTITIES, "max"}
    H = np.array([[0.0, 0.0, 2.0], [0.0, 0.02, 2.0], [0.0, 0.0, 1.99]])
    assert coupling.momentum_drift(H) == pytest.approx(0.01)
    assert coupling.momentum_drift(np.array([[1.0, 0, 0], [np.nan, 0, 0]])) == math.inf
    assert coupling.observed_order((0.2, 0.1), (1.0, None)) is None
    still = {k: np.zeros_like(v) for k, v in ref.items()}
    still["t"] = ref["t"]
    assert coupling.errors_vs_reference(still, still)["max"] == 0.0      # zero reference, zero run: exact
    moved = {**still, "w": still["w"] + 1e-9}
    assert coupling.errors_vs_reference(moved, still)["w"] == math.inf


@settings(max_examples=40, deadline=None)
@given(st.floats(0.5, 4.0), st.floats(1e-6, 1e2))
def test_observed_order_of_a_power_law_is_its_exponent(p, c):
    steps = (0.2, 0.1, 0.05)
    assert coupling.observed_order(steps, [c * h ** p for h in steps]) == pytest.approx(p, rel=1e-9)


def test_unknown_label_is_refused_in_one_line():
    with pytest.raises(ConfigurationError) as exc:
        coupling.run(labels=["gauss-seidel", "nope"], steps=(0.1,), slew_window=2.0, tumble_window=2.0, orbit=False)
    msg = str(exc.value)
    assert "\n" not in msg and msg.startswith("coupling: unknown label(s) 'nope'; labels are: gauss-seidel, jacobi")


def test_an_unregistered_algorithm_or_refused_option_is_reported_unavailable(monkeypatch):
    monkeypatch.setitem(coupling.LABELS, "no-such", ("no-such-algorithm", {}))
    monkeypatch.setitem(coupling.LABELS, "gauss-seidel+bogus", ("gauss-seidel", {"bogus_option": 1}))
    for label in ("no-such", "gauss-seidel+bogus"):
        a = coupling.availability(label)
        assert a["available"] is False and "\n" not in a["reason"]
    assert "no-such-algorithm" in coupling.availability("no-such")["reason"]
    alg = coupling.make_algorithm("gauss-seidel", 0.1, order=["a", "b"])
    assert type(alg).__name__ == "GaussSeidel" and alg.order == ["a", "b"]


@pytest.fixture(scope="module")
def short_section():
    return coupling.run(labels=["gauss-seidel", "jacobi"], steps=(0.05, 0.1), slew_window=4.0, tumble_window=2.0,
                        orbit=False)


def test_harness_on_a_short_window(short_section):
    r = short_section
    keys = ("max_stable_step_s", "momentum_drift_rel_at_0.1s", "error_vs_monolithic_at_0.1s", "observed_order",
            "iterations_per_step_at_0.1s", "fmi_calls_per_simulated_s")
    for k in keys:
        assert set(r[k]) == {"gauss-seidel", "jacobi"}, k
    assert r["windows"] == {"slew_s": 4.0, "tumble_s": 2.0, "compared_every_s": 2.0}
    assert "orbit_speedup_vs_gs_0.1s" in r and r["orbit_speedup_vs_gs_0.1s"] is None
    assert r["orbit_speedup_detail"] == {"skipped": "the section was run with orbit = False"}
    for label in ("gauss-seidel", "jacobi"):
        rows = r["sweep"][label]
        assert [x["h"] for x in rows["slew"]] == [0.05, 0.1] == [x["h"] for x in rows["tumble"]]
        for row in rows["slew"]:
            assert row["outcome"] == "ok" and row["error"] > 0 and set(row["errors"]) == set(coupling.QUANTITIES)
            assert row["calls_per_s"] == pytest.approx(6 / row["h"])    # six members, one call each per step
        assert r["iterations_per_step_at_0.1s"][label] == 1.0
        assert r["observed_order"][label] is None                        # 0.2 s not in this sweep
        assert r["fmi_calls_per_simulated_s"][label] == pytest.approx(60.0)
        drift = {x["h"]: x["drift"] for x in rows["tumble"]}
        assert r["momentum_drift_rel_at_0.1s"][label] == drift[0.1] > 0
        stable = [x["h"] for x in rows["tumble"] if x["stable"]]
        assert r["stable_steps_s"][label] == stable
        assert r["max_stable_step_s"][label] in (None, *stable)
    json.dumps(r, allow_nan=False)            # strict JSON: no NaN or infinity


def test_harness_report_and_figure(short_section, tmp_path):
    from hooptruss.reproduce.driver import render_markdown

    md = render_markdown({"coupling": short_section, "_meta": {"sections": ["coupling"]}})
    assert "| gauss-seidel | " in md and "n/a" not in md.split("Slew design")[0].split("|---|")[1]
    assert "wall" not in md.lower()
    paths = coupling.figures("coupling", short_section, tmp_path)
    assert [p.name for p in paths] == ["coupling_pareto.png"] and paths[0].stat().st_size > 10_000


def test_a_failing_orbit_comparison_is_reported_and_the_sweep_kept(monkeypatch):
    from hooptruss.reproduce.driver import render_markdown

    def fail(available):
        raise ValueError("OrbitReference: the PID command exceeds controller.torque_limit")

    monkeypatch.setattr(coupling, "_orbit_speedup", fail)
    r = coupling.run(labels=["gauss-seidel"], steps=(0.1,), slew_window=4.0, tumble_window=2.0, orbit=True)
    assert r["orbit_speedup_vs_gs_0.1s"] is None and "torque_limit" in r["orbit_speedup_detail"]["error"]
    assert r["sweep"]["gauss-seidel"]["tumble"][0]["outcome"] == "ok"
    md = render_markdown({"coupling": r, "_meta": {"sections": ["coupling"]}})
    assert "not measured: OrbitReference: the PID command exceeds" in md


def test_unavailable_labels_appear_as_unavailable(monkeypatch):
    monkeypatch.setitem(coupling.LABELS, "no-such", ("no-such-algorithm", {}))
    r = coupling.run(labels=["gauss-seidel", "no-such"], steps=(0.1,), slew_window=4.0, tumble_window=2.0,
                     orbit=False)
    for k in ("max_stable_step_s", "error_vs_monolithic_at_0.1s", "observed_order"):
        assert r[k]["no-such"] == {"available": False}
    assert r["algorithms"]["no-such"]["available"] is False and "no-such" not in r["sweep"]


# --------------------------------------------------------------------------- slow
@pytest.mark.slow
def test_whole_slew_stays_below_saturation_and_reaches_the_target():
    from hooptruss.reference_orbit import OrbitReference

    p = slew_parameters()
    ref = OrbitReference(p, sampled=True).run(p["command"]["duration"] + 10.0, record_interval=2.0)
    assert ref.extra["max_command_Nm"] < 0.6 * WHEEL_TORQUE and ref.extra["min_torque_scale"] == 1.0
    assert ref.extra["max_wheel_momentum_Nms"] < 0.25 * ref.extra["h_max_Nms"]
    assert math.degrees(ref.euler[-1, slew_axis()]) == pytest.approx(SLEW_ANGLE_DEG, abs=0.1)
    with slew_system(p).build("inprocess") as ex:        # the system file's own run
        r = ex.run()
    assert not r.column("wheels.torque_saturated").any() and not r.column("wheels.momentum_saturated").any()
    assert math.degrees(r.column(f"attitude.euler[{slew_axis() + 1}]")[-1]) == pytest.approx(SLEW_ANGLE_DEG,
                                                                                             abs=0.1)


@pytest.mark.slow
def test_full_section_with_the_labels_registered_today():
    r = coupling.run(orbit=False)
    gs = r["max_stable_step_s"]["gauss-seidel"]
    assert gs is not None and gs <= 0.02                     # explicit Gauss-Seidel: small steps only
    at = {x["h"]: x for x in r["sweep"]["gauss-seidel"]["tumble"]}
    assert at[0.1]["outcome"] != "ok" and r["momentum_drift_rel_at_0.1s"]["gauss-seidel"] is None   # blows up
    assert at[0.005]["drift"] < at[0.01]["drift"] < at[0.02]["drift"] < 1e-2    # and converges below
    assert r["sweep"]["gauss-seidel"]["slew"][0]["error"] < 1e-2
    assert json.dumps(r, allow_nan=False)
