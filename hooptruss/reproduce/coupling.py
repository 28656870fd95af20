"""Section ``coupling``: explicit and strong coupling of the flexible spacecraft at large macro steps.

Not in the paper. Every algorithm label runs two cases at the macro steps
:data:`STEPS` (in-process master; the FMU master gives the same values bit for
bit, tested elsewhere):

* **tumble** (``examples/orbit/tumble.toml``, :func:`hooptruss.slew_scenario.tumble_system`):
  the eclipse scenario with a body rate of ``(1, -2, 1.5) 1e-3`` rad/s, no gravity
  gradient and ``alpha_T = 0``: no external torque, so the attitude's total angular
  momentum ``attitude.H`` (inertial, hub + modes + wheels) must stay constant.
  Drift ``max_t |H(t) - H(0)| / |H(0)|`` over :data:`TUMBLE_WINDOW_S`, every step
  recorded.
* **slew** (``examples/orbit/slew.toml``, :mod:`hooptruss.slew_scenario`): the 30 deg
  yaw slew below wheel saturation, against the monolithic reference
  (:class:`hooptruss.reference_orbit.OrbitReference`, the controller sampled as the
  component samples it, DOP853 rtol 1e-10) over :data:`SLEW_WINDOW_S`, compared
  every :data:`RECORD_S` (the controller's sample instants).

Definitions (also in the JSON, key ``definitions``):

* error of a quantity ``x`` (attitude ``euler``, rates ``w``, modal coordinates
  ``eta``, wheel momenta ``h``): ``max_t ||x - x_ref||_inf / max_t ||x_ref||_inf``;
  the error of a run: the largest over the four;
* ``max_stable_step_s``: the largest step of :data:`STEPS` such that the tumble runs
  its whole window with finite values and a drift <= :data:`DRIFT_LIMIT` at it and
  at every smaller step (``stable_steps_s`` lists every step that passes);
* ``observed_order``: the least-squares slope of ``log(error)`` against ``log(h)``
  at 0.2, 0.1 and 0.05 s (None unless all three runs finish);
* ``fmi_calls_per_simulated_s``: do_step calls of every member, re-steps included
  (:attr:`cosim.core.result.RunResult.calls`: what the FMU master sends as
  ``fmi2DoStep``), per simulated second, on the slew at 0.1 s (up to the failure if
  the run fails); state saves and restores and value transfers are not counted;
* ``iterations_per_step_at_0.1s``: ``stats["iterations"] / stats["macro_steps"]``
  of the run (:attr:`RunResult.stats`), 1 for an algorithm that reports none (one
  pass per step), on the slew at 0.1 s.

The structure/attitude exchange is part of a label (:data:`EXCHANGE`, JSON key
``exchange``): the implicit labels exchange step means (the structure's mean ``D``, the
attitude's mean ``w_dot``), the others point values. The implicit labels' slews run
from :data:`ITERATED_SLEW_MIN_S` up (their tumbles at every step).

Each label maps to an algorithm registered by name in :data:`cosim.registry.registry`
with keyword options (:data:`LABELS`); a label whose algorithm is not registered, or
that refuses its options, is reported as ``{"available": false, "reason": ...}``.
"""

from __future__ import annotations

import math
import time
from typing import Any, Callable, Sequence

import numpy as np

__all__ = ["run", "report", "figures", "LABELS", "STEPS", "SLEW_WINDOW_S", "TUMBLE_WINDOW_S", "RECORD_S",
           "DRIFT_LIMIT", "ORDER_STEPS", "make_algorithm", "availability", "errors_vs_reference",
           "momentum_drift", "observed_order", "run_tumble", "run_slew", "sweep"]

#: Macro steps of the study (s).
STEPS: tuple[float, ...] = (0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0)
#: The steps the observed order is fitted on (s).
ORDER_STEPS: tuple[float, ...] = (0.2, 0.1, 0.05)
#: The step of the headline figures (s).
AT = 0.1
#: Simulated time of the slew runs (s): the whole 490 s slew from rest and 10 s after.
SLEW_WINDOW_S = 500.0
#: Simulated time of the tumble runs (s).
TUMBLE_WINDOW_S = 200.0
#: Comparison interval against the reference (s): the controller's sample time.
RECORD_S = 2.0
#: The largest momentum drift of a stable run.
DRIFT_LIMIT = 1e-2
#: Implicit coupling: the tolerance and iteration limit every implicit label uses.
IMPLICIT = {"coupling_tolerance": 1e-10, "max_iterations": 50}
#: Step-size control: tolerance, and the base step its steps are multiples of (s); the sweep's step is its largest.
STEP_CONTROL = {"tolerance": 1e-6, "base_step": 0.005}


