"""Process-parallel Jacobi: does overlapping the isolated slaves' steps pay on this machine?

Three masters on the same system under Jacobi, each measurement in its own
process (build and initialisation excluded), interleaved, best and median of
``--repeat``:

* ``fmu``: the FMU master, the FMUs loaded in the master (serial);
* ``isolated``: each FMU in its own worker process, one request and one reply
  per slave step, the master waiting for each (``isolate = true``);
* ``parallel``: the same workers, every due worker sent its step before any
  reply is awaited (``parallel = true``, :class:`cosim.algorithms.base.Jacobi`).

Systems (examples/paper/paper.toml under Jacobi, 489 outputs recorded every 10 steps):

* ``paper``: as it is (thermal every 10 steps), the paper's step costs;
* ``heavy``: thermal every step, and each level of ``--levels`` (``T:A`` pairs)
  gives the thermal ``max_substep = 1 ms / T`` and, when ``A > 0``, the
  attitude ``max_substep = 1 ms / A``: one slave much heavier than the others
  (``60:0``), two heavy slaves (``60:150``, what two cores could overlap) and
  the same ten times heavier (``600:1500``). A level runs
  ``--heavy-steps * 60 / T`` macro steps (at least 50).

Prints and saves (benchmarks/README.md, section "Parallel Jacobi"; JSON in
benchmarks/results/bench_parallel.json). The bare pipe round trip of
bench_isolation.py is printed beside, the floor of a worker's cost per step.

    python benchmarks/bench_parallel.py [--paper-steps 2000] [--heavy-steps 500] [--repeat 3]
        [--levels 60:0,60:150,600:1500]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

from _util import machine, save_json, update_section  # noqa: E402

PAPER = ROOT / "examples" / "paper" / "paper.toml"
MASTERS = ("fmu", "isolated", "parallel")


def _system(case: str, steps: int, thermal_substeps: int, attitude_substeps: int):
    from cosim.system.system import System

    s = System.from_toml(PAPER)
    s.algorithm, s.order = "jacobi", None
    s.stop_time = steps * s.macro_step
    if case != "paper":
        s.components["thermal"].step_multiple = 1
        s.components["thermal"].parameters["max_substep"] = s.macro_step / thermal_substeps
    if case != "paper" and attitude_substeps > 0:
        s.components["attitude"].parameters["max_substep"] = s.macro_step / attitude_substeps
    return s


def _cpu_of(pid: int) -> float:
    """CPU seconds (user + system) of process ``pid`` so far (Linux /proc; 0 elsewhere)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return 0.0


def child(case: str, master: str, steps: int, ts: int, ats: int) -> None:
    """One measurement in this process: print the wall and CPU time of the run (build and init excluded)."""
    s = _system(case, steps, ts, ats)
    s.parallel = master == "parallel"
    ex = s.build("fmu", isolate=master != "fmu")
    ex.start()
    pids = [p for p in (getattr(sl, "worker_pid", None) for sl in ex.slaves.values()) if p]
    w0 = sum(_cpu_of(p) for p in pids)
    t, c = time.perf_counter(), time.process_time()
    r = ex.run()
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    workers = sum(_cpu_of(p) for p in pids) - w0
    ex.terminate()
    assert r.error is None and r.steps == steps
    print(json.dumps({"wall": wall, "cpu": cpu, "worker_cpu": workers, "slave_steps": sum(r.calls.values())}),
          flush=True)
    os._exit(0)  # an FMU with pythonfmu's binary can abort at exit (a use-after-free in its exit code) (cosim.slaves.fmu.exit_without_teardown)


