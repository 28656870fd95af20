"""Master script: the split two-mass oscillator, FMU and in-process, against the exact answer.

Run ``python examples/oscillator.py`` (add ``--rrd osc.rrd`` for a recording).
It builds the system in Python (the same as ``examples/oscillator.toml``),
runs it with both masters, and prints the co-simulation error of each
algorithm against the closed-form solution for a few macro steps.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from components.oscillator import two_mass_exact
from cosim import System

M1 = dict(m=1.0, k=10.0, c=0.1, kc=5.0, x0=0.1, v0=0.0)
M2 = dict(m=2.0, k=20.0, c=0.2, kc=5.0, x0=0.0, v0=0.0)


def make_system(macro_step: float = 1e-3, algorithm: Any = "gauss-seidel", stop_time: float = 10.0) -> System:
    """The two-mass oscillator split at the coupling spring (``algorithm``: a name or an algorithm object)."""
    s = System(stop_time=stop_time, macro_step=macro_step, algorithm=algorithm, name="oscillator")
    s.add("mass1", model="CoupledMass", parameters=M1)
    s.add("mass2", model="CoupledMass", parameters=M2)
    s.connect("mass1.x", "mass2.x_other")
    s.connect("mass2.x", "mass1.x_other")
    return s


def error_vs_exact(macro_step: float, algorithm: Any, master: str = "inprocess", stop_time: float = 10.0) -> float:
    """Max |x1 - x1_exact| over the run."""
    ex = make_system(macro_step, algorithm, stop_time).build(master)
    with ex:
        r = ex.run()
    exact = two_mass_exact(r.time, M1["m"], M1["k"], M1["c"], M2["m"], M2["k"], M2["c"], M1["kc"],
                           [M1["x0"], M1["v0"], M2["x0"], M2["v0"]])
    return float(np.max(np.abs(r.column("mass1.x") - exact[:, 0])))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rrd", help="write a Rerun recording of the FMU run")
    args = ap.parse_args()
    observers = []
    if args.rrd:
        from cosim.observers.rerun import RerunRecorder

        observers.append(RerunRecorder(args.rrd))
    with make_system().build("fmu", observers=observers) as ex:
        r_fmu = ex.run()
    with make_system().build("inprocess") as ex:
        r_ref = ex.run()
    print(f"FMU vs in-process master, max |difference| over all signals: {np.max(np.abs(r_fmu.values - r_ref.values)):.3e}")
    print("macro step   jacobi error   gauss-seidel error   (max |x1 - exact|, m)")
    for h in (4e-3, 2e-3, 1e-3, 5e-4):
        print(f"{h:10.1e}   {error_vs_exact(h, 'jacobi'):12.3e}   {error_vs_exact(h, 'gauss-seidel'):18.3e}")
    print("observed orders with input extrapolation (2 s, macro steps 0.04, 0.02, 0.01 s; "
          "'held': input_derivatives=False, what an FMU without canInterpolateInputs gets)")
    from cosim.algorithms import GaussSeidel, Jacobi

    for cls in (Jacobi, GaussSeidel):
        for extrapolation, derivatives in (("constant", True), ("linear", True), ("linear", False),
                                           ("quadratic", True), ("quadratic", False)):
            e = np.array([error_vs_exact(h, cls(extrapolation=extrapolation, input_derivatives=derivatives),
                                         stop_time=2.0) for h in (0.04, 0.02, 0.01)])
            orders = ", ".join(f"{o:.2f}" for o in np.log2(e[:-1] / e[1:]))
            label = f"{cls.name} {extrapolation}{'' if derivatives or extrapolation == 'constant' else ' held'}"
            print(f"  {label:28s} errors {e[0]:.3e} {e[1]:.3e} {e[2]:.3e}   orders {orders}")


if __name__ == "__main__":
    main()