def _step_control_options(h: float) -> dict[str, Any]:
    return {"tolerance": STEP_CONTROL["tolerance"], "min_step": STEP_CONTROL["base_step"], "max_step": h}


#: The structure/attitude exchange of each label (``StructureModal.exchange`` and
#: ``Attitude.exchange``; default ``'end'``). The implicit labels exchange step means,
#: which their converged iteration makes conservative (docs/cosim.md, "Exchanging step
#: means"); the explicit ones keep the point values, with which they are more stable
#: (a step mean lags its point value by half a step).
EXCHANGE: dict[str, str] = {"implicit+aitken": "mean", "implicit+iqn-ils": "mean",
                            "implicit+iqn-ils+waveform": "mean"}
#: The step-mean outputs of both cases, held under a linear waveform (cosim/algorithms/implicit.py).
MEANS = ["attitude.w_dot", "structure.D", "wheels.T_body", "wheels.h_w", "wheels.h_w_dot", "controller.Tc"]
#: The smallest slew step of the iterated labels (each of their steps costs several passes;
#: the measures need the slew at 0.05, 0.1 and 0.2 s only); the tumble runs every step.
ITERATED_SLEW_MIN_S = 0.05

#: label -> (registered algorithm name, keyword options or a function of the step returning them)
LABELS: dict[str, tuple[str, dict[str, Any] | Callable[[float], dict[str, Any]]]] = {
    "gauss-seidel": ("gauss-seidel", {}),
    "jacobi": ("jacobi", {}),
    "gauss-seidel+linear": ("gauss-seidel", {"extrapolation": "linear"}),
    # serial: one Aitken factor cannot converge the added-mass loop in the parallel scheme (docs/cosim.md)
    "implicit+aitken": ("implicit", {**IMPLICIT, "acceleration": "aitken", "scheme": "serial"}),
    "implicit+iqn-ils": ("implicit", {**IMPLICIT, "acceleration": "iqn-ils"}),
    "implicit+iqn-ils+waveform": ("implicit", {**IMPLICIT, "acceleration": "iqn-ils", "waveform": "linear",
                                               "hold": list(MEANS)}),
    "step-control": ("step-control", _step_control_options),
}

QUANTITIES = {"euler": "attitude.euler", "w": "attitude.w", "eta": "structure.eta", "h": "wheels.h"}


def _options(label: str, h: float) -> dict[str, Any]:
    opts = LABELS[label][1]
    return dict(opts(h) if callable(opts) else opts)


def _base_step(label: str, h: float) -> float:
    """The system's macro step for ``label`` at sweep step ``h`` (step control: its base step)."""
    return min(h, STEP_CONTROL["base_step"]) if LABELS[label][0] == "step-control" else h


def _exchange(system: Any, label: str) -> None:
    """Set the structure/attitude exchange of ``label`` (:data:`EXCHANGE`) on ``system``."""
    for comp in ("structure", "attitude"):
        system.components[comp].parameters["exchange"] = EXCHANGE.get(label, "end")


def _slew_steps(label: str, steps: Sequence[float]) -> list[float]:
    if LABELS[label][0] == "implicit":
        return [h for h in steps if h >= ITERATED_SLEW_MIN_S - 1e-12]
    return list(steps)


def _check_labels(labels: Sequence[str]) -> None:
    from cosim.errors import ConfigurationError

    unknown = [x for x in labels if x not in LABELS]
    if unknown:
        raise ConfigurationError([f"unknown label(s) {', '.join(map(repr, unknown))}; labels are: "
                                  f"{', '.join(LABELS)}"], what="coupling")


def make_algorithm(label: str, h: float, order: Sequence[str] | None = None) -> Any:
    """The algorithm object of ``label`` at step ``h``, built by name through the registry.

    Raises
    ------
    ConfigurationError
        One line, for an unknown label.
    ComponentError, TypeError, ConfigurationError
        When the registry does not know the algorithm or it refuses the options.
    """
    from cosim.registry import registry

    _check_labels([label])
    name = LABELS[label][0]
    opts = _options(label, h)
    return registry.algorithm(name, order=order, **opts) if opts else registry.algorithm(name, order=order)


