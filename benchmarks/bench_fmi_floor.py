"""What an FMI call into one of our FMUs costs, and how much of the FMU master's overhead that is.

With our own binary (fmus/native) the master calls ``fmi2GetReal`` through a
``METH_FASTCALL`` builtin (:mod:`cosim.slaves.fmicall`); the binary's bridge finds the
value-reference list's buffer move (planned once, ``_buffer_plan``) and calls it with
the numpy array it keeps over the master's buffer. With pythonfmu's binary (no C
compiler), the call builds Python lists of the value references and values and calls
the template's ``get_real`` / ``set_real``. This script separates the two parts of
every call:

* **Python**: the template's part (the buffer move on an array, or ``get_real`` /
  ``set_real`` on lists; ``do_step``), called directly on the live slave object the
  binary created (found with :mod:`gc`);
* **glue**: the whole raw FMI call (as the master makes it) minus the Python part:
  the master's call, the binary's C and its bridge, the log check.

Each is timed for ``n`` values (1 .. 192, Real outputs and inputs of the paper's
structure FMU; best of 15 batches) and fitted as ``fixed + n * per value``.
Then, on the paper's controlled run (examples/paper/paper.toml, Gauss-Seidel,
thermal every 10, 489 outputs recorded every 10 steps), the FMI calls and
values per macro step are counted, and the glue they cost per macro step is
set against the FMU master's overhead measured on the no-op mirror system of
``benchmarks/bench_master.py`` (FMU run minus in-process run, CPU time of the
stepping thread, best of ``--repeat``, interleaved). The glue is the part of the
overhead no master can remove with these FMUs.

    python benchmarks/bench_fmi_floor.py [--steps 3000] [--repeat 5]
"""

from __future__ import annotations

import argparse
import collections
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

from _util import best_call_us, live_template_slave, machine, save_json, update_section  # noqa: E402

PAPER = ROOT / "examples" / "paper" / "paper.toml"
SIZES = (1, 3, 10, 30, 100, 192)


def _fit(ns, ts) -> tuple[float, float]:
    """Least-squares ``t = a + b n`` (us, us per value)."""
    b, a = np.polyfit(np.asarray(ns, float), np.asarray(ts, float) * 1e6, 1)
    return float(a), float(b)


def call_costs() -> dict:
    """Raw call, Python part and glue of get/set/doStep on the paper's structure FMU."""
    from cosim.slaves.fastfmi import Channel
    from cosim.slaves.fmu import carries_own_binary
    from cosim.system.system import System

    s = System.from_toml(PAPER)
    s.stop_time = 0.01
    ex = s.build("fmu")
    ex.start()
    sl = ex.slaves["structure"]
    py = live_template_slave("StructureModal")
    raw = sl._raw
    comp = raw.component
    real = [v for v in sl.variables.values() if v.type == "Real"]
    outs = [v.vr for v in real if v.causality == "output"]
    ins = [v.vr for v in real if v.causality == "input"]
    rows = []
    for kind, vrs in (("get", outs), ("set", ins)):
        for n in SIZES:
            if n > len(vrs):
                continue
            ch = Channel("Real", vrs[:n])
            vr_list = list(vrs[:n])
            # the Python part: what our binary calls (the VR list's buffer move on the array over the
            # host's buffer); with pythonfmu's binary, the template's get_real / set_real on lists
            own = hasattr(py, "_buffer_plan") and carries_own_binary(sl._unzip)
            move = py._buffer_plan(0, bytes(ch._vr)[:4 * n], kind == "set") if own else None
            if kind == "get":
                ch.values[:] = 0.0
                fn = raw.get["Real"]
                t_raw = best_call_us(lambda: fn(comp, ch.vr_address, n, ch.buffer_address)) * 1e-6
                out = np.empty(n)
                t_py = best_call_us((lambda: move(out)) if own else (lambda: py.get_real(vr_list))) * 1e-6
            else:
                ch.values[:] = np.asarray(py.get_real(vr_list))  # the values it holds: nothing changes
                values = ch.values.tolist()
                fn = raw.set["Real"]
                t_raw = best_call_us(lambda: fn(comp, ch.vr_address, n, ch.buffer_address)) * 1e-6
                arr = ch.values.copy()
                t_py = best_call_us((lambda: move(arr)) if own else (lambda: py.set_real(vr_list, values))) * 1e-6
            rows.append({"call": f"fmi2{kind.capitalize()}Real", "n": n, "raw_us": t_raw * 1e6,
                         "python_us": t_py * 1e6, "glue_us": (t_raw - t_py) * 1e6})
    # doStep on the controller: between samples its step does next to nothing
    ctl = ex.slaves["controller"]
    pyc = live_template_slave("SlidingModeController")
    rc = ctl._raw
    t_raw = best_call_us(lambda: rc.doStep(rc.component, 0.0, 1e-3, 1)) * 1e-6
    t_py = best_call_us(lambda: pyc.do_step(0.0, 1e-3)) * 1e-6
    rows.append({"call": "fmi2DoStep", "n": 0, "raw_us": t_raw * 1e6, "python_us": t_py * 1e6,
                 "glue_us": (t_raw - t_py) * 1e6})
    fits = {}
    for call in ("fmi2GetReal", "fmi2SetReal"):
        rs = [r for r in rows if r["call"] == call]
        fits[call] = {"glue": _fit([r["n"] for r in rs], [r["glue_us"] * 1e-6 for r in rs]),
                      "python": _fit([r["n"] for r in rs], [r["python_us"] * 1e-6 for r in rs])}
    fits["fmi2DoStep"] = {"glue": (rows[-1]["glue_us"], 0.0), "python": (rows[-1]["python_us"], 0.0)}
    ex.terminate()
    return {"rows": rows, "fits": fits}


