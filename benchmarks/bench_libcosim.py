"""Our FMU master against libcosim (libcosimpy): the paper's FMUs, and the masters alone.

libcosimpy 0.0.6 has no per-slave step multiple and its fixed-step algorithm
is Jacobi, so both masters run examples/paper/paper.toml with Jacobi and every
slave (thermal included) stepping every 1 ms macro step, the same parameters
and connections (benchmarks/libcosim_run.py maps our system onto libcosim).

Part ``paper``: the paper's four FMUs, where both masters are dominated by the
FMUs' own work (the same Python components):

* ``ours``: our FMU master, recording the 489 outputs every 10 steps as the paper run does;
* ``libcosim``: ``simulate_until`` with no observer (it records nothing: the
  comparison favours it);
* ``ours, paper run``: our FMU master on the paper run as it is (Gauss-Seidel,
  thermal every 10), for reference.

Part ``noop``: the masters alone. The same system with every component a
no-op mirror FMU (benchmarks/bench_master.py: the same ports, connections and
489 outputs, ``step`` does nothing), so what is measured per macro step is the
master, the FMI calls and pythonfmu's wrapper, the same FMUs for both:

* ours not recording (``record = []``), and recording the 489 outputs every
  step into the in-memory table;
* libcosim with no observer, with a time-series observer of the same 489
  outputs (every step, in memory), and with its last-value observer (every
  variable of every slave after each step).

Each measurement runs in its own process (build and initialisation excluded),
interleaved, best of ``--repeat``. Prints and saves (benchmarks/README.md,
section "libcosim", both tables; JSON in benchmarks/results/bench_libcosim.json
and bench_libcosim_noop.json: a run of one part keeps the other's table). Needs
libcosimpy (the ``test`` extra on CPython 3.11 / x86_64 Linux).

    python benchmarks/bench_libcosim.py [--part paper|noop|both] [--stop-time 10] [--repeat 2]
        [--noop-steps 10000] [--noop-repeat 3]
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
    from cosim.system.system import System

    s = System.from_toml(PAPER)
    s.stop_time = stop
    if same_steps:
        s.algorithm = "jacobi"
        for spec in s.components.values():
            spec.step_multiple = 1
    return s


def _noop(stop: float, site: str, record: bool):
    """The no-op mirror system (bench_master.noop_system) under Jacobi, every slave every step."""
    sys.path.insert(0, site)
    from bench_master import noop_system

    s = noop_system(stop)
    s.algorithm, s.order, s.record_every = "jacobi", None, 1
    for spec in s.components.values():
        spec.step_multiple = 1
    s.record = "outputs" if record else []
    return s


#: the no-op runs: (master, what is recorded)
NOOP_RUNS = {
    "ours-none": "our FMU master, nothing recorded",
    "ours-rec": "our FMU master, 489 outputs every step (in-memory table)",
    "libcosim-none": "libcosim, no observer",
    "libcosim-ts": "libcosim, time-series observer of the 489 outputs (every step)",
    "libcosim-lv": "libcosim, last-value observer (every variable, every step)",
}


def child(what: str, stop: float, site: str = "") -> None:
    """One measurement in this process; prints ``{"wall": seconds}``."""
    from _util import run_wall

    if what.startswith("noop-"):
        run_name = what[len("noop-"):]
        if run_name.startswith("libcosim"):
            from libcosim_run import LibcosimRun

            run = LibcosimRun(_noop(stop, site, True).build("fmu"), record=run_name == "libcosim-ts",
                              last_value=run_name == "libcosim-lv")
            t = time.perf_counter()
            run.run()
            wall = time.perf_counter() - t
        else:
            wall = run_wall(_noop(stop, site, run_name == "ours-rec"), "fmu")
    elif what == "libcosim":
        from libcosim_run import LibcosimRun

        run = LibcosimRun(_system(stop, True).build("fmu"), record=False)
        t = time.perf_counter()
        run.run()
        wall = time.perf_counter() - t
    else:
        wall = run_wall(_system(stop, what == "ours"), "fmu")
    print(json.dumps({"wall": wall}), flush=True)
    os._exit(0)  # an FMU with pythonfmu's binary can abort at exit (a use-after-free in its exit code)


def _measure(what: str, stop: float, site: str = "") -> float:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--child", what, "--stop-time", repr(stop),
                          "--site", site], env=env, capture_output=True, text=True, timeout=3600, cwd=str(ROOT))
    if out.returncode != 0:
        raise SystemExit(f"bench_libcosim: {what} failed: {out.stderr.strip()[-600:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])["wall"]


def paper_part(stop_time: float, repeat: int) -> str:
    """The paper's FMUs under both masters; returns the markdown table (and saves the JSON)."""
    whats = ["ours", "libcosim", "paper"]
    _measure("ours", 0.01)  # FMUs into the cache
    walls = {w: [] for w in whats}
    for _ in range(repeat):
        for w in whats:
            walls[w].append(_measure(w, stop_time))
    best = {k: min(v) for k, v in walls.items()}
    steps = int(round(stop_time / 1e-3))
    cmd = f"python benchmarks/bench_libcosim.py --part paper --stop-time {stop_time:g} --repeat {repeat}"
    speed = best["libcosim"] / best["ours"]
    body = "\n".join([
        f"The paper's FMUs: examples/paper/paper.toml, {stop_time:g} s, the same four FMUs, Jacobi, every slave "
        f"every 1 ms ({steps} macro steps; libcosimpy 0.0.6 has no step multiples); best of {repeat}, each in its "
        "own process, interleaved.",
        f"Measured on {machine()} with `{cmd}`.",
        "",
        "| run | wall (s) | per macro step (ms) |",
        "|---|---|---|",
        f"| our FMU master (Jacobi, 489 outputs recorded every 10 steps) | {best['ours']:.2f} | {best['ours'] / steps * 1e3:.3f} |",
        f"| libcosim (simulate_until, no observer) | {best['libcosim']:.2f} | {best['libcosim'] / steps * 1e3:.3f} |",
        f"| our FMU master, the paper run (Gauss-Seidel, thermal every 10) | {best['paper']:.2f} | {best['paper'] / steps * 1e3:.3f} |",
        "",
        f"- libcosim / ours on the same steps: **{speed:.2f}x** (target: ours at least 2x faster); the components' "
        "own work inside the FMUs is the same for both: the no-op table measures the masters alone",
    ])
    save_json("bench_libcosim", {"command": cmd, "machine": machine(), "stop_time": stop_time,
                                 "repeat": repeat, "walls_s": walls, "libcosim_over_ours": speed, "table": body})
    return body