def availability(label: str) -> dict[str, Any]:
    """``{"available": True, "algorithm": name, "options": {...}}`` or ``{"available": False, "reason": ...}``."""
    from cosim.errors import one_line

    _check_labels([label])
    try:
        make_algorithm(label, AT)
    except Exception as exc:  # not registered, or refuses the options: reported, not raised
        return {"available": False, "reason": one_line(exc, limit=300)}
    return {"available": True, "algorithm": LABELS[label][0], "options": _options(label, AT)}


# --------------------------------------------------------------------------- measures (pure functions)
def momentum_drift(H: np.ndarray) -> float:
    """``max_t |H(t) - H(0)| / |H(0)|`` of an (m, 3) history (inf if any value is not finite)."""
    H = np.asarray(H, dtype=float)
    if not np.all(np.isfinite(H)):
        return math.inf
    return float(np.linalg.norm(H - H[0], axis=1).max() / np.linalg.norm(H[0]))


def errors_vs_reference(run: dict[str, np.ndarray], ref: dict[str, np.ndarray]) -> dict[str, float]:
    """Per quantity ``max_t ||x - x_ref||_inf / max_t ||x_ref||_inf`` and their largest (key ``max``).

    A quantity the reference keeps at zero counts 0 if the run keeps it there too, else inf.

    ``run`` and ``ref`` map the names of :data:`QUANTITIES` to (m, k) histories at the
    same instants (``t``).
    """
    from cosim.errors import ConfigurationError

    if run["t"].shape != ref["t"].shape or not np.allclose(run["t"], ref["t"], rtol=0.0, atol=1e-9):
        raise ConfigurationError(["the run and the reference record different instants"], what="coupling")
    out = {}
    for k in QUANTITIES:
        d = np.abs(np.asarray(run[k], float) - np.asarray(ref[k], float))
        scale = float(np.abs(ref[k]).max())
        if not np.all(np.isfinite(d)):
            out[k] = math.inf
        else:   # a quantity the reference leaves at zero: exact, or infinitely wrong
            out[k] = float(d.max()) / scale if scale > 0.0 else (0.0 if d.max() == 0.0 else math.inf)
    out["max"] = max(out.values())
    return out


def observed_order(steps: Sequence[float], errors: Sequence[float | None]) -> float | None:
    """Least-squares slope of ``log(error)`` against ``log(h)`` (None if an error is missing or not positive)."""
    if len(steps) < 2 or any(e is None or not math.isfinite(e) or e <= 0.0 for e in errors):
        return None
    x, y = np.log(np.asarray(steps, float)), np.log(np.asarray(errors, float))
    return float(np.polyfit(x, y, 1)[0])


# --------------------------------------------------------------------------- runs
def _cols(r: Any, base: str) -> np.ndarray:
    names = sorted((c for c in r.columns if c.startswith(base + "[")), key=lambda c: int(c[len(base) + 1:-1]))
    return np.column_stack([r.column(c) for c in names])


def _execute(system: Any) -> tuple[Any, str]:
    """Run in process; ``(result, outcome)`` with outcome ``"ok"`` or the failure in one line."""
    from cosim.errors import one_line

    with np.errstate(all="ignore"):
        with system.build("inprocess") as ex:
            r = ex.run(raise_errors=False)
    return r, ("ok" if r.error is None else one_line(r.error, limit=200))


def _per_step_iterations(stats: dict) -> float:
    if stats.get("macro_steps"):
        return float(stats.get("iterations", stats["macro_steps"])) / float(stats["macro_steps"])
    return 1.0