def calls_per_step(stop: float) -> dict:
    """FMI calls and values per macro step of the paper's run (by function and type)."""
    from cosim.system.system import System

    s = System.from_toml(PAPER)
    s.stop_time = stop
    ex = s.build("fmu")
    ex.start()
    cnt: collections.Counter = collections.Counter()
    vals: collections.Counter = collections.Counter()
    for sl in ex.slaves.values():
        raw = sl._raw
        for kind in ("get", "set"):
            table = getattr(raw, kind)
            for typ, f in list(table.items()):
                def counted(c, vr, n, buf, f=f, key=f"fmi2{kind.capitalize()}{typ}"):
                    cnt[key] += 1
                    vals[key] += n
                    return f(c, vr, n, buf)
                table[typ] = counted
        f = raw.doStep

        def step(c, t, h, b, f=f):
            cnt["fmi2DoStep"] += 1
            return f(c, t, h, b)
        raw.doStep = step
    ex.run()
    n = ex.grid.n_steps
    ex.terminate()
    return {k: {"calls": cnt[k] / n, "values": vals[k] / n} for k in sorted(cnt)}


MIRROR_SITE = None


def _noop(stop: float):
    """bench_master's no-op mirror system (its mirror package written once per process)."""
    global MIRROR_SITE
    import bench_master

    if MIRROR_SITE is None:
        MIRROR_SITE = bench_master.write_mirror_site(Path(tempfile.mkdtemp(prefix="fmifloor_")) / "site")
        sys.path.insert(0, str(MIRROR_SITE))
    return bench_master.noop_system(stop)


def overhead(steps: int, repeat: int) -> dict:
    """No-op system: CPU of the stepping thread per macro step, FMU and in process (best of ``repeat``)."""
    best = {"fmu": float("inf"), "inprocess": float("inf")}
    for _ in range(repeat):
        for master in best:
            ex = _noop(steps * 1e-3).build(master)
            ex.start()
            t = time.thread_time()
            ex.run()
            best[master] = min(best[master], (time.thread_time() - t) / ex.grid.n_steps * 1e6)
            ex.terminate()
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    costs = call_costs()
    per = calls_per_step(args.steps * 1e-3)
    over = overhead(args.steps, args.repeat)
    fits = costs["fits"]

    def glue(call: str, calls: float, values: float) -> float:
        base = "fmi2DoStep" if call == "fmi2DoStep" else ("fmi2GetReal" if "Get" in call else "fmi2SetReal")
        a, b = fits[base]["glue"]
        return calls * a + values * b

    floor = sum(glue(k, v["calls"], v["values"]) for k, v in per.items())
    extra = over["fmu"] - over["inprocess"]
    cmd = f"python benchmarks/bench_fmi_floor.py --steps {args.steps} --repeat {args.repeat}"
    lines = [
        "Each FMI call into one of our FMUs, split into the template's Python part and the glue around "
        "it, on the paper's structure FMU (doStep: the controller's, between samples); best of 15 batches. "
        "With our own binary (fmus/native) the Python part is the VR list's buffer move on an array "
        "(`_buffer_plan`) and the glue the master's raw call (cosim.slaves.fmicall) and the binary's "
        "bridge; with pythonfmu's binary, the template's `get_real`/`set_real` on lists and ctypes plus "
        "pythonfmu's C++ list building. A glue below 0 is noise around a glue of about nothing.",
        f"Measured on {machine()} with `{cmd}`.",
        "",
        "| call | values | raw call (us) | Python part (us) | glue (us) |",
        "|---|---|---|---|---|",
    ]
    for r in costs["rows"]:
        lines.append(f"| {r['call']} | {r['n']} | {r['raw_us']:.2f} | {r['python_us']:.2f} | {r['glue_us']:.2f} |")
    lines += ["", "Fitted as fixed + per value:", "",
              "| call | glue fixed (us) | glue per value (us) | Python fixed (us) | Python per value (us) |",
              "|---|---|---|---|---|"]
    for k, f in fits.items():
        lines.append(f"| {k} | {f['glue'][0]:.2f} | {f['glue'][1]:.4f} | {f['python'][0]:.2f} | {f['python'][1]:.4f} |")
    lines += ["", f"The paper's controlled run ({args.steps} macro steps): FMI calls per macro step", "",
              "| function | calls per macro step | values per macro step | glue per macro step (us) |",
              "|---|---|---|---|"]
    for k, v in per.items():
        lines.append(f"| {k} | {v['calls']:.2f} | {v['values']:.1f} | {glue(k, v['calls'], v['values']):.1f} |")
    total_calls = sum(v["calls"] for v in per.values())
    total_vals = sum(v["values"] for v in per.values())
    lines += [f"| all | {total_calls:.2f} | {total_vals:.1f} | {floor:.1f} |", "",
              f"- no-op system (bench_master's mirrors), CPU of the stepping thread per macro step: FMU "
              f"{over['fmu']:.1f} us, in process {over['inprocess']:.1f} us; the FMU path adds **{extra:.1f} us**",
              f"- of which the glue on these calls: **{floor:.1f} us** ({100 * floor / extra:.0f}%); "
              f"the rest ({extra - floor:.1f} us) is the template's Python methods and our master's raw calls"]
    body = "\n".join(lines)
    print(body)
    update_section("FMU path: the cost of an FMI call", body)
    save_json("bench_fmi_floor", {"command": cmd, "machine": machine(), "calls": costs["rows"],
                                  "fits": fits, "per_step": per, "noop_overhead_us": over,
                                  "glue_per_step_us": floor})
    os._exit(0)  # an FMU with pythonfmu's binary can abort at exit (a use-after-free in its exit code) (cosim.slaves.fmu.exit_without_teardown)


if __name__ == "__main__":
    main()
