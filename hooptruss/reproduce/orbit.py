"""Section ``orbit``: the eclipse scenario over one orbit (docs/orbit.md).

Not in the paper: the paper's flux step at t = 0 replaced by a real orbit. Runs
:func:`hooptruss.orbit_scenario.run_scenario` (in-process master, one orbit at
0.1 s base steps from the orbit-periodic thermal state) and reports the simulated
eclipse and penumbra beside their closed forms, the beam temperatures over the
orbit, the deformation, the attitude error and the wheel momentum; then the
co-simulation's convergence to the scenario's monolithic reference
(:func:`hooptruss.reference_orbit.convergence_study`: 60 s across the eclipse
entry, h = 0.2, 0.1, 0.05 s, about 10 s).
"""

from __future__ import annotations

from typing import Any

__all__ = ["run", "report"]


def run(section: str = "orbit") -> dict[str, Any]:
    """The section's JSON object (``wall_s``: the run's wall time, not a result; skipped by comparisons)."""
    from hooptruss.orbit_scenario import run_scenario, scenario_metrics, scenario_parameters

    params = scenario_parameters()
    r, wall = run_scenario("inprocess", params)
    out = scenario_metrics(r, params)
    from hooptruss.orbit_thermal import coating_cases

    out["coating_cases"] = coating_cases(params, out["eclipse_exit_s"])
    from hooptruss.reference_orbit import convergence_study

    out["convergence_to_reference"] = convergence_study()
    out["wall_s"] = wall
    return out


def report(section: str, r: dict[str, Any]) -> list[str]:
    """Markdown lines (the wall time is left out: the report is a function of the code)."""
    lines = [
        "## Orbit: one 685 km orbit through the Earth's shadow (not in the paper)",
        "",
        "Sun-pointing spacecraft (the paper's lighting held), beta = 0, orbit-periodic thermal state, "
        "gravity gradient and solar radiation pressure, reaction wheels, PID below the first flexible mode "
        "(docs/orbit.md).",
        "",
        "| quantity | simulated | closed form |",
        "|---|---|---|",
        f"| eclipse (umbra) duration (s) | {r['eclipse_duration_s']:.3f} | {r['eclipse_duration_closed_form_s']:.3f} |",
        f"| penumbra, one transit (s) | {r['penumbra_duration_s']:.3f} | {r['penumbra_duration_closed_form_s']:.3f} |",
        "",
        "| beam class | T_mean min (K) | T_mean max (K) | at eclipse exit: T_mean (K) | perturbation (K) |",
        "|---|---|---|---|---|",
    ]
    for c in r["T_mean_min_K"]:
        ex = r["tubes_at_eclipse_exit"][c]
        lines.append(f"| {c} | {r['T_mean_min_K'][c]:.2f} | {r['T_mean_max_K'][c]:.2f} | {ex['T_mean_K']:.2f} | "
                     f"{ex['T_pert_K']:.3f} |")
    lines += _thermal_lines(r)
    lines += [
        "",
        (f"Largest node displacement (vector norm, relative to the hub) {r['max_node_disp_m']:.3e} m over the "
         f"whole orbit, {r['max_node_disp_after_startup_m']:.3e} m after the start-up ({r['startup_s']:.0f} s: the "
         f"kept modes' free vibration decayed to 1 % and the loop settled), {r['max_node_disp_quasi_static_m']:.3e} m "
         "quasi-static (the full FE's static solution at the recorded temperatures, an independent model); "
         f"momentum drift {r['scenario_momentum_drift_Nms']:.2e} N m s at {r['scenario_momentum_drift_time_s']:.1f} s "
         f"({r['scenario_momentum_drift_relative']:.1e} of the {r['scenario_momentum_exchanged_Nms']:.3f} N m s "
         "the wheels exchange; from the 1 s rows). Largest attitude error " if "max_node_disp_after_startup_m" in r
         else f"Largest node displacement {r['max_node_disp_m']:.3e} m; largest attitude error ")
        + f"{r['max_attitude_error_deg']:.3e} deg at {r['max_attitude_error_time_from_eclipse_exit_s']:+.0f} s "
        f"from eclipse exit over the whole orbit; after {r['settled_s']:.0f} s the largest is "
        f"{r['max_attitude_error_after_transient_deg']:.3e} deg at "
        f"{r['max_attitude_error_after_transient_time_from_eclipse_exit_s']:+.0f} s from eclipse exit; "
        f"largest wheel momentum {r['max_wheel_momentum_Nms']:.3f} N m s "
        f"(capacity reached: {'yes' if r['wheel_momentum_saturated'] else 'no'}); largest solar radiation "
        f"pressure torque {r.get('srp_torque_max_Nm', 0.0):.3e} N m; run over "
        f"{r['stop_time_s']:.0f} s.",
    ]
    c = r.get("convergence_to_reference")
    if c:
        lines += [
            "",
            f"Convergence to the scenario's monolithic reference (hooptruss/reference_orbit.py; {c['window_s']:.0f} s "
            f"from the orbit-periodic state, penumbra entry at {c['penumbra_entry_s']:.0f} s; every component at "
            "the macro step h; errors relative to each quantity's motion in the window):",
            "",
            "| h (s) | attitude | wheel momentum | T_mean | observed order (attitude, wheels, T_mean) |",
            "|---|---|---|---|---|",
        ]
        for i, (h, e) in enumerate(zip(c["steps_s"], c["errors"])):
            o = "" if i == 0 else ", ".join(f"{c['orders'][i - 1][k]:.3f}" for k in ("euler", "h", "T_mean"))
            lines.append(f"| {h:g} | {e['euler']:.3e} | {e['h']:.3e} | {e['T_mean']:.3e} | {o} |")
    return lines


def _thermal_lines(r: dict[str, Any]) -> list[str]:
    """Per-beam extremes, the eclipse-exit convergence and the coatings (hooptruss/orbit_thermal.py)."""
    def ext(d: dict[str, Any]) -> str:
        return f"{d['K']:.2f} K (beam {d['beam']}, t = {d['t_s']:.0f} s)"

    lines = ["", f"Per beam over the orbit: coldest mean {ext(r['T_beam_min_K']['mean'])}, surface "
             f"{ext(r['T_beam_min_K']['surface'])}; hottest mean {ext(r['T_beam_max_K']['mean'])}, surface "
             f"{ext(r['T_beam_max_K']['surface'])}."]
    cv = r.get("T_exit_convergence")
    if cv:
        def steps(d: dict[str, Any]) -> str:
            return ", ".join(f"{h} s: {v['max_beam_diff_from_finest_K']:.3f} K" for h, v in d.items())

        lines += ["", f"T_mean at t = {cv['t_probe_s']:.0f} s (after the penumbra exit), largest beam difference "
                  f"from the finest thermal step, with input ramps: {steps(cv['ramps'])}"
                  + (f"; with held inputs: {steps(cv['held'])}" if cv.get("held") else "") + "."]
    cases = r.get("coating_cases")
    if cases:
        lines += ["", "| coating | alpha_s / eps | beam T_mean min (K) | beam T_mean max (K) | surface min (K) | "
                  "surface max (K) |", "|---|---|---|---|---|---|"]
        for name, c in cases.items():
            lines.append(f"| {name} | {c['alpha_s']:g} / {c['eps']:g} | {c['T_beam_min_K']['mean']['K']:.1f} | "
                         f"{c['T_beam_max_K']['mean']['K']:.1f} | {c['T_beam_min_K']['surface']['K']:.1f} | "
                         f"{c['T_beam_max_K']['surface']['K']:.1f} |")
    return lines
