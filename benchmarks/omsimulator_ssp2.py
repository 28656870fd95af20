"""SSP 2.0 archives written by OMSimulator, run in OMSimulator and in ``cosim run``, compared column by
column on the same grid.

    python benchmarks/omsimulator_ssp2.py OMS_PREFIX FMU_DIR [--testsuite OMS_SRC/testsuite]
        [--step H ...] [--tol 1e-9] [--diagnose] [--json benchmarks/results/omsimulator_ssp2.json]
        [--keep DIR] [--write-readme]

``OMS_PREFIX`` is an OMSimulator installation built from source (``cmake --build BUILD --target
install``: a ``lib/`` folder, e.g. ``lib/x86_64-linux-gnu``, holds ``libOMSimulator.so`` and the Python
package ``OMSimulator``);
``FMU_DIR`` holds the Modelica Reference FMUs (FMI 2.0 co-simulation: ``VanDerPol.fmu``,
``Feedthrough.fmu``). Nothing of OMSimulator is imported here: its Python package runs in a child
process (this interpreter, ``PYTHONPATH`` that ``lib/`` folder), which

* builds VanDerPol (mu = 1.5) -> Feedthrough (``x0`` -> ``Float64_continuous_input``, ``x1`` ->
  ``Float64_discrete_input``) with OMSimulator's ``SSP`` API and exports it (OMSimulator 3 writes
  SSD version 2.0);
* with ``--testsuite``, zips each of OMSimulator's test-suite SSP folders whose FMUs carry Linux
  binaries (``embrace`` and ``embrace_TwoConf`` with their ``.ssm`` parameter mappings, the PI
  controller parts ``import_export_parameters1..3``, ``toplevelparameter1..2``), reads it with
  ``SSP(path)`` and exports it again with OMSimulator's writer (SSD version 2.0; SSV and SSM files
  are copied as they are);
* runs each written archive in OMSimulator at each fixed step ``--step`` (default 1e-3 s and
  2^-10 s, a step whose multiples are exact in binary), MAT result file.

Then ``cosim run ARCHIVE --macro-step STEP --stop-time T --record ALL --csv F`` runs the same
archive here (an OMSimulator 3 archive carries no step size; ``ALL``: every connector of every
component, as OMSimulator's result has them). With ``--diagnose``, a row that is not within the
tolerance is run again with ``--tolerance 1e-4`` (every FMU's ``fmi2SetupExperiment`` given the
tolerance OMSimulator's master gives it), to tell that cause apart (README section). OMSimulator's MAT result (full double precision; its
CSV has 12 digits) is read at the last sample of each time (it writes a time twice: before and
after its inputs are updated at that time); its column
``SYSTEM.A.B.v`` is compared with our ``A.B.v`` (nested systems flattened by both). For each archive
the table gives rows, the number of common columns, the largest |difference| divided by the
column's scale (max |OMSimulator's value|, 1 when that is 0) and whether it is within ``--tol``.
This is validation of our master against an independent implementation of the same co-simulation:
OMSimulator's fixed-step ``wc`` master with co-simulation members steps every FMU to t + h and then
sets the inputs in the connection graph's order, which is our Jacobi (values moved in the graph's
order). Exit status 1 when a default run (not a diagnostic one) is not within the tolerance.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "omsimulator_ssp2.json"
README = ROOT / "benchmarks" / "README.md"
SECTION = "## OMSimulator: SSP 2.0 archives"
#: OMSimulator's test-suite SSP folders whose FMUs have Linux binaries in the source tree.
TESTSUITE = ("embrace", "embrace_TwoConf", "import_export_parameters1", "import_export_parameters2",
             "import_export_parameters3", "toplevelparameter1", "toplevelparameter2")
#: Test-suite archives whose SSVs give values in units they do not define (``unit="[m]"``, the
#: set defining ``m``): also run with those references edited to the defined names.
UNBRACKET = ("embrace", "embrace_TwoConf")

#: The child process (one per archive): OMSimulator's Python API only. argv: job JSON file.
DRIVER = r'''
import json, re, sys, zipfile
from pathlib import Path
from OMSimulator import SSP, CRef, Settings
Settings.suppressPath = True
job = json.loads(Path(sys.argv[1]).read_text())
out = {}
for case in [job["case"]]:
    ssp = Path(case["archive"])
    if case["kind"] == "vdp":
        m = SSP()
        fmus = case["fmus"]
        m.addResource(fmus + "/VanDerPol.fmu", new_name="resources/VanDerPol.fmu")
        m.addResource(fmus + "/Feedthrough.fmu", new_name="resources/Feedthrough.fmu")
        m.addComponent(CRef("default", "VanDerPol"), "resources/VanDerPol.fmu")
        m.addComponent(CRef("default", "Feedthrough"), "resources/Feedthrough.fmu")
        m.setValue(CRef("default", "VanDerPol", "mu"), 1.5)
        m.addConnection(CRef("default", "VanDerPol", "x0"), CRef("default", "Feedthrough", "Float64_continuous_input"))
        m.addConnection(CRef("default", "VanDerPol", "x1"), CRef("default", "Feedthrough", "Float64_discrete_input"))
        m.activeVariant.stopTime = case["stop"]
        m.export(str(ssp))
    else:
        src = Path(case["folder"])
        v1 = ssp.with_name(ssp.stem + "-1.0.ssp")
        with zipfile.ZipFile(v1, "w", zipfile.ZIP_DEFLATED) as z:
            for f in sorted(src.rglob("*")):
                if not f.is_file():
                    continue
                if case.get("unbracket") and f.suffix == ".ssv":  # unit="[m]" -> unit="m"
                    z.writestr(f.relative_to(src).as_posix(),
                               re.sub(r'unit="\[([^\]"]*)\]"', r'unit="\1"', f.read_text(encoding="utf-8")))
                else:
                    z.write(f, f.relative_to(src).as_posix())
        m = SSP(str(v1))
        m.export(str(ssp))  # every SSD is written again by OMSimulator's writer (SSD.dirty is always True)
    version = zipfile.ZipFile(ssp).read("SystemStructure.ssd").decode().split('version="')[1].split('"')[0]
    out[case["name"]] = {"ssd_version": version}
    for step, result in zip(case["steps"], case["results"]):
        try:
            m2 = SSP(str(ssp))
            inst = m2.instantiate()
            inst.setResultFile(result)
            inst.setFixedStepSize(step)
            if case.get("stop") is not None:
                inst.setStopTime(case["stop"])
            inst.initialize()
            inst.simulate()
            inst.terminate()
            inst.delete()
        except Exception as e:
            out[case["name"]]["oms_error"] = f"{type(e).__name__}: {e}"
            break
Path(job["out"]).write_text(json.dumps(out))
'''


def _connectors(archive: Path) -> list[str]:
    """``component.connector`` of every connector of every component of the archive's SSD (ours
    records them all: outputs, inputs and parameters, as OMSimulator's result file has them)."""
    import zipfile

    from lxml import etree

    root = etree.fromstring(zipfile.ZipFile(archive).read("SystemStructure.ssd"))
    ssd = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"
    out = []
    for c in root.iter(f"{ssd}Component"):
        for k in c.iter(f"{ssd}Connector"):
            if k.get("kind") in ("input", "output", "parameter", "calculatedParameter"):
                out.append(f"{c.get('name')}.{k.get('name')}")
    return out


