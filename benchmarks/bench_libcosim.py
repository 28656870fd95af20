"""Our FMU master against libcosim (libcosimpy) on the paper's run, same FMUs, same steps.

libcosimpy 0.0.6 has no per-slave step multiple and its fixed-step algorithm
is Jacobi, so both masters run examples/paper/paper.toml with Jacobi and every
slave (thermal included) stepping every 1 ms macro step, the same parameters
and connections (benchmarks/libcosim_run.py maps our system onto libcosim):

* ``ours``: our FMU master, recording the 489 outputs every 10 steps as the paper run does;
* ``libcosim``: ``simulate_until`` with no observer (it records nothing: the
  comparison favours it);
* ``ours, paper run``: our FMU master on the paper run as it is (Gauss-Seidel,
  thermal every 10), for reference.

Each measurement runs in its own process (build and initialisation excluded),
interleaved, best of ``--repeat``. Prints and saves (benchmarks/README.md,
section "libcosim"; JSON in benchmarks/results/bench_libcosim.json). Needs
libcosimpy (the ``test`` extra on CPython 3.11 / x86_64 Linux).

    python benchmarks/bench_libcosim.py [--stop-time 10] [--repeat 2]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

from _util import machine, save_json, update_section  # noqa: E402

PAPER = ROOT / "examples" / "paper" / "paper.toml"


def _system(stop: float, same_steps: bool):
    from cosim.system import System

    s = System.from_toml(PAPER)
    s.stop_time = stop
    if same_steps:
        s.algorithm = "jacobi"
        for spec in s.components.values():
            spec.step_multiple = 1
    return s


def child(what: str, stop: float) -> None:
    """One measurement in this process; prints ``{"wall": seconds}``."""
    from _util import run_wall

    if what == "libcosim":
        from libcosim_run import LibcosimRun

        run = LibcosimRun(_system(stop, True).build("fmu"), record=False)
        t = time.perf_counter()
        run.run()
        wall = time.perf_counter() - t
    else:
        wall = run_wall(_system(stop, what == "ours"), "fmu")
    print(json.dumps({"wall": wall}), flush=True)
    os._exit(0)  # pythonfmu's binary can abort at interpreter teardown


def _measure(what: str, stop: float) -> float:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--child", what, "--stop-time", repr(stop)],
                         env=env, capture_output=True, text=True, timeout=3600, cwd=str(ROOT))
    if out.returncode != 0:
        raise SystemExit(f"bench_libcosim: {what} failed: {out.stderr.strip()[-600:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])["wall"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop-time", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--child", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(args.child, args.stop_time)
        return
    try:
        import libcosimpy  # noqa: F401
    except ImportError:
        raise SystemExit("bench_libcosim: libcosimpy is not installed (pip install libcosimpy==0.0.6)") from None
    whats = ["ours", "libcosim", "paper"]
    _measure("ours", 0.01)  # FMUs into the cache
    walls = {w: [] for w in whats}
    for _ in range(args.repeat):
        for w in whats:
            walls[w].append(_measure(w, args.stop_time))
    best = {k: min(v) for k, v in walls.items()}
    steps = int(round(args.stop_time / 1e-3))
    cmd = f"python benchmarks/bench_libcosim.py --stop-time {args.stop_time:g} --repeat {args.repeat}"
    speed = best["libcosim"] / best["ours"]
    body = "\n".join([
        f"examples/paper/paper.toml, {args.stop_time:g} s, the same four FMUs, Jacobi, every slave every 1 ms "
        f"({steps} macro steps; libcosimpy 0.0.6 has no step multiples); best of {args.repeat}, each in its own "
        "process, interleaved.",
        f"Measured on {machine()} with `{cmd}`.",
        "",
        "| run | wall (s) | per macro step (ms) |",
        "|---|---|---|",
        f"| our FMU master (Jacobi, 489 outputs recorded every 10 steps) | {best['ours']:.2f} | {best['ours'] / steps * 1e3:.3f} |",
        f"| libcosim (simulate_until, no observer) | {best['libcosim']:.2f} | {best['libcosim'] / steps * 1e3:.3f} |",
        f"| our FMU master, the paper run (Gauss-Seidel, thermal every 10) | {best['paper']:.2f} | {best['paper'] / steps * 1e3:.3f} |",
        "",
        f"- libcosim / ours on the same steps: **{speed:.2f}x** (target: ours at least 2x faster)",
    ])
    print(body)
    update_section("libcosim", body)
    save_json("bench_libcosim", {"command": cmd, "machine": machine(), "stop_time": args.stop_time,
                                 "repeat": args.repeat, "walls_s": walls, "libcosim_over_ours": speed})


if __name__ == "__main__":
    main()