def run_tumble(label: str, h: float, window: float = TUMBLE_WINDOW_S) -> dict[str, Any]:
    """One tumble run: outcome, momentum drift, calls per simulated second."""
    from hooptruss.slew_scenario import tumble_system

    base = _base_step(label, h)
    s = tumble_system(macro_step=base, stop_time=window, record_every=1)
    s.algorithm = make_algorithm(label, h, order=s.order)
    s.order = None
    s.record = ["attitude.H"]
    _exchange(s, label)
    if LABELS[label][0] == "step-control":  # it steps every member over the step it chooses
        for spec in s.components.values():
            spec.step_multiple = 1
    r, outcome = _execute(s)
    reached = float(r.time[-1]) if len(r.time) else 0.0
    drift = momentum_drift(_cols(r, "attitude.H")) if len(r.time) > 1 else math.inf
    stable = outcome == "ok" and abs(reached - window) < 1e-6 and drift <= DRIFT_LIMIT
    # a failed run's drift is the size of its blow-up, not a measure: None (the outcome says it failed)
    return {"h": h, "outcome": outcome, "reached_s": reached,
            "drift": drift if outcome == "ok" and math.isfinite(drift) else None,
            "stable": bool(stable), "calls_per_s": sum(r.calls.values()) / max(reached, base),
            "iterations_per_step": _per_step_iterations(r.stats)}


def _reference(window: float) -> dict[str, Any]:
    from hooptruss.reference_orbit import OrbitReference
    from hooptruss.slew_scenario import slew_parameters

    ref = OrbitReference(slew_parameters(), sampled=True).run(window, record_interval=RECORD_S)
    return {"t": ref.t, "euler": ref.euler, "w": ref.w, "eta": ref.eta, "h": ref.h, "extra": ref.extra}


def run_slew(label: str, h: float, ref: dict[str, Any], window: float = SLEW_WINDOW_S) -> dict[str, Any]:
    """One slew run against the reference: outcome, errors per quantity, calls per simulated second."""
    from hooptruss.slew_scenario import ORDER, slew_parameters, slew_system

    base = _base_step(label, h)
    s = slew_system(slew_parameters(), macro_step=base, stop_time=window, record_every=round(RECORD_S / base),
                    algorithm=make_algorithm(label, h, order=ORDER))
    s.record = list(QUANTITIES.values())
    _exchange(s, label)
    r, outcome = _execute(s)
    reached = float(r.time[-1]) if len(r.time) else 0.0
    out: dict[str, Any] = {"h": h, "outcome": outcome, "reached_s": reached,
                           "calls_per_s": sum(r.calls.values()) / max(reached, base),
                           "iterations_per_step": _per_step_iterations(r.stats), "errors": None, "error": None}
    if outcome == "ok":
        run = {k: _cols(r, v) for k, v in QUANTITIES.items()}
        run["t"] = r.time
        if run["t"].shape != ref["t"].shape or not np.allclose(run["t"], ref["t"], rtol=0.0, atol=1e-9):
            # a run recorded on the steps it took: linear interpolation onto the comparison instants
            run = {k: (ref["t"] if k == "t" else np.column_stack([np.interp(ref["t"], r.time, c) for c in v.T]))
                   for k, v in run.items()}
            out["interpolated"] = True
        e = errors_vs_reference(run, ref)
        if math.isfinite(e["max"]):
            out["errors"] = {k: v for k, v in e.items() if k != "max"}
            out["error"] = e["max"]
        else:
            out["outcome"] = "non-finite values"
    return out


def sweep(labels: Sequence[str], steps: Sequence[float] = STEPS, slew_window: float = SLEW_WINDOW_S,
          tumble_window: float = TUMBLE_WINDOW_S, echo: bool = False) -> dict[str, Any]:
    """Every available label at every step on both cases; the raw rows of :func:`run`."""
    import sys

    _check_labels(labels)
    avail = {x: availability(x) for x in labels}
    ref = _reference(slew_window) if any(a["available"] for a in avail.values()) else None
    rows: dict[str, Any] = {}
    for label in labels:
        if ref is None or not avail[label]["available"]:
            continue
        t0 = time.perf_counter()
        rows[label] = {"tumble": [run_tumble(label, h, tumble_window) for h in steps],
                       "slew": [run_slew(label, h, ref, slew_window) for h in _slew_steps(label, steps)]}
        if echo:
            print(f"[coupling {label}: {time.perf_counter() - t0:.0f} s]", file=sys.stderr)
    return {"available": avail, "rows": rows, "reference": ref}


# --------------------------------------------------------------------------- the section
def _at(rows: list[dict], h: float) -> dict | None:
    return next((r for r in rows if abs(r["h"] - h) < 1e-12), None)


def _max_stable(rows: list[dict]) -> float | None:
    best = None
    for r in sorted(rows, key=lambda r: r["h"]):
        if not r["stable"]:
            break
        best = r["h"]
    return best