def _last_per_time(t: np.ndarray) -> np.ndarray:
    """Indices of the last sample of each time (OMSimulator may write a time twice)."""
    return np.flatnonzero(np.append(t[1:] != t[:-1], True))


def _read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    """Our CSV: header and numeric rows (String columns as NaN)."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    data = np.array([[_num(x) for x in r] for r in rows[1:] if r], dtype=float)
    return [h.strip() for h in rows[0]], data


def _read_mat(path: Path) -> tuple[list[str], np.ndarray]:
    """OMSimulator's MAT result (OpenModelica's transposed MAT v4 layout: ``name`` columns,
    ``dataInfo`` (matrix, signed 1-based row), ``data_1`` parameters, ``data_2`` time series):
    names and one column per variable, full double precision, the last sample of each time."""
    from scipy.io import loadmat

    m = loadmat(str(path), chars_as_strings=False)
    chars, info = m["name"], m["dataInfo"]
    names = ["".join(chars[:, j]).rstrip(" \x00") for j in range(chars.shape[1])]
    d2 = m["data_2"]
    keep = _last_per_time(d2[0])
    cols = []
    for j in range(len(names)):
        which, row = int(info[0, j]), int(info[1, j])
        src = m["data_1"] if which == 1 else d2
        col = np.sign(row) * src[abs(row) - 1]
        cols.append(np.full(len(keep), col[0]) if which == 1 else col[keep])
    return names, np.column_stack(cols)


def _num(x: str) -> float:
    x = x.strip()
    if x in ("true", "false"):
        return float(x == "true")
    try:
        return float(x)
    except ValueError:
        return np.nan


def _oms_prefix(path: Path) -> Path:
    for init in sorted(path.glob("**/OMSimulator/__init__.py")):
        lib = init.parent.parent
        if (lib / "libOMSimulator.so").is_file():
            return lib
    raise SystemExit(f"{path}: no OMSimulator package beside a libOMSimulator.so (cmake --install the build)")


def _compare(oms: Path, ours: Path, tol: float) -> dict:
    oh, od = _read_mat(oms)
    wh, wd = _read_csv(ours)
    mine = {h: i for i, h in enumerate(wh)}
    n = min(len(od), len(wd))
    tdiff = float(np.max(np.abs(od[:n, 0] - wd[:n, 0]))) if n else np.inf
    worst, where, cols = 0.0, "", 0
    for j, h in enumerate(oh[1:], start=1):
        name = h.partition(".")[2]  # without OMSimulator's top system
        if name not in mine:
            continue
        a, b = od[:n, j], wd[:n, mine[name]]
        if np.all(np.isnan(a)) or np.all(np.isnan(b)):
            continue
        cols += 1
        scale = float(np.nanmax(np.abs(a))) or 1.0
        d = float(np.nanmax(np.abs(a - b))) / scale
        if np.isnan(d) or np.any(np.isnan(a) != np.isnan(b)):
            d = np.inf
        if d > worst or not where:
            worst, where = d, name
    return {"rows_oms": len(od), "rows_ours": len(wd), "t_end": float(od[-1, 0]) if len(od) else np.nan,
            "time_diff": tdiff, "columns": cols, "worst_rel": worst, "worst_column": where,
            "ok": bool(len(od) == len(wd) and tdiff <= tol and cols > 0 and worst <= tol)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("oms", type=Path, help="OMSimulator install prefix (holds lib/.../OMSimulator)")
    ap.add_argument("fmus", type=Path, help="folder with the FMI 2 Reference FMUs VanDerPol.fmu, Feedthrough.fmu")
    ap.add_argument("--testsuite", type=Path, help="OMSimulator's testsuite/ folder (source tree)")
    ap.add_argument("--step", type=float, action="append",
                    help="fixed macro step (repeatable; default 1e-3 and 2**-10 = 0.0009765625)")
    ap.add_argument("--stop", type=float, default=20.0, help="stop time of VanDerPol -> Feedthrough")
    ap.add_argument("--tol", type=float, default=1e-9)
    ap.add_argument("--diagnose", action="store_true",
                    help="also run ours with OMSimulator's fmi2SetupExperiment tolerance (1e-4) where it differs")
    ap.add_argument("--json", type=Path, default=RESULTS)
    ap.add_argument("--keep", type=Path, help="keep the archives and results in this folder")
    ap.add_argument("--write-readme", action="store_true")
    args = ap.parse_args()
    steps = args.step or [1e-3, 2.0 ** -10]
    lib = _oms_prefix(args.oms.resolve())
    with tempfile.TemporaryDirectory() as tmp_:
        tmp = (args.keep or Path(tmp_)).resolve()
        tmp.mkdir(parents=True, exist_ok=True)
        cases = [{"name": "VanDerPol -> Feedthrough (mu = 1.5)", "kind": "vdp", "fmus": str(args.fmus.resolve()),
                  "stop": args.stop}]
        if args.testsuite:
            for name in TESTSUITE:
                folder = args.testsuite.resolve() / "resources" / name
                if (folder / "SystemStructure.ssd").is_file():
                    cases.append({"name": f"testsuite {name}", "kind": "testsuite", "folder": str(folder), "stop": None})
                    if name in UNBRACKET:
                        cases.append({"name": f"testsuite {name}, SSV units '[u]' as 'u'", "kind": "testsuite",
                                      "folder": str(folder), "stop": None, "unbracket": True})
        for i, c in enumerate(cases):
            c.update(archive=str(tmp / f"case{i}.ssp"), steps=steps,
                     results=[str(tmp / f"case{i}-oms-{k}.mat") for k in range(len(steps))])
        env = dict(os.environ, PYTHONPATH=str(lib))
        info = {}
        for i, c in enumerate(cases):
            job = tmp / f"case{i}.json"
            job.write_text(json.dumps({"case": c, "out": str(tmp / f"case{i}-oms.json")}))
            p = subprocess.run([sys.executable, "-c", DRIVER, str(job)], cwd=tmp, env=env, capture_output=True,
                               text=True)
            if p.returncode != 0:
                print(p.stdout[-3000:], p.stderr[-3000:], sep="\n")
                raise SystemExit(f"{c['name']}: OMSimulator's run failed (exit {p.returncode})")
            info.update(json.loads((tmp / f"case{i}-oms.json").read_text()))
        version = subprocess.run([sys.executable, "-c", "from OMSimulator import Capi; print(Capi.getVersion())"],
                                 env=env, capture_output=True, text=True).stdout.strip().splitlines()[-1:]
        rows = []
        for i, c in enumerate(cases):
            base = {"case": c["name"], "ssd_version": info[c["name"]]["ssd_version"]}
            if "oms_error" in info[c["name"]]:
                rows.append(dict(base, step=None, run="-", ok=False,
                                 refused="by OMSimulator: " + info[c["name"]]["oms_error"]))
                continue
            for k, (step, result) in enumerate(zip(c["steps"], c["results"])):
                runs: list[tuple[str, list[str]]] = [("ours", [])]
                for label, extra in runs:
                    row = dict(base, step=step, run=label)
                    row.update(_ours(tmp / f"case{i}-{label}-{k}.csv", extra, Path(c["archive"]), Path(result), step,
                                     args.tol))
                    rows.append(row)
                    if args.diagnose and label == "ours" and not row["ok"] and "refused" not in row:
                        # OMSimulator's master gives every FMU its system's tolerance (1e-4 by default)
                        runs.append(("ours, tolerance 1e-4", ["--tolerance", "1e-4"]))
    table = _table(rows)
    print(table)
    meta = {"machine": f"{platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}",
            "omsimulator": version[0] if version else "?", "steps": steps, "tol": args.tol, "rows": rows}
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(meta, indent=1) + "\n")
    if args.write_readme:
        _write_readme(table, meta)
    return 0 if all(r["ok"] for r in rows if r["run"] in ("ours", "-")) else 1


def _ours(out: Path, extra: list[str], archive: Path, result: Path, step: float, tol: float) -> dict:
    """Run ``archive`` in ours (``cosim run ... EXTRA``, every connector recorded) and compare with
    OMSimulator's ``result``."""
    _, od = _read_mat(result)
    cmd = [sys.executable, "-m", "cosim", "run", str(archive), "--macro-step", repr(step), "--stop-time",
           repr(float(od[-1, 0])), "--record", ",".join(_connectors(archive)), "--csv", str(out), "--quiet", *extra]
    q = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if q.returncode != 0:
        return {"ok": False, "refused": q.stderr.strip().splitlines()[-1] if q.stderr.strip() else f"exit {q.returncode}"}
    return _compare(result, out, tol)


