"""Wall time of the paper's controlled run: FMU master, in-process master, monolithic reference.

Prints and saves (benchmarks/README.md, section "Paper system: controlled 10 s run")
the wall time of the 10 s controlled run of examples/paper/paper.toml with FMU
slaves and with in-process slaves (same algorithm, same recording), their
ratio, and the monolithic reference's time (controller sampled at 1 ms,
DOP853 at rtol 1e-12). Interleaved, best of ``--repeat``.

    python benchmarks/bench_paper.py [--stop-time 10] [--repeat 2]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _util import machine, run_wall, update_section  # noqa: E402

from hooptruss.reference import run_reference  # noqa: E402
from cosim.system import System  # noqa: E402

PAPER = Path(__file__).resolve().parent.parent / "examples" / "paper" / "paper.toml"


def cosim_wall(master: str, stop: float) -> float:
    s = System.from_toml(PAPER)
    s.stop_time = stop
    return run_wall(s, master)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop-time", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()
    cosim_wall("fmu", 0.01)  # FMUs into the cache
    walls = {"fmu": [], "inprocess": [], "reference": []}
    for _ in range(args.repeat):
        walls["fmu"].append(cosim_wall("fmu", args.stop_time))
        walls["inprocess"].append(cosim_wall("inprocess", args.stop_time))
        t = time.perf_counter()
        run_reference(args.stop_time, "smc", controller_params={"sample_time": 1e-3}, record_every=10)
        walls["reference"].append(time.perf_counter() - t)
    best = {k: min(v) for k, v in walls.items()}
    steps = int(round(args.stop_time / 1e-3))
    body = "\n".join([
        f"examples/paper/paper.toml, {args.stop_time:g} s controlled run ({steps} macro steps of 1 ms, thermal every "
        f"10, Gauss-Seidel, 489 signals recorded every 10 ms, no CSV or Rerun); best of {args.repeat}.",
        f"Measured on {machine()} with `python benchmarks/bench_paper.py --stop-time {args.stop_time:g} --repeat {args.repeat}`.",
        "",
        "| run | wall (s) | per macro step (ms) |",
        "|---|---|---|",
        f"| FMU master (4 FMUs) | {best['fmu']:.2f} | {best['fmu'] / steps * 1e3:.3f} |",
        f"| in-process master | {best['inprocess']:.2f} | {best['inprocess'] / steps * 1e3:.3f} |",
        f"| monolithic reference (solve_ivp DOP853, rtol 1e-12) | {best['reference']:.2f} | - |",
        "",
        f"- FMU / in-process: **{best['fmu'] / best['inprocess']:.2f}x**; monolithic reference / in-process: "
        f"{best['reference'] / best['inprocess']:.2f}x",
    ])
    print(body)
    update_section("Paper system: controlled 10 s run", body)


if __name__ == "__main__":
    main()
