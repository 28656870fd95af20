"""Would an FMU binary of our own take the FMU path below pythonfmu's? A measured prototype.

``benchmarks/proto_glue/lean_glue.c`` (compiled here with the system C compiler
against this Python's headers) has the FMI 2.0 signatures of ``fmi2GetReal``,
``fmi2SetReal`` and ``fmi2DoStep`` and does per call what a lean FMU binary
would: hand Python the value-reference and value arrays as two memoryviews and
call a method bound once. On the Python side the methods find a closure cached
per value-reference list (the bytes of the VR array) that moves whole ports
between the component and ``numpy.frombuffer`` of the values, the same moves the
slave template's cached closures make. Both paths are called as our master
calls an FMU (``ctypes`` function pointers on ``cosim.slaves.fastfmi.Channel``
buffers) on the live structure slave of the paper's FMUs (doStep: the
controller's, between samples); best of 15 batches. The values read are
checked equal to pythonfmu's.

It tells what such a binary would save: the per-value cost of pythonfmu's
lists, not the fixed cost of an FMI call into Python (ctypes, the GIL, a Python
call, wrapping the buffers). Prints and saves (benchmarks/README.md, section
"FMU path: a lean glue prototype"; JSON in benchmarks/results/bench_lean_glue.json).
Needs a C compiler (``cc``); without one it says so and stops.

    python benchmarks/bench_lean_glue.py
"""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from ctypes import CFUNCTYPE, c_double, c_int, c_size_t, c_void_p
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

from _util import best_call_us, live_template_slave, machine, save_json, update_section  # noqa: E402

PAPER = ROOT / "examples" / "paper" / "paper.toml"
SIZES = (1, 3, 10, 30, 100, 192)


def _compile() -> Path:
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        raise SystemExit("bench_lean_glue: no C compiler (cc) on PATH; the prototype cannot be built")
    out = Path(tempfile.mkdtemp(prefix="leanglue_")) / "lean_glue.so"
    subprocess.run([cc, "-O2", "-shared", "-fPIC", "-I", sysconfig.get_paths()["include"],
                    str(HERE / "proto_glue" / "lean_glue.c"), "-o", str(out)], check=True, timeout=120)
    return out


def _methods(py):
    """``get_into(vr, out)`` / ``set_from(vr, values)`` on memoryviews, with closures cached per VR list."""
    c = py._c
    cache_get: dict = {}
    cache_set: dict = {}
    frombuffer = np.frombuffer

    def make(vrs, setting):
        _, segs, _, _, _ = py._plan(list(vrs), "Real", setting)
        plan = [(p, kind, idx, sl) for p, kind, idx, sl, _ in segs]
        if setting:
            put = c.put

            def move_in(vals):
                v = c.values
                for p, kind, idx, sl in plan:
                    if kind == 1:
                        v[p][:] = vals[sl]
                    elif kind == 0:
                        put(p, float(vals[sl.start]))
                    else:
                        v[p][idx] = vals[sl]
            return move_in

        def move_out(out):
            v = c.values
            for p, kind, idx, sl in plan:
                if kind == 1:
                    out[sl] = v[p]
                elif kind == 0:
                    out[sl.start] = v[p]
                else:
                    out[sl] = v[p][idx]
        return move_out

    def get_into(vr, out):
        key = vr.tobytes()
        f = cache_get.get(key)
        if f is None:
            f = cache_get[key] = make(vr.cast("I").tolist(), False)
        f(frombuffer(out))

    def set_from(vr, values):
        key = vr.tobytes()
        f = cache_set.get(key)
        if f is None:
            f = cache_set[key] = make(vr.cast("I").tolist(), True)
        f(frombuffer(values))
    return get_into, set_from


