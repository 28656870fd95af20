"""The model-exchange interface of FMI 2.0 and 3.0 FMUs in a folder (e.g. the Modelica Reference FMUs
built from source) run by the master against ``fmpy.simulate_fmu(..., fmi_type='ModelExchange',
solver='CVode')`` on the same grid.

    python benchmarks/reference_fmus_me.py DIR [DIR ...] [--method CVODE] [--rtol 1e-6] [--skip NAME ...]
        [--fmusim PATH]

Each FMU with a model-exchange interface is one member (``interface = "model-exchange"``) run from
its DefaultExperiment (the macro step is its step size, the output interval of fmpy's run); both
integrators use ``--rtol`` (default: the DefaultExperiment tolerance, else 1e-6). fmpy records every
event twice (before and after); the grid rows are compared (the last row of a repeated time). For
each FMU: rows, the largest difference of every numeric output relative to that output's scale
(max |fmpy|, 1 where it is 0), and the event times: ours
(:attr:`cosim.slaves.me.FMU2MESlave.event_times`) against fmpy's repeated rows (largest difference).
The acceptance: every column within 1e-4 of its scale, event times within 1e-3 s.

``--fmusim PATH`` compares the same run also against the Reference FMUs' own simulator
(``fmusim --interface-type me --solver cvode``, same tolerance and output interval): its CSV's grid
rows (the last row of a repeated time: fmusim records an event before and after its update, and
at an event that requests termination the values after the update, as our master does, where
fmpy keeps those before it) and its events (repeated times), with the same acceptance.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def _grid_diff(t: np.ndarray, columns: dict[str, np.ndarray], ours: object, outputs: list[str],
               h: float, events: list[float]) -> tuple[float, str, float, int, int]:
    """A reference run's grid rows against ours: (worst difference / scale, its column, event time diff,
    our events, the reference's events: its repeated times)."""
    last = np.concatenate([np.diff(t) > 0, [True]])
    grid = last & np.isin(np.round(t / h), np.round(ours.time / h)) & (np.abs(t / h - np.round(t / h)) < 1e-9) \
        & (t <= ours.time[-1] + 1e-9 * h)
    worst, where = 0.0, "-"
    for name in outputs:
        r = np.asarray(columns[name], dtype=float)[grid]
        o = ours.column(f"m.{name}")
        if len(r) != len(o):
            return np.inf, f"{name}: {len(r)} rows in the reference run", np.nan, 0, 0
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
    return worst, where, ev, len(ours_events), len(ref_events)


def _fmusim(exe: str, fmu: Path, tol: float, h: float, outputs: list[str]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """fmusim's model-exchange CVode run of ``fmu``: its time column and the outputs' columns."""
    import csv
    import subprocess
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "fmusim.csv"
        cmd = [exe, "--interface-type", "me", "--solver", "cvode", "--tolerance", repr(tol),
               "--output-interval", repr(h), "--output-file", str(out)]
        for name in outputs:
            cmd += ["--output-variable", name]
        subprocess.run(cmd + [str(fmu)], check=True, capture_output=True)
        with open(out, newline="") as f:
            rows = list(csv.reader(f))
    head, data = rows[0], np.array([[float(x) for x in r] for r in rows[1:]])
    return data[:, head.index("time")], {n: data[:, head.index(n)] for n in outputs}


def _compare(fmu: Path, method: str, rtol: float | None,
             fmusim: str | None = None) -> tuple[int, float, str, float, int, int, tuple | None]:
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
    worst, where, ev, n_ours, n_ref = _grid_diff(ref["time"], {n: ref[n] for n in outputs}, ours, outputs, h, events)
    versus = None
    if fmusim is not None:
        t, cols = _fmusim(fmusim, fmu, tol, h, outputs)
        versus = _grid_diff(t, cols, ours, outputs, h, events)
    return len(ours.time), worst, where, ev, n_ours, n_ref, versus


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("folder", nargs="+")
    ap.add_argument("--method", default=None, help="the member's solver (default: CVODE where installed, else BDF)")
    ap.add_argument("--rtol", type=float, default=None)
    ap.add_argument("--skip", action="append", default=[], help="skip the FMU of this name (repeatable)")
    ap.add_argument("--fmusim", metavar="PATH", help="also compare against this fmusim executable's CVode run")
    args = ap.parse_args()
    from fmpy import read_model_description

    from cosim.slaves.me_solver import default_method

    method = args.method or default_method()
    print(f"solver {method}; fmpy CVode" + ("; fmusim CVode" if args.fmusim else ""))
    extra = " vs fmusim: max diff / scale (column) | events ours / fmusim | max event time diff (s) | ok |"
    print("| FMU | FMI | rows | max diff / scale (column) | events ours / fmpy | max event time diff (s) | ok |"
          + (extra if args.fmusim else ""))
    print("|---|---|---|---|---|---|---|" + ("---|---|---|---|" if args.fmusim else ""))
    bad = 0
    for fmu in sorted(f for folder in args.folder for f in Path(folder).glob("*.fmu")):
        if fmu.stem in args.skip:
            continue
        md = read_model_description(str(fmu))
        if md.modelExchange is None or md.fmiVersion not in ("2.0", "3.0"):
            continue
        rows, worst, where, ev, n_ours, n_ref, versus = _compare(fmu, method, args.rtol, args.fmusim)
        ok = worst <= 1e-4 and ev <= 1e-3 and n_ours == n_ref
        bad += not ok
        line = (f"| {fmu.stem} | {md.fmiVersion} | {rows} | {worst:.2e} ({where}) | {n_ours} / {n_ref} | {ev:.2e} | "
                f"{'yes' if ok else 'NO'} |")
        if versus is not None:
            w2, where2, ev2, _, n2 = versus
            ok2 = w2 <= 1e-4 and ev2 <= 1e-3 and n_ours == n2
            bad += not ok2
            line += f" {w2:.2e} ({where2}) | {n_ours} / {n2} | {ev2:.2e} | {'yes' if ok2 else 'NO'} |"
        print(line)
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
