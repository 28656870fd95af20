"""An exported SSP archive run by libcosim (libcosimpy) against our own run of it, row by row.

    python benchmarks/ssp_libcosim.py SYSTEM.toml --python PY [--stop-time S] [--tol 1e-12]

``cosim export-ssp`` writes the system (with the Jacobi algorithm, libcosim's fixed-step
algorithm) as an SSP archive; our master runs that archive (``cosim.system.ssp.read_ssp``), and libcosim
runs the same archive through ``CosimExecution.from_ssp_file`` in the Python ``PY`` (one with
libcosimpy, numpy and scipy: our FMUs run Python inside their host), reading every recorded Real
and Integer column after each recorded step. It takes libcosim's base step and step multiples
from the archive's OSP annotations and the parameter values from its SSV files, so nothing is
passed by hand. Prints the largest difference per component and writes them as JSON beside the
archive (``--out``). libcosim records after each step, so the row at the start time is not
compared.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

_CHILD = r"""
import json, os, sys
import numpy as np
from libcosimpy.CosimEnums import CosimVariableType
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimObserver import CosimObserver

ssp, columns, n_rows, every, out = sys.argv[1], json.loads(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), sys.argv[5]
ex = CosimExecution.from_ssp_file(ssp_path=ssp)
obs = CosimObserver.create_last_value()
ex.add_observer(obs)
index = {i.name.decode(): i.index for i in ex.slave_infos()}
refs = {n: {v.name.decode(): (v.reference, v.type) for v in ex.slave_variables(i)} for n, i in index.items()}
plan = []
for col in columns:
    comp, _, var = col.partition(".")
    ref, typ = refs[comp][var]
    read = {CosimVariableType.REAL.value: obs.last_real_values, CosimVariableType.INTEGER.value: obs.last_integer_values,
            CosimVariableType.BOOLEAN.value: obs.last_boolean_values}.get(getattr(typ, "value", typ))
    if read is None:
        raise SystemExit(f"column {col}: libcosim type {typ} is not compared")
    plan.append((index[comp], ref, read))
rows = np.empty((n_rows, len(columns)))
for r in range(n_rows):
    ex.step(every)
    for j, (i, ref, read) in enumerate(plan):
        rows[r, j] = read(i, [ref])[0]
np.save(out, rows)
sys.stdout.flush()
os._exit(0)  # pythonfmu's binary can abort at exit (a use-after-free in its exit code)
"""


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("system", help="system TOML file")
    ap.add_argument("--python", required=True, help="a Python with libcosimpy, numpy and scipy")
    ap.add_argument("--stop-time", type=float, help="shorter run (s)")
    ap.add_argument("--tol", type=float, default=1e-12)
    ap.add_argument("--out", help="JSON of the differences (default: next to the archive)")
    args = ap.parse_args()

    from cosim.system.ssp import read_ssp, write_ssp
    from cosim.system.system import System

    with tempfile.TemporaryDirectory() as tmp:
        system = System.from_toml(args.system)
        system.algorithm, system.order = "jacobi", None
        if args.stop_time is not None:
            system.stop_time = args.stop_time
        ssp = Path(tmp) / f"{system.name}.ssp"
        write_ssp(system, ssp)
        ours = read_ssp(ssp)
        with ours.build(master="fmu") as ex:
            result = ex.run()
        columns = result.columns
        every = ours.record_every
        n_rows = len(result.time) - 1
        npy = Path(tmp) / "libcosim.npy"
        p = subprocess.run([args.python, "-c", _CHILD, str(ssp), json.dumps(columns), str(n_rows), str(every),
                            str(npy)], capture_output=True, text=True, timeout=3600)
        if p.returncode != 0 or not npy.exists():
            print(f"libcosim run failed (exit {p.returncode}): {p.stderr.strip()[-2000:]}", file=sys.stderr)
            return 1
        theirs = np.load(npy)
    diff = np.abs(theirs - result.values[1:])
    per_comp: dict[str, float] = {}
    for j, c in enumerate(columns):
        comp = c.partition(".")[0]
        per_comp[comp] = max(per_comp.get(comp, 0.0), float(np.max(diff[:, j])))
    worst = max(per_comp.values())
    print(f"{system.name}: {n_rows} rows of {len(columns)} columns to t={result.time[-1]:g} s, "
          f"Jacobi, macro step {ours.macro_step:g} s")
    print("| component | max abs diff (libcosim - cosim) |")
    print("|---|---|")
    for comp, d in per_comp.items():
        print(f"| {comp} | {d:.3g} |")
    ok = worst <= args.tol
    print(f"largest {worst:.3g}: {'within' if ok else 'OVER'} {args.tol:g}")
    out = Path(args.out) if args.out else Path(f"{system.name}_ssp_libcosim.json")
    out.write_text(json.dumps({"system": system.name, "rows": n_rows, "columns": len(columns),
                               "stop_time": float(result.time[-1]), "max_abs_diff": per_comp,
                               "tol": args.tol, "ok": ok}, indent=1) + "\n")
    print(f"wrote {out}")
    return 0 if ok else 1


if __name__ == "__main__":
    code = main()
    from cosim.slaves.fmu import exit_without_teardown

    exit_without_teardown(code)