def _orbit_speedup(available: bool) -> dict[str, Any] | None:
    """One orbit of the eclipse scenario with FMUs: step control against fixed 0.1 s Gauss-Seidel.

    Only when the ``step-control`` label is available. Both runs are timed in the
    same process one after the other and compared with the scenario's monolithic
    reference over the orbit (:func:`hooptruss.reference_orbit.convergence_errors`,
    interpolated onto the reference's instants for a run recorded on its steps).
    """
    if not available:
        return None
    from hooptruss.orbit_scenario import scenario_parameters, scenario_system
    from hooptruss.reference_orbit import OrbitReference, convergence_errors

    params = scenario_parameters()
    stop = scenario_system(params).stop_time
    ref = OrbitReference(params).run(stop, record_interval=10.0)
    from cosim.registry import registry

    # the scenario's own grid: 0.1 s base steps, steps up to the thermal component's 10 s
    control = registry.algorithm(LABELS["step-control"][0], order=None,
                                 **{"tolerance": STEP_CONTROL["tolerance"], "min_step": 0.1, "max_step": 10.0})
    out: dict[str, Any] = {}
    for key, alg in (("gauss-seidel_0.1s", None), ("step-control", control)):
        s = scenario_system(params)
        if alg is not None:
            s.algorithm, s.order = alg, None
        s.record = ["attitude.euler", "wheels.h", "thermal.T_mean"]
        t = time.perf_counter()
        with s.build("fmu") as ex:
            r = ex.run()
        wall = time.perf_counter() - t
        hist = {"t": ref.t}
        for k, base in (("euler", "attitude.euler"), ("h", "wheels.h"), ("T_mean", "thermal.T_mean")):
            c = _cols(r, base)
            hist[k] = np.column_stack([np.interp(ref.t, r.time, col) for col in c.T])
        out[key] = {"wall_s": wall, "errors": convergence_errors(ref, hist), "calls": int(sum(r.calls.values()))}
    gs, sc = out["gauss-seidel_0.1s"], out["step-control"]
    out["no_worse_than_gs"] = all(sc["errors"][k] <= gs["errors"][k] for k in gs["errors"])
    out["wall_ratio"] = gs["wall_s"] / sc["wall_s"]
    return out


