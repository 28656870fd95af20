"""The model-exchange interface of FMI 2.0 and 3.0 FMUs in a folder (e.g. the Modelica Reference FMUs
built from source) run by the master against ``fmpy.simulate_fmu(..., fmi_type='ModelExchange',
solver='CVode')`` on the same grid.

    python benchmarks/reference_fmus_me.py DIR [DIR ...] [--method CVODE] [--rtol 1e-6] [--skip NAME ...]

Each FMU with a model-exchange interface is one member (``interface = "model-exchange"``) run from
its DefaultExperiment (the macro step is its step size, the output interval of fmpy's run); both
integrators use ``--rtol`` (default: the DefaultExperiment tolerance, else 1e-6). fmpy records every
event twice (before and after); the grid rows are compared (the last row of a repeated time). For
each FMU: rows, the largest difference of every numeric output relative to that output's scale
(max |fmpy|, 1 where it is 0), and the event times: ours
(:attr:`cosim.slaves.me.FMU2MESlave.event_times`) against fmpy's repeated rows (largest difference).
The acceptance: every column within 1e-4 of its scale, event times within 1e-3 s.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def _compare(fmu: Path, method: str, rtol: float | None) -> tuple[int, float, str, float, int, int]:
    from fmpy import read_model_description, simulate_fmu

    from cosim import System

    md = read_model_description(str(fmu))
    de = md.defaultExperiment
    tol = rtol or (de.tolerance if de is not None and de.tolerance else 1e-6)
    s = System(name="m", isolate=False)
    s.add("m", fmu=fmu, interface="model-exchange", solver={"method": method, "rtol": tol})
    with s.build("fmu") as ex:
        ours = ex.run()
        events = ex.slaves["m"].event_times
    h = float(ours.time[1] - ours.time[0])
    outputs = [v.name for v in md.modelVariables if v.causality == "output" and v.type in
               ("Real", "Float64", "Float32", "Integer", "Int32", "Boolean")]
    outputs = [n for n in outputs if f"m.{n}" in ours.columns]  # (an FMI 3 <Alias> is not a column)
    ref = simulate_fmu(str(fmu), fmi_type="ModelExchange", solver="CVode", relative_tolerance=tol,
                       output_interval=h, output=outputs)
    t = ref["time"]
    last = np.concatenate([np.diff(t) > 0, [True]])
    grid = last & np.isin(np.round(t / h), np.round(ours.time / h)) & (np.abs(t / h - np.round(t / h)) < 1e-9) \
        & (t <= ours.time[-1] + 1e-9 * h)
    worst, where = 0.0, "-"
    for name in outputs:
        r = np.asarray(ref[name], dtype=float)[grid]
        o = ours.column(f"m.{name}")
        if len(r) != len(o):
            return len(o), np.inf, f"{name}: {len(r)} rows in fmpy's run", np.nan, 0, 0
        scale = float(np.max(np.abs(r))) or 1.0
        d = float(np.max(np.abs(o - r))) / scale
        if d > worst:
            worst, where = d, name
    ref_events = np.unique(t[:-1][np.diff(t) == 0])
    ours_events = np.unique(np.round(np.asarray(events), 12))
    ours_events = ours_events[ours_events > float(ours.time[0])]
    ref_events = ref_events[ref_events > float(t[0])]
    n = min(len(ref_events), len(ours_events))
    ev = float(np.max(np.abs(ref_events[:n] - ours_events[:n]))) if n else 0.0
    return len(ours.time), worst, where, ev, len(ours_events), len(ref_events)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("folder", nargs="+")
    ap.add_argument("--method", default=None, help="the member's solver (default: CVODE where installed, else BDF)")
    ap.add_argument("--rtol", type=float, default=None)
    ap.add_argument("--skip", action="append", default=[], help="skip the FMU of this name (repeatable)")
    args = ap.parse_args()
    from fmpy import read_model_description

    from cosim.slaves.me_solver import default_method

    method = args.method or default_method()
    print(f"solver {method}; fmpy CVode")
    print("| FMU | FMI | rows | max diff / scale (column) | events ours / fmpy | max event time diff (s) | ok |")
    print("|---|---|---|---|---|---|---|")
    bad = 0
    for fmu in sorted(f for folder in args.folder for f in Path(folder).glob("*.fmu")):
        if fmu.stem in args.skip:
            continue
        md = read_model_description(str(fmu))
        if md.modelExchange is None or md.fmiVersion not in ("2.0", "3.0"):
            continue
        rows, worst, where, ev, n_ours, n_ref = _compare(fmu, method, args.rtol)
        ok = worst <= 1e-4 and ev <= 1e-3 and n_ours == n_ref
        bad += not ok
        print(f"| {fmu.stem} | {md.fmiVersion} | {rows} | {worst:.2e} ({where}) | {n_ours} / {n_ref} | {ev:.2e} | "
              f"{'yes' if ok else 'NO'} |")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
