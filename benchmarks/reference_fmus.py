"""Every FMI 2.0 and 3.0 CS FMU in a folder (e.g. the Modelica Reference FMUs built from source) through
``cosim run`` with default settings, against ``fmpy.simulate_fmu`` on the same grid.

    python benchmarks/reference_fmus.py DIR [DIR ...] [--tol 1e-9] [--skip NAME ...]

(``--skip Roberts``: the Reference FMU Roberts is a stiff test with stopTime 1e8 s and no step
size, i.e. 1e11 steps at the master's default macro step; it is not one of the acceptance FMUs.)

FMI 3 array outputs (fmpy: one column of shape ``(n,)`` or ``(n, m)``) are compared element by
element with our ``m.y[1]`` .. (``m.A[1,1]`` ..) columns, in row-major order. FMUs without a
co-simulation interface or with Clocks are listed with the one-line error ``cosim run`` gives.

For each FMU a one-member system file with no times (so the FMU's DefaultExperiment applies) runs
with Jacobi and Gauss-Seidel; fmpy simulates with output_interval = the macro step used. Prints a
markdown table: rows, last time, max |difference| over every numeric output, the String outputs'
agreement, and whether both met the tolerance. Nothing of the FMUs is kept.
"""

from __future__ import annotations

import argparse
import csv
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np


def _read(path: Path) -> tuple[list[str], list[list[str]]]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("folder", nargs="+")
    ap.add_argument("--tol", type=float, default=1e-9)
    ap.add_argument("--skip", action="append", default=[], help="skip the FMU of this name (repeatable)")
    args = ap.parse_args()
    from fmpy import read_model_description, simulate_fmu

    from cosim.slaves.fmi3 import element_names

    print("| FMU | FMI | algorithm | rows | last t | outputs | max abs diff | strings equal | ok |")
    print("|---|---|---|---|---|---|---|---|---|")
    bad = 0
    for fmu in sorted(f for folder in args.folder for f in Path(folder).glob("*.fmu")):
        if fmu.stem in args.skip:
            continue
        md = read_model_description(str(fmu))
        if md.fmiVersion not in ("2.0", "3.0"):
            continue
        if md.coSimulation is None or any(v.type == "Clock" for v in md.modelVariables):
            with tempfile.TemporaryDirectory() as tmp:
                toml = Path(tmp) / "s.toml"
                toml.write_text(f'[components.m]\nfmu = "{fmu.resolve()}"\n')
                p = subprocess.run([sys.executable, "-m", "cosim", "run", str(toml), "--quiet",
                                    "--csv", str(Path(tmp) / "x.csv")], capture_output=True, text=True)
            print(f"| {fmu.stem} | {md.fmiVersion} | - | - | - | - | not supported (exit {p.returncode}): "
                  f"{p.stderr.strip()[-150:]} | - | - |")
            continue
        with tempfile.TemporaryDirectory() as tmp:
            tmp = Path(tmp)
            toml = tmp / "s.toml"
            toml.write_text(f'[components.m]\nfmu = "{fmu.resolve()}"\n')
            for alg in ("jacobi", "gauss-seidel"):
                out = tmp / f"{alg}.csv"
                p = subprocess.run([sys.executable, "-m", "cosim", "run", str(toml), "--algorithm", alg,
                                    "--csv", str(out), "--quiet"], capture_output=True, text=True)
                if p.returncode != 0:
                    print(f"| {fmu.stem} | {md.fmiVersion} | {alg} | - | - | - | exit {p.returncode}: {p.stderr.strip()[-120:]} | - | no |")
                    bad += 1
                    continue
                head, rows = _read(out)
                t = np.array([float(r[0]) for r in rows])
                h = float(t[1] - t[0])
                de = md.defaultExperiment
                ref = simulate_fmu(str(fmu), start_time=float(de.startTime or 0.0) if de else 0.0,
                                   stop_time=float(t[-1]) if not (de and de.stopTime) else float(de.stopTime),
                                   output_interval=h)
                n = min(len(t), len(ref))
                tdiff = np.max(np.abs(ref["time"][:n] - t[:n])) if n else np.inf
                worst, strings, outs = tdiff, True, 0
                for name in ref.dtype.names[1:]:
                    shape = ref.dtype[name].shape
                    refcol = ref[name][:n].reshape(n, -1) if shape else ref[name][:n].reshape(n, 1)
                    for k, elem in enumerate(element_names(name, shape)):
                        col = head.index(f"m.{elem}") if f"m.{elem}" in head else None
                        if col is None:
                            continue
                        outs += 1
                        ours = [r[col] for r in rows[:n]]
                        if refcol.dtype.kind in "OSU":
                            strings &= [str(x) for x in refcol[:, k]] == ours
                            continue
                        d = np.max(np.abs(np.array(ours, dtype=float) - refcol[:, k].astype(float)))
                        worst = max(worst, d)
                ok = len(t) == len(ref) and worst <= args.tol and strings
                bad += not ok
                print(f"| {fmu.stem} | {md.fmiVersion} | {alg} | {len(t)} (fmpy {len(ref)}) | {t[-1]:g} | {outs} | {worst:.3g} | "
                      f"{'yes' if strings else 'NO'} | {'yes' if ok else 'NO'} |", flush=True)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