def main() -> None:
    from cosim.slaves.fastfmi import Channel
    from cosim.system.system import System

    lib_path = _compile()
    s = System.from_toml(PAPER)
    s.stop_time = 0.01
    ex = s.build("fmu")
    ex.start()
    sl = ex.slaves["structure"]
    py = live_template_slave("StructureModal")
    get_into, set_from = _methods(py)
    pyc = live_template_slave("SlidingModeController")
    lib = ctypes.PyDLL(str(lib_path))
    lib.glue_bind.argtypes = [ctypes.py_object] * 3
    lib.glue_bind(get_into, set_from, pyc.do_step)
    fn = CFUNCTYPE(c_int, c_void_p, c_void_p, c_size_t, c_void_p)  # as cosim.slaves.fastfmi binds the FMU's
    gget = fn(ctypes.cast(lib.glue_get_real, c_void_p).value)
    gset = fn(ctypes.cast(lib.glue_set_real, c_void_p).value)
    gstep = CFUNCTYPE(c_int, c_void_p, c_double, c_double, c_int)(ctypes.cast(lib.glue_do_step, c_void_p).value)
    raw, comp = sl._raw, sl._raw.component
    real = [v for v in sl.variables.values() if v.type == "Real"]
    outs = [v.vr for v in real if v.causality == "output"]
    ins = [v.vr for v in real if v.causality == "input"]
    rows = []
    for n in SIZES:
        a, b = Channel("Real", outs[:n]), Channel("Real", outs[:n])
        t_py = best_call_us(lambda: raw.get["Real"](comp, a.vr_address, n, a.buffer_address))
        t_lean = best_call_us(lambda: gget(0, b.vr_address, n, b.buffer_address))
        rows.append(("fmi2GetReal", n, t_py, t_lean, bool(np.array_equal(a.values, b.values))))
    for n in SIZES:
        if n > len(ins):
            continue
        a = Channel("Real", ins[:n])
        a.values[:] = np.asarray(py.get_real(list(ins[:n])))  # the values it holds: nothing changes
        t_py = best_call_us(lambda: raw.set["Real"](comp, a.vr_address, n, a.buffer_address))
        t_lean = best_call_us(lambda: gset(0, a.vr_address, n, a.buffer_address))
        rows.append(("fmi2SetReal", n, t_py, t_lean, None))
    rc = ex.slaves["controller"]._raw
    rows.append(("fmi2DoStep", 0, best_call_us(lambda: rc.doStep(rc.component, 0.0, 1e-3, 1)),
                 best_call_us(lambda: gstep(0, 0.0, 1e-3, 1)), None))
    fit = {}
    for call in ("fmi2GetReal", "fmi2SetReal"):
        rs = [r for r in rows if r[0] == call]
        ns = np.array([r[1] for r in rs], float)
        fit[call] = {"pythonfmu": tuple(np.polyfit(ns, [r[2] for r in rs], 1)[::-1]),
                     "lean": tuple(np.polyfit(ns, [r[3] for r in rs], 1)[::-1])}
    cmd = "python benchmarks/bench_lean_glue.py"
    lines = ["A prototype of a lean FMI glue (benchmarks/proto_glue/lean_glue.c: memoryviews of the FMI "
             "arrays, a method bound once) against pythonfmu's binary, each called through ctypes as our "
             "master calls an FMU, on the paper's structure FMU (doStep: the controller's); best of 15 batches.",
             f"Measured on {machine()} with `{cmd}`.", "",
             "| call | values | pythonfmu (us) | lean glue (us) | values equal |", "|---|---|---|---|---|"]
    for call, n, a, b, same in rows:
        lines.append(f"| {call} | {n} | {a:.2f} | {b:.2f} | {'-' if same is None else same} |")
    lines += ["", "| call | pythonfmu: fixed + per value (us) | lean: fixed + per value (us) |", "|---|---|---|"]
    for call, f in fit.items():
        lines.append(f"| {call} | {f['pythonfmu'][0]:.2f} + {f['pythonfmu'][1]:.4f} n | "
                     f"{f['lean'][0]:.2f} + {f['lean'][1]:.4f} n |")
    lines += ["", "The prototype removes the cost per value, but not the fixed cost of an FMI call into Python "
              "(ctypes, the GIL, a Python call, wrapping the two buffers), which is about the same."]
    floor = HERE / "results" / "bench_fmi_floor.json"  # the paper's calls per macro step, if measured
    est = None
    if floor.exists():
        import json

        per = json.loads(floor.read_text())["per_step"]
        fixed = {"pythonfmu": 0.0, "lean": 0.0}
        for kind in fixed:
            for call, f in fit.items():
                c = per.get(call, {"calls": 0.0, "values": 0.0})
                fixed[kind] += c["calls"] * f[kind][0] + c["values"] * f[kind][1]
            ds = next(r for r in rows if r[0] == "fmi2DoStep")
            fixed[kind] += per.get("fmi2DoStep", {"calls": 0.0})["calls"] * (ds[2] if kind == "pythonfmu" else ds[3])
        est = fixed
        lines.append(f"- on the paper's run (its FMI calls per macro step from bench_fmi_floor.py), the Real "
                     f"gets, sets and doSteps would cost {fixed['lean']:.1f} us per macro step through the lean "
                     f"glue against {fixed['pythonfmu']:.1f} us through pythonfmu's: "
                     f"**{fixed['pythonfmu'] - fixed['lean']:.1f} us** less")
    body = "\n".join(lines)
    print(body)
    update_section("FMU path: a lean glue prototype", body)
    save_json("bench_lean_glue", {"command": cmd, "machine": machine(), "rows": rows, "fit": fit,
                                   "paper_per_step_us": est})
    os._exit(0)  # an FMU with pythonfmu's binary can abort at exit (a use-after-free in its exit code) (cosim.slaves.fmu.exit_without_teardown)


if __name__ == "__main__":
    main()
