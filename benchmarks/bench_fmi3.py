"""FMI 3.0 against FMI 2.0 FMUs of the same component in our master (the split two-mass oscillator).

Prints and saves (benchmarks/README.md, section "FMI 3: oscillator") the wall time per macro
step with FMI 2.0 FMUs (pythonfmu), FMI 3.0 FMUs (pythonfmu3, ``cosim build --fmi 3``) and
in-process slaves, and the ratios, measured in one run, interleaved, best of ``--repeat``.
Also checks that the three runs agree bit for bit. Needs pythonfmu3.

    python benchmarks/bench_fmi3.py [--steps 5000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _util import machine, update_section  # noqa: E402

from cosim.slaves.cache import fmu_for  # noqa: E402
from cosim.system.system import System  # noqa: E402

P1 = {"m": 1.0, "k": 10.0, "c": 0.1, "kc": 5.0, "x0": 0.1}
P2 = {"m": 2.0, "k": 20.0, "c": 0.2, "kc": 5.0}


def system(kind: str, steps: int) -> System:
    s = System(macro_step=1e-3, stop_time=steps * 1e-3, algorithm="gauss-seidel", name="osc")
    for name, p in (("mass1", P1), ("mass2", P2)):
        if kind == "inprocess":
            s.add(name, model="CoupledMass", parameters=p)
        else:
            s.add(name, fmu=fmu_for("CoupledMass", fmi=2 if kind == "fmi2" else 3), parameters=p)
    s.connect("mass1.x", "mass2.x_other")
    s.connect("mass2.x", "mass1.x_other")
    return s


def timed(kind: str, steps: int) -> tuple[float, np.ndarray]:
    ex = system(kind, steps).build("inprocess")
    ex.start()
    t = time.perf_counter()
    r = ex.run()
    wall = time.perf_counter() - t
    ex.terminate()
    return wall, r.values


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    n = args.steps
    for kind in ("fmi2", "fmi3"):
        timed(kind, 10)  # build the FMUs into the cache first
    best = {k: np.inf for k in ("fmi2", "fmi3", "inprocess")}
    values = {}
    for _ in range(args.repeat):
        for kind in best:
            wall, values[kind] = timed(kind, n)
            best[kind] = min(best[kind], wall)
    same = all(np.array_equal(values["inprocess"], values[k]) for k in ("fmi2", "fmi3"))
    us = {k: 1e6 * v / n for k, v in best.items()}
    lines = ["| slaves | us per macro step | vs in-process |", "|---|---|---|"]
    for k, label in (("fmi2", "FMI 2.0 FMUs (pythonfmu)"), ("fmi3", "FMI 3.0 FMUs (pythonfmu3)"),
                     ("inprocess", "in process")):
        lines.append(f"| {label} | {us[k]:.1f} | {us[k] / us['inprocess']:.2f} |")
    body = (f"Measured on {machine()} with `python benchmarks/bench_fmi3.py --steps {n} --repeat "
            f"{args.repeat}`: two CoupledMass slaves, Gauss-Seidel, 1 ms macro steps, best of "
            f"{args.repeat} interleaved runs. FMI 3.0 / FMI 2.0 = {us['fmi3'] / us['fmi2']:.2f}. "
            f"All three runs equal bit for bit: {'yes' if same else 'NO'}.\n\n" + "\n".join(lines))
    print(body)
    update_section("FMI 3: oscillator", body)


if __name__ == "__main__":
    main()
