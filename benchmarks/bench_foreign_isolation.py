"""Cost of running a foreign FMU (one not built by this project) isolated, the default, vs in process.

A foreign FMU is compiled C whose crash (segfault, abort(), exit()) would otherwise take the
master down with it; isolated, it runs in a worker process and its death is a one-line
error with the results saved. This measures what that costs: the C first-order lag of the
tests (tests/data/cfmu, about a microsecond per step of its own), alone and beside the
paper's system (the lag fed by the attitude's rate), with the FMU master, in process
(``isolate=False``, ``--no-isolate``) and isolated (the default), interleaved, best of
``--repeat``. Prints and saves benchmarks/results/bench_foreign_isolation.json and the
section "Foreign FMUs isolated" of benchmarks/README.md.

    python benchmarks/bench_foreign_isolation.py [--steps 5000] [--paper-steps 1000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(ROOT))

from _util import best_interleaved, machine, save_json, update_section  # noqa: E402

from cosim import System  # noqa: E402
from hooptruss.paper import paper_system  # noqa: E402

CFMU = ROOT / "tests" / "data" / "cfmu"


def compile_lag(out: Path) -> Path:
    """The tests' C lag FMU, compiled against fmpy's FMI headers into ``out/Lag.fmu``."""
    import fmpy

    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        raise SystemExit("no C compiler")
    so = out / "lag.so"
    subprocess.run([cc, "-shared", "-fPIC", "-O2", f"-I{Path(fmpy.__file__).parent / 'c-code'}",
                    str(CFMU / "lag.c"), "-o", str(so), "-lm"], check=True)
    fmu = out / "Lag.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.write(CFMU / "modelDescription.xml", "modelDescription.xml")
        z.write(so, "binaries/linux64/lag.so")
    return fmu


def lag_alone(fmu: Path, steps: int) -> System:
    """The lag FMU alone, ``steps`` macro steps of 1 ms."""
    s = System(start_time=0.0, stop_time=steps * 1e-3, macro_step=1e-3, name="lag")
    s.add("lag", fmu=fmu, parameters={"k": 2.0, "u": 1.0})
    return s


def paper_with_lag(fmu: Path, steps: int) -> System:
    """The paper's system with the lag filtering the temperature of bay 1 (thermal.T_mean[1], K)."""
    s = paper_system(stop_time=steps * 1e-3)
    s.add("lag", fmu=fmu, parameters={"k": 2.0})
    s.connect("thermal.T_mean[1]", "lag.u")
    if s.order is not None:
        s.order = [*s.order, "lag"]
    return s


def timed(make, isolate: bool | None) -> tuple[float, float, int]:
    """``(start-up s, run s, lag steps)`` of one FMU-master run (``None``: the default, only the lag isolated)."""
    t0 = time.perf_counter()
    ex = make().build(master="fmu", isolate=isolate)
    ex.start()
    t1 = time.perf_counter()
    r = ex.run()
    t2 = time.perf_counter()
    ex.terminate()
    return t1 - t0, t2 - t1, r.calls["lag"]


def main() -> None:
    """Command line entry (see the module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--paper-steps", type=int, default=1000)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    tmp = Path(tempfile.mkdtemp())
    fmu = compile_lag(tmp)
    paper_system(stop_time=0.01).build(master="fmu").run()  # the paper's FMUs into the cache first
    cases = {"lag alone": (lambda: lag_alone(fmu, a.steps), a.steps),
             "paper + lag": (lambda: paper_with_lag(fmu, a.paper_steps), a.paper_steps)}
    lines = [
        "A foreign FMU (the tests' C first-order lag, tests/data/cfmu) with the FMU master, in process "
        f"(`--no-isolate`) vs the default (the lag, not built by this project, isolated; the paper's own FMUs in process); best of {a.repeat}, "
        "interleaved.",
        f"Measured on {machine()} with `python benchmarks/bench_foreign_isolation.py --steps {a.steps} "
        f"--paper-steps {a.paper_steps} --repeat {a.repeat}`.",
        "",
        "| system | macro steps | in process (us/step) | isolated (us/step) | ratio | added per lag step (us) "
        "| start-up in process / isolated (s) |",
        "|---|---|---|---|---|---|---|",
    ]
    data: dict = {"machine": machine(), "args": vars(a), "cases": {}}
    for name, (make, n) in cases.items():
        best = best_interleaved(timed, make, (False, None), a.repeat)
        (s0, w0, calls), (s1, w1, _) = best[False], best[None]
        added = (w1 - w0) / calls * 1e6
        data["cases"][name] = {"macro_steps": n, "inprocess_us_per_step": w0 / n * 1e6,
                               "isolated_us_per_step": w1 / n * 1e6, "ratio": w1 / w0,
                               "added_us_per_lag_step": added, "startup_inprocess_s": s0, "startup_isolated_s": s1}
        row = (f"| {name} | {n} | {w0 / n * 1e6:.0f} | {w1 / n * 1e6:.0f} | {w1 / w0:.2f} | {added:.0f} "
               f"| {s0:.2f} / {s1:.2f} |")
        lines.append(row)
        print(row, flush=True)
    shutil.rmtree(tmp, ignore_errors=True)
    body = "\n".join(lines)
    print(body)
    print(f"saved {save_json('bench_foreign_isolation', data)}")
    update_section("Foreign FMUs isolated", body)


if __name__ == "__main__":
    main()
