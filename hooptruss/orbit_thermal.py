"""The orbit's thermal figures: per-beam extremes, the eclipse-exit convergence, the coatings (docs/orbit.md).

Runs of the orbit and the thermal component alone (no structure: the thermal
does not depend on it) through the co-simulation master with the scenario's
coupling (:mod:`hooptruss.orbit_scenario`): Gauss-Seidel, base step
:data:`~hooptruss.orbit_scenario.MACRO_STEP`, the orbit and the thermal
stepping together every ``thermal_step`` s, linear extrapolation of the
orbit's outputs with their derivatives given to the thermal (its inputs are
ramps over its step, :func:`components.thermal_env.step_environment`).

* :func:`beam_extremes`: the coldest and hottest beam over a run, of the beam's
  mean temperature ``T_mean`` and of its surface extreme
  ``T_mean -+ |(T_y, T_z)|`` (the first-harmonic field's coldest and hottest
  point of the circumference), with the beam and the time;
* :func:`exit_convergence`: the temperatures at a fixed time just after the
  penumbra exit against the thermal step;
* :func:`coating_cases`: the thermal figures per named coating, each from a
  thermal-only run over one orbit from its own orbit-periodic state.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from components.coatings import COATINGS
from components.orbit import Orbit
from components.thermal import Thermal
from components.thermal_env import periodic_state
from cosim.system.system import System

__all__ = ["THERMAL_STEP", "ENV_LINKS", "thermal_system", "beam_extremes", "class_figures", "exit_convergence",
           "coating_cases", "run_thermal"]

#: The scenario's thermal (and orbit) step (s): the eclipse-exit temperature is converged to
#: 0.05 K there (:func:`exit_convergence`, docs/orbit.md).
THERMAL_STEP = 1.0
#: The orbit -> thermal links (each is extrapolated and given to the thermal with its slope).
ENV_LINKS: list[tuple[str, str]] = [
    ("orbit.sun_dir", "thermal.sun_dir"),
    ("orbit.shadow", "thermal.shadow"),
    ("orbit.nadir", "thermal.nadir_dir"),
    ("orbit.q_ir", "thermal.q_ir"),
    ("orbit.q_albedo", "thermal.q_albedo"),
    ("orbit.earth_radius_angle", "thermal.earth_radius_angle"),
]


def thermal_system(orbit: dict[str, Any], thermal: dict[str, Any], thermal_step: float = THERMAL_STEP,
                   stop_time: float | None = None, macro_step: float = 0.1, record_dt: float = 10.0,
                   extrapolation: str = "linear") -> System:
    """The orbit and the thermal alone (fixed attitude ``orbit['q']``), coupled as in the scenario."""
    o = Orbit(**{k: v for k, v in orbit.items() if k != "q"})
    if stop_time is None:
        stop_time = 10.0 * round(o.period() / 10.0)
    m = max(1, round(thermal_step / macro_step))
    s = System(stop_time=stop_time, macro_step=macro_step, algorithm="gauss-seidel", order=["orbit", "thermal"],
               record_every=max(1, round(record_dt / macro_step)), name="orbit_thermal",
               record=["thermal.T_mean", "thermal.T_y", "thermal.T_z", "orbit.shadow"],
               algorithm_options={"extrapolation": extrapolation})
    s.add("orbit", model="Orbit", parameters=orbit, step_multiple=m)
    s.add("thermal", model="Thermal", parameters=thermal, step_multiple=m)
    for a, b in ENV_LINKS:
        s.connect(a, b)
    return s


def run_thermal(orbit: dict[str, Any], thermal: dict[str, Any], **kw: Any) -> Any:
    """Run :func:`thermal_system` in process; the :class:`~cosim.core.result.RunResult`."""
    with thermal_system(orbit, thermal, **kw).build("inprocess") as ex:
        return ex.run()


def _cols(r: Any, base: str) -> np.ndarray:
    n = 1
    while f"{base}[{n + 1}]" in r.columns:
        n += 1
    return np.column_stack([r.column(f"{base}[{i}]") for i in range(1, n + 1)])


def beam_extremes(t: np.ndarray, T: np.ndarray, Ty: np.ndarray, Tz: np.ndarray,
                  t_from: float = -math.inf) -> dict[str, Any]:
    """Coldest and hottest beam: of ``T_mean`` and of the surface ``T_mean -+ |(T_y, T_z)|`` (module docstring).

    Parameters
    ----------
    t : ndarray (m,)
        Times (s).
    T, Ty, Tz : ndarray (m, n_beams)
        The thermal outputs.
    t_from : float
        Only rows at or after this time.

    Returns
    -------
    dict
        ``{"T_beam_min_K": {...}, "T_beam_max_K": {...}}``, each with ``mean`` and ``surface``
        entries ``{"K", "beam" (1-based), "t_s"}``.
    """
    sel = t >= t_from
    t, T = t[sel], T[sel]
    amp = np.hypot(Ty[sel], Tz[sel])

    def at(a: np.ndarray, k: int) -> dict[str, Any]:
        i, j = np.unravel_index(k, a.shape)
        return {"K": float(a[i, j]), "beam": int(j) + 1, "t_s": float(t[i])}

    lo, hi = T - amp, T + amp
    return {"T_beam_min_K": {"mean": at(T, int(np.argmin(T))), "surface": at(lo, int(np.argmin(lo)))},
            "T_beam_max_K": {"mean": at(T, int(np.argmax(T))), "surface": at(hi, int(np.argmax(hi)))}}


def class_figures(t: np.ndarray, T: np.ndarray, Ty: np.ndarray, Tz: np.ndarray,
                  t_exit: float | None) -> dict[str, Any]:
    """The orbit report's thermal figures: class-mean extremes, the tubes at eclipse exit, per-beam extremes."""
    from components.structure.geometry import BEAM_CLASSES, hoop_truss

    truss = hoop_truss(T.shape[1] // 4, 2.0, 2.0)
    k_exit = int(np.argmin(np.abs(t - t_exit))) if t_exit is not None else len(t) - 1
    mins, maxs, at_exit = {}, {}, {}
    for c, name in enumerate(BEAM_CLASSES):
        sel = truss.beam_class == c
        mean = T[:, sel].mean(axis=1)
        mins[name] = float(mean.min())
        maxs[name] = float(mean.max())
        at_exit[name] = {"T_mean_K": float(T[k_exit, sel].mean()),
                         "T_pert_K": float(np.hypot(Ty[k_exit, sel], Tz[k_exit, sel]).mean())}
    return {"T_mean_min_K": mins, "T_mean_max_K": maxs, "tubes_at_eclipse_exit": at_exit,
            **beam_extremes(t, T, Ty, Tz)}


def _orbit_params(params: dict[str, dict[str, Any]]) -> dict[str, Any]:
    return dict(params["orbit"])


def exit_convergence(params: dict[str, dict[str, Any]], pen_exit: float,
                     steps: Sequence[float] = (10.0, 5.0, 2.0, 1.0, 0.5), default_step: float = THERMAL_STEP,
                     held: bool = True) -> dict[str, Any]:
    """Temperatures just after eclipse exit against the thermal step (orbit + thermal runs).

    From the scenario's orbit-periodic state (``params['thermal']``) each run covers the orbit
    up to ``t_probe``, the first multiple of 10 s after the penumbra exit (a time on every
    step's grid, so no interpolation in time); ``pen_exit`` is the penumbra exit (s,
    :func:`hooptruss.orbit_scenario.shadow_transitions`). Reported per step: the four class means of
    ``T_mean`` there and the largest difference of any beam's ``T_mean`` from the finest
    step's; ``held`` adds the same for the zero-order hold (no input derivatives, the thermal
    holding the shadow of its step's start: the scheme before the ramps).
    """
    from components.structure.geometry import BEAM_CLASSES, hoop_truss

    orbit = _orbit_params(params)
    t_probe = 10.0 * math.ceil(pen_exit / 10.0 + 1e-9)
    truss = hoop_truss(16, 2.0, 2.0)

    def probe(h: float, extrapolation: str) -> np.ndarray:
        r = run_thermal(orbit, params["thermal"], thermal_step=h, stop_time=t_probe, extrapolation=extrapolation)
        k = int(np.argmin(np.abs(r.time - t_probe)))
        return _cols(r, "thermal.T_mean")[k]

    def table(extrapolation: str) -> dict[str, Any]:
        rows = {h: probe(h, extrapolation) for h in steps}
        fine = rows[min(steps)]
        out = {}
        for h, T in rows.items():
            out[f"{h:g}"] = {"class_mean_K": {n: float(T[truss.beam_class == c].mean())
                                              for c, n in enumerate(BEAM_CLASSES)},
                             "max_beam_diff_from_finest_K": float(np.abs(T - fine).max())}
        return out

    ramps = table("linear")
    s = sorted(steps)
    res: dict[str, Any] = {
        "t_probe_s": t_probe, "penumbra_exit_s": pen_exit, "default_step_s": default_step,
        "temperature": "T_mean of every beam at t_probe (class means shown)",
        "ramps": ramps,
        "finest_two_max_beam_diff_K": ramps[f"{s[1]:g}"]["max_beam_diff_from_finest_K"],
        "default_max_beam_diff_from_finest_K": ramps[f"{default_step:g}"]["max_beam_diff_from_finest_K"]
        if f"{default_step:g}" in ramps else None,
    }
    if held:
        res["held"] = table("constant")
    return res


def coating_cases(params: dict[str, dict[str, Any]], pen_exit: float | None, coatings: Sequence[str] | None = None,
                  thermal_step: float = THERMAL_STEP) -> dict[str, Any]:
    """The orbit report's thermal figures per named coating (thermal-only runs, module docstring).

    Each coating's run starts from its own orbit-periodic state (:func:`periodic_state`) and covers one orbit;
    the figures are those of :func:`class_figures` (the tubes at ``pen_exit``, s).
    """
    orbit = _orbit_params(params)
    out: dict[str, Any] = {}
    for name in coatings or list(COATINGS):
        base = {k: v for k, v in params["thermal"].items() if k not in ("T_mean0", "T_y0", "T_z0", "T_init")}
        base["coating"] = name
        x, _ = periodic_state(Thermal(**base), Orbit(**orbit), macro_step=10.0, tol=1e-6)
        th = {**base, "T_init": "given", "T_mean0": x[0].tolist(), "T_y0": x[1].tolist(), "T_z0": x[2].tolist()}
        r = run_thermal(orbit, th, thermal_step=thermal_step, record_dt=thermal_step)
        t = r.time
        T, Ty, Tz = _cols(r, "thermal.T_mean"), _cols(r, "thermal.T_y"), _cols(r, "thermal.T_z")
        out[name] = {"alpha_s": COATINGS[name][0], "eps": COATINGS[name][1],
                     **class_figures(t, T, Ty, Tz, pen_exit)}
    return out
