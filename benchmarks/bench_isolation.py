"""Cost of crash isolation: FMU slaves in worker processes vs loaded in the master.

Prints and saves (benchmarks/README.md, section "Crash isolation") the wall time
per macro step of the oscillator and of the paper system with the FMU master,
in process and isolated (``isolate=True``, :mod:`cosim.slaves.isolation`), their
ratio and the added cost per slave step (one pipe round trip). The two
variants are measured interleaved in one run, best of ``--repeat``; start-up
(worker processes, FMU loading) is reported separately.

    python benchmarks/bench_isolation.py [--osc-steps 5000] [--paper-steps 1000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "examples"))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from _util import best_interleaved, machine, update_section  # noqa: E402

import oscillator as osc  # noqa: E402
from hooptruss.paper import paper_system  # noqa: E402


def timed(make, isolate: bool) -> tuple[float, float, int]:
    """``(start-up s, run s, slave steps)`` of one FMU-master run."""
    t0 = time.perf_counter()
    ex = make().build(master="fmu", isolate=isolate)
    ex.start()
    t1 = time.perf_counter()
    r = ex.run()
    t2 = time.perf_counter()
    ex.terminate()
    return t1 - t0, t2 - t1, sum(r.calls.values())


_ECHO = """
import os, pickle, struct, sys
r, w = int(sys.argv[1]), int(sys.argv[2])
while True:
    head = os.read(r, 4)
    if not head:
        break
    data = os.read(r, struct.unpack('<I', head)[0])
    os.write(w, struct.pack('<I', len(data)) + data)
"""


def pipe_round_trip(n: int) -> float:
    """Seconds per round trip of a step-sized pickled message to an echoing process and back."""
    import os
    import pickle
    import struct
    import subprocess

    a_r, a_w = os.pipe()
    b_r, b_w = os.pipe()
    proc = subprocess.Popen([sys.executable, "-c", _ECHO, str(a_r), str(b_w)], pass_fds=(a_r, b_w))
    os.close(a_r)
    os.close(b_w)
    import numpy as np

    msg = pickle.dumps(("step", [(0, np.zeros(1))], 0.0, 1e-3))
    frame = struct.pack("<I", len(msg)) + msg
    t = time.perf_counter()
    for _ in range(n):
        os.write(a_w, frame)
        k = struct.unpack("<I", os.read(b_r, 4))[0]
        pickle.loads(os.read(b_r, k))
    wall = (time.perf_counter() - t) / n
    os.close(a_w)
    proc.wait(timeout=30)
    os.close(b_r)
    return wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--osc-steps", type=int, default=5000)
    ap.add_argument("--paper-steps", type=int, default=1000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    cases = {
        "oscillator": (lambda: osc.make_system(macro_step=1e-3, stop_time=args.osc_steps * 1e-3), args.osc_steps),
        "paper": (lambda: paper_system(stop_time=args.paper_steps * 1e-3), args.paper_steps),
    }
    osc.make_system(stop_time=0.01).build(master="fmu").run()  # build the FMUs into the cache first
    paper_system(stop_time=0.01).build(master="fmu").run()
    lines = [
        f"FMU master, in process vs isolated (each FMU slave in its own worker process); best of {args.repeat}, "
        "interleaved in one run.",
        f"Measured on {machine()} with `python benchmarks/bench_isolation.py --osc-steps {args.osc_steps} "
        f"--paper-steps {args.paper_steps} --repeat {args.repeat}`.",
        "",
        "| system | macro steps | in process (us/step) | isolated (us/step) | ratio | added per slave step (us) "
        "| start-up in process / isolated (s) |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, (make, n) in cases.items():
        best = best_interleaved(timed, make, (False, True), args.repeat)
        (s0, w0, calls), (s1, w1, _) = best[False], best[True]
        added = (w1 - w0) / calls * 1e6
        row = (f"| {name} | {n} | {w0 / n * 1e6:.0f} | {w1 / n * 1e6:.0f} | {w1 / w0:.2f} | {added:.0f} "
               f"| {s0:.2f} / {s1:.2f} |")
        lines.append(row)
        print(row, flush=True)
    trip = min(pipe_round_trip(2000) for _ in range(args.repeat))
    lines += ["", f"A bare pipe round trip of a step-sized pickled message to an echoing process: "
                  f"{trip * 1e6:.0f} us (the floor of the added cost per slave step; it is scheduling "
                  "latency on a busy machine)."]
    body = "\n".join(lines)
    print(body)
    update_section("Crash isolation", body)


if __name__ == "__main__":
    main()
