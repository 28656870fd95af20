"""Master overhead on the split two-mass oscillator.

Prints and saves (benchmarks/README.md, section "Master: oscillator") the wall
time per macro step with FMU and with in-process slaves, their ratio, and the
cost of Rerun logging as a share of the run. Ratios are measured in one run,
interleaved, best of ``--repeat``.

    python benchmarks/bench_master.py [--steps 20000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "examples"))

from _util import machine, run_wall, update_section  # noqa: E402

import oscillator as osc  # noqa: E402
from cosim.observers import CSVWriter  # noqa: E402
from cosim.rerun_observer import RerunRecorder  # noqa: E402


def timed(master: str, steps: int, observers_factory=lambda d: []) -> float:
    with tempfile.TemporaryDirectory() as d:
        s = osc.make_system(macro_step=1e-3, stop_time=steps * 1e-3)
        return run_wall(s, master, observers_factory(Path(d)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    n = args.steps
    timed("fmu", 100)  # build the FMU into the cache first
    res = {k: [] for k in ("inprocess", "fmu", "inprocess+rerun", "fmu+rerun", "inprocess+csv")}
    for _ in range(args.repeat):
        res["inprocess"].append(timed("inprocess", n))
        res["fmu"].append(timed("fmu", n))
        res["inprocess+rerun"].append(timed("inprocess", n, lambda d: [RerunRecorder(d / "x.rrd")]))
        res["fmu+rerun"].append(timed("fmu", n, lambda d: [RerunRecorder(d / "x.rrd")]))
        res["inprocess+csv"].append(timed("inprocess", n, lambda d: [CSVWriter(d / "x.csv")]))
    best = {k: min(v) for k, v in res.items()}
    per = {k: v / n * 1e6 for k, v in best.items()}
    ratio = best["fmu"] / best["inprocess"]
    share_in = (best["inprocess+rerun"] - best["inprocess"]) / best["inprocess+rerun"]
    share_fmu = (best["fmu+rerun"] - best["fmu"]) / best["fmu+rerun"]
    lines = [
        f"Two slaves (CoupledMass x2), Gauss-Seidel, {n} macro steps of 1 ms, 6 recorded signals; best of {args.repeat}.",
        f"Measured on {machine()} with `python benchmarks/bench_master.py --steps {n} --repeat {args.repeat}`.",
        "",
        "| run | wall (s) | per macro step (us) |",
        "|---|---|---|",
    ]
    for k in res:
        lines.append(f"| {k} | {best[k]:.3f} | {per[k]:.1f} |")
    lines += [
        "",
        f"- FMU / in-process wall time: **{ratio:.2f}x**",
        f"- Rerun logging share of the run: {100 * share_in:.1f}% in process, {100 * share_fmu:.1f}% with FMUs",
    ]
    body = "\n".join(lines)
    print(body)
    update_section("Master: oscillator", body)


if __name__ == "__main__":
    main()