def run(section: str = "coupling", labels: Sequence[str] | None = None, steps: Sequence[float] = STEPS,
        slew_window: float = SLEW_WINDOW_S, tumble_window: float = TUMBLE_WINDOW_S,
        orbit: bool = True) -> dict[str, Any]:
    """The section's JSON object (module docstring); ``labels`` default: every label of :data:`LABELS`.

    ``orbit = False`` skips ``orbit_speedup_vs_gs_0.1s`` (one orbit with FMUs).
    """
    from hooptruss.slew_scenario import modal_inertia, rate_loop_gain, sampled_loop_radius, slew_axis, \
        slew_gains, slew_parameters

    labels = list(labels) if labels is not None else list(LABELS)
    sw = sweep(labels, steps, slew_window, tumble_window, echo=True)
    avail, rows = sw["available"], sw["rows"]
    off = {"available": False}

    def per_label(fn: Callable[[dict], Any]) -> dict[str, Any]:
        return {x: (fn(rows[x]) if x in rows else dict(off)) for x in labels}

    def slew_at(r: dict, h: float, key: str) -> Any:
        row = _at(r["slew"], h)
        return None if row is None else row[key]

    def order(r: dict) -> float | None:
        errs = [slew_at(r, h, "error") for h in ORDER_STEPS]
        return observed_order(ORDER_STEPS, errs) if all(_at(r["slew"], h) for h in ORDER_STEPS) else None

    def drift_at(r: dict) -> float | None:
        row = _at(r["tumble"], AT)
        return None if row is None else row["drift"]

    p = slew_parameters()
    g = slew_gains()
    ref = sw["reference"]
    try:
        speed = _orbit_speedup(bool(avail.get("step-control", {}).get("available"))) if orbit else \
            {"skipped": "the section was run with orbit = False"}
    except Exception as exc:  # noqa: BLE001 - reported in the section, the sweep's results kept
        from cosim.errors import one_line

        speed = {"error": one_line(exc, limit=300)}
    result: dict[str, Any] = {
        "labels": labels,
        "algorithms": {x: avail[x] for x in labels},
        "exchange": {x: EXCHANGE.get(x, "end") for x in labels},
        "steps_s": list(steps),
        "windows": {"slew_s": slew_window, "tumble_s": tumble_window, "compared_every_s": RECORD_S},
        "definitions": {
            "error": "max over t of ||x - x_ref||_inf / max over t of ||x_ref||_inf for x = euler, w, eta, h "
                     "(slew, against the monolithic reference), the largest of the four",
            "momentum_drift": "max over t of |H(t) - H(0)| / |H(0)|, H = attitude.H (tumble)",
            "max_stable_step_s": f"largest step such that the tumble at it and at every smaller step runs the "
                                 f"whole window with finite values and drift <= {DRIFT_LIMIT:g}",
            "observed_order": "least-squares slope of log(error) against log(h) at 0.2, 0.1, 0.05 s",
            "fmi_calls_per_simulated_s": "do_step calls of every member, re-steps included (RunResult.calls), per "
                                         "simulated second, slew at 0.1 s; state save/restore not counted",
            "iterations_per_step": "stats['iterations'] / stats['macro_steps'] (1: one pass per step)",
        },
        "max_stable_step_s": per_label(lambda r: _max_stable(r["tumble"])),
        "stable_steps_s": per_label(lambda r: [x["h"] for x in r["tumble"] if x["stable"]]),
        "momentum_drift_rel_at_0.1s": per_label(drift_at),
        "error_vs_monolithic_at_0.1s": per_label(lambda r: slew_at(r, AT, "error")),
        "observed_order": per_label(order),
        "iterations_per_step_at_0.1s": per_label(lambda r: slew_at(r, AT, "iterations_per_step")),
        "fmi_calls_per_simulated_s": per_label(lambda r: slew_at(r, AT, "calls_per_s")),
        "orbit_speedup_vs_gs_0.1s": None if speed is None else speed.get("wall_ratio"),
        "orbit_speedup_detail": speed,
        "sweep": rows,
        "slew": {
            "axis": ["roll", "pitch", "yaw"][slew_axis()],
            "inertia_kg_m2": modal_inertia(),
            "angle_deg": round(math.degrees(max(abs(v) for v in p["command"]["euler_end"])), 9),
            "duration_s": p["command"]["duration"],
            "controller_sample_s": p["controller"]["sample_time"],
            "gains": {"Kp": g.Kp.tolist(), "Kd": g.Kd.tolist(), "Ki": g.Ki.tolist()},
            "rate_loop_gain": rate_loop_gain(g).tolist(),
            "sampled_loop_radius": sampled_loop_radius(g),
            "reference_peak_command_Nm": None if ref is None else ref["extra"]["max_command_Nm"],
            "reference_peak_wheel_momentum_Nms": None if ref is None else ref["extra"]["max_wheel_momentum_Nms"],
            "torque_limit_Nm": p["controller"]["torque_limit"],
            "wheel_capacity_Nms": None if ref is None else ref["extra"]["h_max_Nms"],
        },
    }
    return result


def _fmt(x: Any, spec: str = ".3g") -> str:
    if isinstance(x, dict):
        return "n/a" if x.get("available") is False else "?"
    if x is None:
        return "none"
    return format(x, spec)


