"""`cosim reproduce --only uncontrolled controlled`: attitude beside Figure 14 and Tables 5-6.

Both sections run the monolithic reference (:mod:`hooptruss.reference`:
thermal + modal structure + attitude + sampled controller as one ODE, solved
with solve_ivp DOP853 at rtol 1e-12), not the co-simulation, so the numbers
carry no coupling error. The paper's scenario: the spacecraft at rest
(``theta(0) = 0``, ``w(0) = 0``), ``theta_c = 0``, the solar flux switched on
at ``t = 0`` (thermal shock, paper lighting with beta0 = 60 deg, T0 = T_ref =
330 K), Table 4 data (``alpha_T = 1e-8 1/K``), three modes, no structural
damping, the default SMAP-like hub and boom (components/spacecraft.py).

``uncontrolled``
    No torque. The paper's Figure 14 says the attitude diverges; with no
    external torque the total angular momentum is conserved, so the internal
    thermal loads can only shift the attitude by a bounded amount. We report
    the momentum drift (angular and linear), the peak attitude excursion over
    600 s, and the rigid case (delta = 0) for the paper's "single rigid body"
    curve. Beside it the ``external_torque`` reading
    (:func:`external_torque`): ``D = -delta^T Phi^T P`` without the restoring
    ``Lambda eta`` acts on the hub as an external torque, which reproduces the
    divergence of Figure 14.
``controlled``
    The paper's gains (rho1 = 3, K1 = 10 I, rho2 = 3, K2 = 100 I, k = 300 I),
    wheel limit 0.03 N m, controller at 1 kHz with zero-order hold, boundary
    layer ``sat(s_n / 1e-4)`` (the default), plus the paper's ``sign()`` and the
    comparison PD for reference, and a run with the expansion coefficient of
    real steel (1.2e-5 1/K) to show how the biases scale.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["run", "report", "PAPER", "TABLE5_TIMES", "TABLE6_TIMES", "margins", "external_torque",
           "momentum_balance"]

TABLE5_TIMES = ("0.5", "0.65", "1", "2", "7")
TABLE6_TIMES = ("0.5", "0.7", "0.85", "1")

#: The paper's values. Tables 5 and 6 print their columns as "Rolling, Yawing,
#: Pitching"; ``*_rpy`` reorders them to [roll, pitch, yaw] by those headings.
PAPER: dict[str, Any] = {
    "table_columns": ["roll", "yaw", "pitch"],
    "angle_bias_deg_as_printed": {
        "0.5": [3.130e-3, 1.674e-3, 4.298e-3],
        "0.65": [2.189e-3, 9.872e-4, 7.625e-4],
        "1": [1.313e-3, 6.569e-4, 4.055e-4],
        "2": [7.461e-4, 3.649e-4, 3.892e-4],
        "7": [5.087e-5, 4.853e-5, 5.472e-5],
    },
    "rate_bias_deg_s_as_printed": {
        "0.5": [3.840e-3, 3.959e-3, 5.570e-3],
        "0.7": [2.647e-3, 2.617e-3, 4.496e-3],
        "0.85": [2.348e-3, 2.348e-3, 4.228e-3],
        "1": [2.319e-3, 2.319e-3, 4.198e-3],
    },
    "torque_max_Nm": 0.03,
    "settling_time_s": 1.0,
    "figure14": "uncontrolled attitude of the rigid-flexible model diverges; rigid body stays at 0",
}
PAPER["angle_bias_deg"] = {k: [v[0], v[2], v[1]] for k, v in PAPER["angle_bias_deg_as_printed"].items()}
PAPER["rate_bias_deg_s"] = {k: [v[0], v[2], v[1]] for k, v in PAPER["rate_bias_deg_s_as_printed"].items()}

#: Attitude-error level of the settling time (deg): the paper's biases at 1 s are ~1e-3 deg.
SETTLING_DEG = 1e-3
SAMPLE_TIME = 1e-3


def _at(r, t: float) -> int:
    return int(np.argmin(np.abs(r.t - t)))


def _settling(t: np.ndarray, err: np.ndarray, level: float) -> float | None:
    """First time after which ``err`` stays at or below ``level``.

    0 if it never exceeds it; ``None`` if it is above it at the end of the run
    (not settled: JSON has no infinity).
    """
    above = np.nonzero(err > level)[0]
    if above.size == 0:
        return 0.0
    if above[-1] == len(t) - 1:
        return None
    return float(t[above[-1] + 1])


def _controlled_metrics(r) -> dict[str, Any]:
    err = np.degrees(np.abs(r.euler))                # theta_c = 0: the bias is |theta|
    rate = np.degrees(np.abs(r.w))
    emax = err.max(axis=1)
    peak = float(emax.max())
    return {
        "torque_max_Nm": float(np.abs(r.Tc).max()),
        "torque_max_per_axis_Nm": [float(v) for v in np.abs(r.Tc).max(axis=0)],
        "disturbance_max_per_axis_Nm": [float(v) for v in np.abs(r.D).max(axis=0)],
        "settling_time_s": _settling(r.t, emax, SETTLING_DEG),
        "settling_time_5pct_of_peak_s": _settling(r.t, emax, 0.05 * peak),
        "peak_attitude_error_deg": [float(v) for v in err.max(axis=0)],
        "max_error_after_1s_deg": float(emax[r.t >= 1.0].max()),
        "angle_bias_deg": {k: [float(v) for v in err[_at(r, float(k))]] for k in TABLE5_TIMES},
        "rate_bias_deg_s": {k: [float(v) for v in rate[_at(r, float(k))]] for k in TABLE6_TIMES},
    }


def momentum_balance(ref, r) -> dict[str, float]:
    """How the inertial angular momentum of an ``external_torque`` run changes.

    With ``H = R(q) (J w + delta^T eta')`` and the model's equations
    (``(J - delta^T delta) w' = -w x J w + D``, ``D = -delta^T Phi^T P_thermal``,
    ``eta'' + C eta' + Lambda eta + delta w' = Phi^T P``) one finds exactly
    ``dH/dt = R(q) (D - D_phys + w x delta^T eta')`` with the physical
    ``D_phys = -delta^T (Phi^T P - Lambda eta - C eta')``: the restoring torque the
    reading drops acts as an external torque. Quasi-statically ``Lambda eta``
    follows ``Phi^T P - delta w'``, so the momentum of the paper's attitude
    equation, ``R (J - delta^T delta) w``, follows ``dH/dt = R(q) D`` (exactly up to
    the gyroscopic residue ``w x delta^T delta w``), while the total ``H`` also takes
    up ``delta^T delta w`` (the modes' share of the hub's rate).

    Parameters
    ----------
    ref : hooptruss.reference.MonolithicReference
        The model that ran (external_torque).
    r : hooptruss.reference.ReferenceResult
        Its result (trapezoidal quadrature over the recording instants).

    Returns
    -------
    dict
        ``H_vs_integral_RD_rel`` = max |H(t) - H(0) - int R D| / max |H(t) - H(0)|;
        ``J_eff_w_vs_integral_RD_rel``: the same for ``R (J - delta^T delta) w``;
        ``H_vs_integral_R_dropped_torque_rel``: the exact balance above.
    """
    from scipy.integrate import cumulative_trapezoid

    from components.kinematics import quat_from_rotation_vector, quat_multiply, quat_to_dcm

    J, de, om = r.extra["J"], r.extra["delta"], r.extra["omega"]
    # H is built on the integrated quaternion; r.q carries the static correction's rotation too
    R = np.array([quat_to_dcm(quat_multiply(q, quat_from_rotation_vector(-th))) for q, th in zip(r.q, r.theta_res)])
    x0 = np.vstack([np.full(ref.nb, ref.T_ref), np.zeros((2, ref.nb))])   # no thermal load: F = centrifugal only
    Fc = np.array([ref.modal_load(x0, w) for w in r.w])
    dropped = (Fc - r.eta * om**2 - 2.0 * ref.zeta * om * r.eta_dot) @ de + np.cross(r.w, r.eta_dot @ de)

    def integral(v):
        return cumulative_trapezoid(np.einsum("kij,kj->ki", R, v), r.t, axis=0, initial=0.0)

    def rel(a, b):
        return float(np.abs(a - b).max() / max(np.abs(a).max(), 1e-300))

    dH = r.H - r.H[0]
    He = np.einsum("kij,kj->ki", R, r.w @ (J - de.T @ de).T)
    I_D = integral(r.D)
    return {"H_vs_integral_RD_rel": rel(dH, I_D), "J_eff_w_vs_integral_RD_rel": rel(He - He[0], I_D),
            "H_vs_integral_R_dropped_torque_rel": rel(dH, integral(dropped))}


def external_torque(t_end: float = 600.0, t_segment: float = 0.5, recoil: bool = True) -> dict[str, Any]:
    """The ``external_torque`` torque model, uncontrolled: Figure 14's divergence.

    ``recoil = False``: with the paper's hub-pinned modes instead of the recoil modes.

    Returns
    -------
    dict
        ``peak_pitch_deg_100s``, ``peak_pitch_deg_600s`` (largest |pitch| up to 100 s
        and over the run), ``peak_attitude_deg`` (roll, pitch, yaw over the run),
        ``angular_momentum_drift_rel`` (:meth:`ReferenceResult.momentum_drift`),
        ``linear_momentum_drift_rel`` and the :func:`momentum_balance` checks.
    """
    from hooptruss.reference import MonolithicReference

    pa = {"torque_model": "external_torque", "recoil": bool(recoil)}
    ref = MonolithicReference(attitude=pa, structure=pa, controller=None)
    r = ref.run(t_end, t_segment=t_segment)
    e = np.degrees(np.abs(r.euler))
    return {
        "t_end_s": float(r.t[-1]),
        "peak_pitch_deg_100s": float(e[r.t <= 100.0 + 1e-9, 1].max()),
        "peak_pitch_deg_600s": float(e[r.t <= 600.0 + 1e-9, 1].max()),
        "peak_attitude_deg": [float(v) for v in e.max(axis=0)],
        "angular_momentum_drift_rel": r.momentum_drift()[1],
        "linear_momentum_drift_rel": r.linear_momentum_drift()[1],
        **momentum_balance(ref, r),
    }


def _run_uncontrolled() -> dict[str, Any]:
    from hooptruss.reference import run_reference

    flex = run_reference(600.0, controller=None, t_segment=0.5)
    dH, rel = flex.momentum_drift()
    spin = run_reference(100.0, controller=None, attitude={"w0": [1e-3, -2e-3, 1.5e-3]})
    _, rel_spin = spin.momentum_drift()
    rigid = run_reference(100.0, controller=None, attitude={"coupling": "rigid"}, t_segment=0.5)
    e = np.degrees(np.abs(flex.euler))
    i100 = flex.t <= 100.0
    return {
        "angular_momentum_drift_rel": rel,
        "angular_momentum_drift_abs_Nms": dH,
        "linear_momentum_drift_rel": flex.linear_momentum_drift()[1],
        "angular_momentum_scale_Nms": float(np.linalg.norm(flex.w @ flex.extra["J"].T, axis=1).max()),
        "angular_momentum_drift_rel_spinning": rel_spin,
        "peak_attitude_deg": [float(v) for v in e.max(axis=0)],
        "peak_attitude_deg_first_100s": [float(v) for v in e[i100].max(axis=0)],
        "final_attitude_deg": [float(v) for v in np.degrees(flex.euler[-1])],
        "t_end_s": float(flex.t[-1]),
        "peak_rate_deg_s": [float(v) for v in np.degrees(np.abs(flex.w)).max(axis=0)],
        "peak_eta": [float(v) for v in np.abs(flex.eta).max(axis=0)],
        "peak_flexible_torque_Nm": [float(v) for v in np.abs(flex.D).max(axis=0)],
        "rigid_peak_attitude_deg": [float(v) for v in np.degrees(np.abs(rigid.euler)).max(axis=0)],
        "paper": {"figure14": PAPER["figure14"]},
        "external_torque": external_torque(600.0),
        "external_torque_hub_pinned": external_torque(600.0, recoil=False),
    }


def _run_controlled() -> dict[str, Any]:
    from hooptruss.reference import run_reference

    t_end = 7.0
    cp = {"sample_time": SAMPLE_TIME}
    main = run_reference(t_end, "smc", controller_params={**cp, "switching": "sat"})
    out = _controlled_metrics(main)
    out["switching"] = "sat"
    out["phi"] = 1e-4
    out["sample_time_s"] = SAMPLE_TIME
    out["settling_level_deg"] = SETTLING_DEG
    sign = run_reference(t_end, "smc", controller_params={**cp, "switching": "sign"})
    out["sign"] = _controlled_metrics(sign)
    steel = run_reference(t_end, "smc", structure={"alpha_T": 1.2e-5},
                          controller_params={**cp, "switching": "sat"})
    out["alpha_T_1.2e-5"] = _controlled_metrics(steel)
    pd = run_reference(t_end, "pid", controller_params=cp)
    out["pd"] = _controlled_metrics(pd)
    out["paper"] = {k: PAPER[k] for k in ("angle_bias_deg", "rate_bias_deg_s", "angle_bias_deg_as_printed",
                                          "rate_bias_deg_s_as_printed", "table_columns", "torque_max_Nm",
                                          "settling_time_s")}
    return out


def run(section: str) -> dict[str, Any]:
    """Run ``'uncontrolled'`` or ``'controlled'``; returns the section's JSON object."""
    if section == "uncontrolled":
        return _run_uncontrolled()
    if section == "controlled":
        return _run_controlled()
    raise ValueError(f"hooptruss.reproduce.attitude: unknown section {section!r}; expected 'uncontrolled' or 'controlled'")


def margins(delay: float = 0.5 * SAMPLE_TIME) -> dict[str, list[dict[str, float]]]:
    """Loop-at-a-time margins (python-control) of the PD and the linearised sliding mode.

    On the linearised rigid-flexible plant (3 modes, no damping), loop broken
    at each torque axis with the other two closed, the sampling represented by
    a ``delay`` (half a sample by default). Used by docs/attitude.md.
    """
    import warnings

    from components.attitude import coupling_data
    from components.controller import (PDController, SlidingModeController, linearized_plant,
                                       loop_margins, pid_continuous, smc_linear)

    cd = coupling_data()
    P = linearized_plant(cd.J, cd.delta, cd.omega)
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name, C in (("pd", pid_continuous(PDController().gains())),
                        ("smc_sat", smc_linear(SlidingModeController().gains()))):
            out[name] = [loop_margins(P, C, a, delay=delay) for a in range(3)]
    return out


def _external_torque_report(r: dict[str, Any]) -> list[str]:
    if "external_torque" not in r:
        return []
    p = r["external_torque"]
    return [
        "",
        "| torque model | peak pitch, first 100 s (deg) | peak pitch, 600 s (deg) | angular momentum drift, "
        "relative | linear momentum drift, relative |",
        "|---|---|---|---|---|",
        f"| physical (eq. 24 with the restoring term) | {r['peak_attitude_deg_first_100s'][1]:.3g} | "
        f"{r['peak_attitude_deg'][1]:.3g} | {r['angular_momentum_drift_rel']:.2e} | "
        f"{r.get('linear_momentum_drift_rel', float('nan')):.2e} |",
        f"| external_torque (D = -delta^T Phi^T P) | {p['peak_pitch_deg_100s']:.3g} | {p['peak_pitch_deg_600s']:.3g} | "
        f"{p['angular_momentum_drift_rel']:.2g} | {p['linear_momentum_drift_rel']:.2e} |",
        *([f"| external_torque, the paper's hub-pinned modes (recoil = false) | "
           f"{r['external_torque_hub_pinned']['peak_pitch_deg_100s']:.3g} | "
           f"{r['external_torque_hub_pinned']['peak_pitch_deg_600s']:.3g} | "
           f"{r['external_torque_hub_pinned']['angular_momentum_drift_rel']:.2g} | "
           f"{r['external_torque_hub_pinned']['linear_momentum_drift_rel']:.2e} |"]
          if "external_torque_hub_pinned" in r else []),
        "",
        "The external_torque reading takes eq. (24)'s D as the thermal modal force alone, "
        "D = -delta^T Phi^T P, without the restoring -Lambda eta: the deformation's quasi-static torque then "
        "acts on the hub like an external torque, angular momentum is not conserved (its rate is the dropped "
        "restoring torque, see below), and the uncontrolled attitude diverges like t^2 under the slowly varying D "
        f"(pitch {p['peak_pitch_deg_100s']:.2g} deg at 100 s, {p['peak_pitch_deg_600s']:.2g} deg at 600 s, ratio "
        f"{p['peak_pitch_deg_600s'] / p['peak_pitch_deg_100s']:.0f}; 36 for a constant D, more here because D "
        "still builds up with the slow beams' thermal transient): Figure 14's divergence. It is unphysical: an internal load cannot change the total momentum. Check of "
        "the balance over the run (trapezoidal quadrature at the 0.5 s records): the momentum of the paper's "
        "attitude equation R (J - delta^T delta) w follows the integral of R(q) D to "
        f"{100 * p['J_eff_w_vs_integral_RD_rel']:.2g} % (the rest is its gyroscopic term w x delta^T delta w); "
        "the total H = R (J w + delta^T eta') follows the integral of the dropped restoring torque "
        f"R (D - D_phys + w x delta^T eta') to {p['H_vs_integral_R_dropped_torque_rel']:.1e}, and differs from "
        f"the integral of R D by {100 * p['H_vs_integral_RD_rel']:.0f} %, the modes' share delta^T delta w of the "
        "momentum (large with recoil: J_eff is a ninth of J in pitch).",
    ]


def _s(v: float | None) -> str:
    return "not settled" if v is None else f"{v:.3g}"


def _fmt(v: list[float]) -> str:
    return ", ".join(f"{x:.3g}" for x in v)


def report(section: str, result: dict[str, Any]) -> list[str]:
    """Markdown lines: ours beside Figure 14 (uncontrolled) or Tables 5 and 6 (controlled)."""
    if section == "uncontrolled":
        r = result
        return [
            "### Uncontrolled attitude (Figure 14)",
            "",
            "Monolithic reference, no torque, spacecraft at rest, thermal shock at t = 0 (Table 4 data).",
            "",
            "| quantity | ours | paper |",
            "|---|---|---|",
            f"| peak attitude over {r['t_end_s']:.0f} s, roll/pitch/yaw (deg) | {_fmt(r['peak_attitude_deg'])} "
            "| diverges (Fig. 14) |",
            f"| peak attitude over the first 100 s (deg) | {_fmt(r['peak_attitude_deg_first_100s'])} | diverges |",
            f"| rigid antenna (delta = 0), peak attitude (deg) | {_fmt(r['rigid_peak_attitude_deg'])} | 0 |",
            f"| angular momentum drift, relative | {r['angular_momentum_drift_rel']:.2e} | not given |",
            f"| same, spinning start w0 = (1, -2, 1.5) mrad/s | {r['angular_momentum_drift_rel_spinning']:.2e} | |",
            f"| peak flexible torque D (N m) | {_fmt(r['peak_flexible_torque_Nm'])} | not given |",
            "",
            "With no external torque the total angular momentum R(q)(J w + delta^T eta') is conserved "
            "(here to the solver's round-off; relative to the momentum the hub and antenna exchange, "
            f"{r['angular_momentum_scale_Nms']:.2e} N m s), so internal thermal loads can only move the hub by "
            "the bounded amount the antenna's deformation takes up: the attitude stays bounded, far below a "
            "degree. We do not reproduce the divergence of Figure 14; a divergence needs an external torque or "
            "a non-conservative model error.",
            *_external_torque_report(r),
        ]
    if section != "controlled":
        raise ValueError(f"hooptruss.reproduce.attitude: unknown section {section!r}")
    r = result
    p = r["paper"]
    lines = [
        "### Controlled attitude (Tables 5 and 6)",
        "",
        f"Monolithic reference, paper gains, |Tc| <= 0.03 N m, controller at {1 / r['sample_time_s']:.0f} Hz "
        f"(ZOH), boundary layer sat(s_n/{r['phi']:g}); [roll, pitch, yaw]. The paper's columns are printed "
        "'Rolling, Yawing, Pitching' and are reordered here.",
        "",
        "| quantity | ours (sat) | ours (sign) | ours, alpha_T = 1.2e-5 | PD | paper |",
        "|---|---|---|---|---|---|",
        f"| max torque (N m) | {r['torque_max_Nm']:.3g} | {r['sign']['torque_max_Nm']:.3g} | "
        f"{r['alpha_T_1.2e-5']['torque_max_Nm']:.3g} | {r['pd']['torque_max_Nm']:.3g} | <= {p['torque_max_Nm']} |",
        f"| settling to {r['settling_level_deg']:g} deg (s) | {_s(r['settling_time_s'])} | "
        f"{_s(r['sign']['settling_time_s'])} | {_s(r['alpha_T_1.2e-5']['settling_time_s'])} | "
        f"{_s(r['pd']['settling_time_s'])} | about {p['settling_time_s']:g} |",
        f"| max error after 1 s (deg) | {r['max_error_after_1s_deg']:.3g} | {r['sign']['max_error_after_1s_deg']:.3g} | "
        f"{r['alpha_T_1.2e-5']['max_error_after_1s_deg']:.3g} | {r['pd']['max_error_after_1s_deg']:.3g} | "
        f"{max(p['angle_bias_deg']['1']):.3g} |",
        "",
        "Table 5, angle bias (deg):",
        "",
        "| t (s) | ours (sat) | ours (sign) | ours, alpha_T = 1.2e-5 | paper |",
        "|---|---|---|---|---|",
    ]
    for k in TABLE5_TIMES:
        lines.append(f"| {k} | {_fmt(r['angle_bias_deg'][k])} | {_fmt(r['sign']['angle_bias_deg'][k])} | "
                     f"{_fmt(r['alpha_T_1.2e-5']['angle_bias_deg'][k])} | {_fmt(p['angle_bias_deg'][k])} |")
    lines += ["", "Table 6, angular-rate bias (deg/s):", "",
              "| t (s) | ours (sat) | ours (sign) | ours, alpha_T = 1.2e-5 | paper |", "|---|---|---|---|---|"]
    for k in TABLE6_TIMES:
        lines.append(f"| {k} | {_fmt(r['rate_bias_deg_s'][k])} | {_fmt(r['sign']['rate_bias_deg_s'][k])} | "
                     f"{_fmt(r['alpha_T_1.2e-5']['rate_bias_deg_s'][k])} | {_fmt(p['rate_bias_deg_s'][k])} |")
    lines += [
        "",
        "The torque bound holds (ours is far inside it). "
        + (f"Settling does not compare: ours is 0 s because our error never reaches {r['settling_level_deg']:g} "
           "deg, the paper's is about 1 s from errors of several 1e-3 deg. " if r["settling_time_s"] == 0 else
           f"Settling to {r['settling_level_deg']:g} deg: ours {_s(r['settling_time_s'])} s, the paper's about 1 s. ")
        + "The biases differ by many orders of magnitude. "
        f"With Table 4's alpha_T = 1e-8 1/K the thermal torque on the hub is only "
        f"{max(r['disturbance_max_per_axis_Nm']):.2g} N m, and the 1 kHz loop with the paper's gains (rate-loop "
        f"crossover ~300 rad/s) holds the hub to {r['max_error_after_1s_deg']:.1g} deg after 1 s, most of it "
        "the quasi-static rotation of the static correction that the controller works off; the bias "
        f"scales with alpha_T (real steel, 1.2e-5 1/K, gives {r['alpha_T_1.2e-5']['max_error_after_1s_deg']:.1g} "
        "deg). The paper's 1e-3 deg needs a disturbance or a loop we cannot "
        "infer from the text. With sign() the torque chatters at +-0.03 N m at the sample rate and the bias is "
        f"that limit cycle (~{r['sign']['max_error_after_1s_deg']:.0e} deg), not the paper's smooth decay; the "
        "boundary layer follows the disturbance smoothly (see docs/attitude.md).",
    ]
    return lines