def noop_part(steps: int, repeat: int) -> str:
    """The no-op mirror FMUs under both masters; returns the markdown table (and saves the JSON)."""
    import tempfile

    from bench_master import write_mirror_site

    stop = steps * 1e-3
    with tempfile.TemporaryDirectory() as tmp:
        site = str(write_mirror_site(Path(tmp) / "site"))
        _measure("noop-ours-rec", 0.01, site)  # the mirror FMUs into the cache, not timed
        walls: dict[str, list[float]] = {w: [] for w in NOOP_RUNS}
        for _ in range(repeat):
            for w in NOOP_RUNS:  # interleaved
                walls[w].append(_measure(f"noop-{w}", stop, site))
    per = {w: min(v) / steps * 1e6 for w, v in walls.items()}
    cmd = f"python benchmarks/bench_libcosim.py --part noop --noop-steps {steps} --noop-repeat {repeat}"
    rows = [f"| {NOOP_RUNS[w]} | {per[w]:.1f} |" for w in NOOP_RUNS]
    r_none = per["libcosim-none"] / per["ours-none"]
    r_rec = per["libcosim-ts"] / per["ours-rec"]
    body = "\n".join([
        "The masters alone: the same system with every component a no-op mirror FMU (benchmarks/bench_master.py: "
        "the paper's four components' ports, the same 12 connections and 489 outputs, `step` does nothing), "
        f"Jacobi, every slave every 1 ms macro step, {steps} macro steps; best of {repeat}, each measurement in "
        "its own process, interleaved. What is left per macro step is the master, its FMI calls, and pythonfmu's "
        "wrapper and our slave template inside the FMUs (the same FMUs for both masters).",
        f"Measured on {machine()} with `{cmd}`.",
        "",
        "| run | master overhead per macro step (us) |",
        "|---|---|",
        *rows,
        "",
        f"- libcosim / ours, nothing recorded: **{r_none:.2f}x**; recording the 489 outputs every step "
        f"(libcosim's time-series observer / our table): **{r_rec:.2f}x** (target: ours at least 2x faster)",
    ])
    save_json("bench_libcosim_noop", {"command": cmd, "machine": machine(), "steps": steps, "repeat": repeat,
                                      "walls_s": walls, "per_step_us": per, "libcosim_over_ours_none": r_none,
                                      "libcosim_over_ours_recording": r_rec, "table": body})
    return body


def _saved_table(name: str) -> str | None:
    import json as _json

    path = HERE / "results" / f"{name}.json"
    if not path.exists():
        return None
    return _json.loads(path.read_text()).get("table")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", choices=["paper", "noop", "both"], default="both")
    ap.add_argument("--stop-time", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--noop-steps", type=int, default=10000)
    ap.add_argument("--noop-repeat", type=int, default=3)
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--site", default="", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(args.child, args.stop_time, args.site)
        return
    try:
        import libcosimpy  # noqa: F401
    except ImportError:
        raise SystemExit("bench_libcosim: libcosimpy is not installed (pip install libcosimpy==0.0.6)") from None
    paper = paper_part(args.stop_time, args.repeat) if args.part in ("paper", "both") else _saved_table("bench_libcosim")
    noop = noop_part(args.noop_steps, args.noop_repeat) if args.part in ("noop", "both") \
        else _saved_table("bench_libcosim_noop")
    body = "\n\n".join(t for t in (noop, paper) if t)
    print(body)
    update_section("libcosim", body)


if __name__ == "__main__":
    main()