def _measure(case: str, master: str, steps: int, ts: int, ats: int) -> dict:
    env = dict(os.environ, PYTHONPATH=str(ROOT), OPENBLAS_NUM_THREADS="1")
    out = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--child", case, master,
                          "--heavy-steps", str(steps), "--thermal-substeps", str(ts),
                          "--attitude-substeps", str(ats)],
                         env=env, capture_output=True, text=True, timeout=3600, cwd=str(ROOT))
    if out.returncode != 0:
        raise SystemExit(f"bench_parallel: {case}/{master} failed: {out.stderr.strip()[-600:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--paper-steps", type=int, default=2000)
    ap.add_argument("--heavy-steps", type=int, default=500)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--levels", default="60:0,60:150,600:1500",
                    help="heavy levels, thermal:attitude substeps per 1 ms step (0: the attitude as it is)")
    ap.add_argument("--thermal-substeps", type=int, default=60, help=argparse.SUPPRESS)
    ap.add_argument("--attitude-substeps", type=int, default=0, help=argparse.SUPPRESS)
    ap.add_argument("--child", nargs=2, metavar=("CASE", "MASTER"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(args.child[0], args.child[1], args.heavy_steps, args.thermal_substeps, args.attitude_substeps)
        return
    levels = [tuple(int(x) for x in lv.split(":")) for lv in args.levels.split(",") if lv]
    # case name: (case kind, macro steps, thermal substeps, attitude substeps, label)
    cases = {"paper": ("paper", args.paper_steps, 1, 0, "paper (thermal every 10)")}
    for ts, ats in levels:
        what = f"thermal {ts}" + (f", attitude {ats} substeps" if ats else " substeps (attitude as it is)")
        cases[f"heavy{ts}:{ats}"] = ("heavy", max(50, args.heavy_steps * 60 // ts), ts, ats,
                                     f"heavy: all every step, {what}")
    _measure("paper", "fmu", 10, 1, 0)  # FMUs into the cache, not timed
    got: dict[str, dict[str, list[dict]]] = {c: {m: [] for m in MASTERS} for c in cases}
    for _ in range(args.repeat):
        for case, (kind, steps, ts, ats, _) in cases.items():
            for master in MASTERS:  # interleaved
                got[case][master].append(_measure(kind, master, steps, ts, ats))
                print(case, master, got[case][master][-1], flush=True)
    from bench_isolation import pipe_round_trip

    trip = min(pipe_round_trip(2000) for _ in range(args.repeat))
    cmd = (f"python benchmarks/bench_parallel.py --paper-steps {args.paper_steps} --heavy-steps {args.heavy_steps} "
           f"--repeat {args.repeat} --levels {args.levels}")
    lines = [
        "examples/paper/paper.toml under Jacobi (489 outputs recorded every 10 steps), the FMU master with the "
        "FMUs loaded in the master (`fmu`), each in its own worker process (`isolated`) and the workers' steps "
        f"overlapping (`parallel`); best (median) of {args.repeat}, each measurement in its own process, "
        "interleaved; build and initialisation excluded.",
        f"Measured on {machine()} with `{cmd}`.",
        "",
        "| system | macro steps | fmu (us/step) | isolated (us/step) | parallel (us/step) "
        "| parallel / isolated | parallel / fmu | master CPU, fmu / parallel (us/step) "
        "| worker CPU per slave step, isolated (us) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    per: dict[str, dict[str, dict[str, float]]] = {}
    for case, (_, steps, _, _, label) in cases.items():
        best = {m: min(x["wall"] for x in got[case][m]) / steps * 1e6 for m in MASTERS}
        med = {m: statistics.median(x["wall"] for x in got[case][m]) / steps * 1e6 for m in MASTERS}
        cpu = {m: min(x["cpu"] for x in got[case][m]) / steps * 1e6 for m in MASTERS}
        wcpu = min(x["worker_cpu"] / x["slave_steps"] for x in got[case]["isolated"]) * 1e6
        per[case] = {"best": best, "median": med, "master_cpu": cpu, "worker_cpu_per_slave_step": wcpu}
        lines.append(
            f"| {label} | {steps} | {best['fmu']:.0f} ({med['fmu']:.0f}) | {best['isolated']:.0f} "
            f"({med['isolated']:.0f}) | {best['parallel']:.0f} ({med['parallel']:.0f}) "
            f"| {best['parallel'] / best['isolated']:.2f} ({med['parallel'] / med['isolated']:.2f}) "
            f"| {best['parallel'] / best['fmu']:.2f} ({med['parallel'] / med['fmu']:.2f}) "
            f"| {cpu['fmu']:.0f} / {cpu['parallel']:.0f} | {wcpu:.0f} |")
    pays = [cases[c][4] for c in cases if per[c]["best"]["parallel"] < per[c]["best"]["fmu"]]
    lines += ["", "- parallel faster than the FMU master with the FMUs in the master (best of the runs): "
              + ("; ".join(pays) if pays else "**nowhere**"),
              "- parallel faster than isolated serial: " + ("; ".join(
                  cases[c][4] for c in cases if per[c]["best"]["parallel"] < per[c]["best"]["isolated"]) or "nowhere")]
    lines += ["", "Worker CPU per slave step: user + system time of the worker processes during the run "
              "(/proc/PID/stat), divided by the slave steps; it includes the FMU's own step and every pipe hand-off."]
    lines += ["", f"A bare pipe round trip of a step-sized pickled message to an echoing process: {trip * 1e6:.0f} us "
                  "(each worker pays at least this per step; `python benchmarks/bench_isolation.py`)."]
    body = "\n".join(lines)
    print(body)
    update_section("Parallel Jacobi", body)
    save_json("bench_parallel", {"command": cmd, "machine": machine(), "per_step_us": per, "runs": got,
                                 "pipe_round_trip_us": trip * 1e6})


if __name__ == "__main__":
    main()