def report(section: str, r: dict[str, Any]) -> list[str]:
    """Markdown lines: the per-label table, the slew's design, the sweep."""
    s = r["slew"]
    lines = [
        "## Coupling: explicit and strong coupling at large macro steps (not in the paper)",
        "",
        f"Two cases, in-process master: the tumble (`examples/orbit/tumble.toml`: a body rate, no external "
        f"torque, {r['windows']['tumble_s']:g} s; the total angular momentum must stay constant) and the slew "
        f"(`examples/orbit/slew.toml`: {s['angle_deg']:g} deg about {s['axis']}, {s['duration_s']:g} s, "
        f"{r['windows']['slew_s']:g} s against the monolithic reference every {r['windows']['compared_every_s']:g} "
        "s). Error: the largest over attitude, rates, modal coordinates and wheel momenta of "
        "max |x - x_ref| / max |x_ref|. n/a: not computed in this report (its JSON entry says why); `cosim reproduce --only coupling` computes every registered label.",
        "",
        "Structure/attitude exchange: " + "; ".join(
            f"{kind} for {', '.join(x for x in r['labels'] if r.get('exchange', {}).get(x, 'end') == key)}"
            for key, kind in (("end", "point values"), ("mean", "step means"))
            if any(r.get("exchange", {}).get(x, "end") == key for x in r["labels"])) + ".",
        "",
        "| label | max stable step (s) | momentum drift at 0.1 s | error at 0.1 s | observed order | "
        "iterations per step | do_step calls per simulated s |",
        "|---|---|---|---|---|---|---|",
    ]
    for x in r["labels"]:
        rows = r["sweep"].get(x, {})
        tu, sl = _at(rows.get("tumble", []), AT), _at(rows.get("slew", []), AT)
        drift = _fmt(r["momentum_drift_rel_at_0.1s"][x]) if tu is None or tu["outcome"] == "ok" else \
            f"{'not converged' if 'did not converge' in tu['outcome'] else 'diverged'} ({_short(tu)})"
        err = _fmt(r["error_vs_monolithic_at_0.1s"][x]) if sl is None or sl["outcome"] == "ok" else _short(sl)
        lines.append(f"| {x} | {_fmt(r['max_stable_step_s'][x], 'g')} | {drift} | {err} | "
                     f"{_fmt(r['observed_order'][x], '.2f')} | {_fmt(r['iterations_per_step_at_0.1s'][x], '.2f')} | "
                     f"{_fmt(r['fmi_calls_per_simulated_s'][x], '.0f')} |")
    sp = r.get("orbit_speedup_vs_gs_0.1s")
    detail = r.get("orbit_speedup_detail") or {}
    if sp is not None:
        speed_text = (f"{sp:.2f} times faster (no worse error: "
                      f"{'yes' if detail['no_worse_than_gs'] else 'no'}).")
    elif "error" in detail:
        speed_text = f"not measured: {detail['error']}"
    elif detail.get("skipped"):
        speed_text = f"not measured in this report: {detail['skipped']}"
    else:
        speed_text = "not measured (step control not available)."
    lines += ["", "One orbit with FMUs, step control against fixed 0.1 s Gauss-Seidel: " + speed_text]
    inertia = s["inertia_kg_m2"]
    lines += [
        "",
        f"Slew design: axis {s['axis']} (J = {inertia['J'][2]:.1f} kg m^2 of which the modes carry "
        f"{inertia['modal'][2]:.1f}; pitch {inertia['J'][1]:.1f} and {inertia['modal'][1]:.1f}); cycloidal profile "
        f"with feedforward, PID sampled every {s['controller_sample_s']:g} s, rate-loop gain Kd Ts / (J - "
        f"delta^T delta) = {', '.join(f'{v:.2f}' for v in s['rate_loop_gain'])}, sampled closed-loop spectral "
        f"radius {s['sampled_loop_radius']:.4f}; the reference's peak command "
        f"{_fmt(s['reference_peak_command_Nm'])} N m (limit {s['torque_limit_Nm']:g}) and wheel momentum "
        f"{_fmt(s['reference_peak_wheel_momentum_Nms'])} N m s (capacity {_fmt(s['wheel_capacity_Nms'], 'g')}).",
    ]
    if r["sweep"]:
        lines += ["", "| label | h (s) | tumble: drift | tumble: outcome | slew: error | slew: outcome | "
                      "calls per simulated s |", "|---|---|---|---|---|---|---|"]
        for x, rows in r["sweep"].items():
            for tu, sl in zip(rows["tumble"], rows["slew"]):
                lines.append(f"| {x} | {tu['h']:g} | {_fmt(tu['drift'])} | {_short(tu)} | {_fmt(sl['error'])} | "
                             f"{_short(sl)} | {sl['calls_per_s']:.0f} |")
    return lines


def _short(row: dict) -> str:
    if row["outcome"] == "ok":
        return "finished" if row.get("stable", True) else "drift above limit"
    return f"failed at {row['reached_s']:g} s"


def figures(section: str, r: dict[str, Any], out_dir: Any) -> list[Any]:
    """The Pareto figure of the section (:func:`hooptruss.figures.plot_coupling_pareto`)."""
    from pathlib import Path

    from hooptruss.figures import plot_coupling_pareto

    if not r.get("sweep"):
        return []
    return [plot_coupling_pareto(r, Path(out_dir))]