def _table(rows: list[dict]) -> str:
    out = ["| archive (written by OMSimulator) | SSD | step (s) | run | rows (OMSimulator / ours) | last t | "
           "columns | max abs diff / scale | column | max time diff (s) | ok |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        step = "-" if r.get("step") is None else f"{r['step']:.10g}"
        if "refused" in r:
            out.append(f"| {r['case']} | {r['ssd_version']} | {step} | {r['run']} | - | - | - | "
                       f"refused: {r['refused'][:170]} | - | - | no |")
            continue
        out.append(f"| {r['case']} | {r['ssd_version']} | {step} | {r['run']} | {r['rows_oms']} / {r['rows_ours']} | "
                   f"{r['t_end']:g} | {r['columns']} | {r['worst_rel']:.3g} | {r['worst_column']} | "
                   f"{r['time_diff']:.2g} | {'yes' if r['ok'] else 'NO'} |")
    return "\n".join(out)


def _write_readme(table: str, meta: dict) -> None:
    text = README.read_text()
    body = (f"{SECTION}\n\n`python benchmarks/omsimulator_ssp2.py OMS_PREFIX FMU_DIR --testsuite "
            f"OMS_SRC/testsuite --diagnose --write-readme` ({meta['omsimulator']}, built from source; fixed "
            f"steps {', '.join(f'{h:.10g}' for h in meta['steps'])} s in both masters; tolerance {meta['tol']:g} "
            f"relative to each column's scale). Measured on {meta['machine']}.\n\n{table}\n{NOTES}")
    if SECTION in text:
        head, _, rest = text.partition(SECTION)
        nxt = rest.find("\n## ")
        text = head + body + (rest[nxt:] if nxt >= 0 else "")
    else:
        text = text.rstrip("\n") + "\n\n" + body
    README.write_text(text)


#: What the table shows (the README section's text after the table).
NOTES = """
The OMSimulator measured is commit acb56d9d (2025-11-14; its version string says `unknown` when
built from an exported tree), the newest one whose pinned 3rdParty submodule (1168b8e) was at hand:
the newest commit, 2940ef11, pins 3rdParty d7d3a4e with SUNDIALS 7.8 (`oms::3rd::sundials::kinsol`,
`SUNContext`), which the 3rdParty at hand (SUNDIALS 5.4.0) does not provide. Built with
`cmake -S SRC -B BUILD -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_INSTALL_PREFIX=PREFIX` and
`cmake --build BUILD --target install -- -j2` (17 min on 2 shared cores); `OMS_PREFIX` = PREFIX,
`FMU_DIR` = the FMI 2.0 Reference FMUs built from source.

Every archive is SSP 2.0 as OMSimulator writes it (SSD `version="2.0"`; the test-suite SSVs and SSMs
are copied as they are). Columns: every connector of every component (outputs, inputs, parameters),
OMSimulator's MAT result against our CSV, the largest |difference| over the run divided by the
column's largest |value|. Where a row is not `yes`, why:

- **VanDerPol -> Feedthrough** (Reference FMUs, co-simulation, fixed internal steps): equal, 0
  difference in all 15 columns, at both steps. With h = 1e-3 the time columns differ by 3.4e-12 s
  after 20 000 steps: OMSimulator accumulates `t += h`, ours computes `t0 + n h`.
- **toplevelparameter1, 2**: `addP.k1`, `k2` differ. The archive binds `addP.k1` twice: the
  system's SSV (-200) and the component's (10). The SSP standard (SystemStructureDescription.xsd,
  ParameterBindings): "bindings at a higher hierarchy level take precedence over lower levels";
  ours applies -200, OMSimulator 10 (its `InstantiatedModel` applies the system's SSV first and the
  elements' after, so the lower level wins): OMSimulator's defect. Inputs and output are equal (0):
  `y = k1 u1 + k2 u2` with the inputs unconnected at 0 does not show the parameters.
- **embrace, embrace_TwoConf as in the test suite**: refused, one line: their SSVs give values in
  `unit="[m]"`, `"[m3]"`, ... while the set defines the units `m`, `m3`, ...; a unit reference
  without definition (SSP: the `unit` attribute names a `ssc:Unit` of the set or the SSD) is
  refused here, OMSimulator ignores parameter units altogether. The archive's defect (the SSVs come
  from another tool). The `'[u]' as 'u'` rows edit only those references.
- **embrace rows at h = 1e-3 and without the tolerance**: the five FMUs (Dymola 2020 co-simulation
  with CVODE inside, and a Simulink FMU) are sensitive to two things no archive says:
  `fmi2SetupExperiment`'s tolerance (OMSimulator always passes `toleranceDefined = true`, `1e-4`, its
  systems' default, fixed at instantiation, which its SSP 2.0 export does not write; ours leaves it
  undefined unless told, `cosim run --tolerance` or the system's `tolerance`, so the FMU takes its
  own) and communication points that differ in their last bits (OMSimulator's accumulated `t += h`
  against our `t0 + n h`: with the tolerance given and h = 1e-3 the runs part at step 14; with
  h = 2^-10 s both times are exact and they do not part). The diagnostic rows `ours, tolerance
  1e-4` (`--diagnose`: `cosim run --tolerance 1e-4`) at h = 2^-10 s are OMSimulator's results bit
  for bit in every column (242: inputs, outputs, parameters).
  Both masters move the values of a macro step in the order of the direct-feedthrough links
  (AdaptionUnit's `sWsignals.TLiquid` depends on its `LHexTout`, so ECS_SW gets the value of the
  same communication point); before our Jacobi ordered its moves so, `ECS_SW.Input.TLiquid` lagged
  one step (4.6e-2 of its scale) and, in embrace_TwoConf, `ECS_SW.TCoolingPack` with it.

OMSimulator's own failures: `import_export_parameters1..3` (a nested system `foo` without
components carries parameters; OMSimulator 3's `InstantiatedModel` maps only systems that hold
components, `Missing required key: 'co_sim.foo'`). Ours runs those three archives.
"""


if __name__ == "__main__":
    sys.exit(main())
