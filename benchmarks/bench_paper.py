"""Wall time of the paper's controlled run: FMU master, in-process master, bare components.

Prints and saves (benchmarks/README.md, section "Paper system: controlled 10 s run";
JSON in benchmarks/results/bench_paper.json), per macro step, the 10 s
controlled run of examples/paper/paper.toml (10 000 macro steps of 1 ms,
thermal every 10, Gauss-Seidel, 489 signals recorded every 10 steps)

* with FMU slaves and with in-process slaves (same algorithm, same recording),
* the four components' own ``step()`` work alone ("bare": the same component
  objects, parameters and step pattern, inputs held, no master, no transfers,
  no recording),

the ratios FMU / in-process and in-process / bare, the wall time of the FMU run
against real time, and the monolithic reference's time (controller sampled at
1 ms, DOP853 at rtol 1e-12; ``--no-reference`` skips it). With ``--baseline
TREE`` (a checkout of another commit, e.g. ``git archive 464965c | tar -x -C
/tmp/base``) the FMU and in-process runs are also measured in that tree, in the
same run, interleaved, and the speed-ups printed. Every measurement runs in its
own process; best of ``--repeat``. Besides the wall time, each measurement
reports the CPU time of the thread that steps (``time.thread_time``; every
component, FMU or not, runs in it) over the same span: on a machine shared
with other jobs a process descheduled for a while loses wall time but no CPU
time, so the CPU ratios are the steadier ones. (This column once
was the process's CPU time, ``time.process_time``: it also counted the spin of
OpenBLAS's idle worker threads for a while after the modal analysis, 0.1-0.2 s
per run, which is not stepping work; stepping itself makes no threaded BLAS
call.)

    python benchmarks/bench_paper.py [--stop-time 10] [--repeat 2] [--baseline /tmp/base] [--no-reference]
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


def _system(stop: float):
    from cosim.system.system import System

    s = System.from_toml(PAPER)
    s.stop_time = stop
    return s


def bare_wall(stop: float) -> tuple[float, float]:
    """The components' own steps: built and initialised by the in-process master, then stepped alone.

    Returns ``(wall, cpu)`` seconds.
    """
    s = _system(stop)
    ex = s.build("inprocess")
    ex.start()
    comps = [(ex.slaves[n].component, ex.members[n].step_multiple) for n in list(ex.members)]
    h, n_steps, t0 = ex.grid.h, ex.grid.n_steps, ex.grid.t0
    t, c = time.perf_counter(), time.thread_time()
    for n in range(n_steps):
        for comp, m in comps:
            if n % m == 0:
                comp.step(t0 + n * h, min(m, n_steps - n) * h)
    wall, cpu = time.perf_counter() - t, time.thread_time() - c
    ex.terminate()
    return wall, cpu


def replay_wall(stop: float) -> tuple[float, float]:
    """The components' own steps on the run's own inputs: recorded from an in-process run, replayed.

    An in-process run (untimed) records, before every component step, the
    values of that component's inputs as the master set them; a fresh build
    then replays the same calls in the same order, writing each step's inputs
    (untimed) and timing only ``step()`` (the timers' own cost, measured on the
    same number of empty spans, subtracted). Unlike :func:`bare_wall` (inputs
    held at their initial values, so work that depends on changing inputs,
    e.g. the structure's temperature terms every thermal step, is skipped),
    this is the work the components do in the run. Returns ``(wall, cpu)``
    seconds summed over the steps.
    """
    import copy

    s = _system(stop)
    ex = s.build("inprocess")
    ex.start()
    calls: list[tuple[str, float, float, dict]] = []
    for name in list(ex.members):
        comp = ex.slaves[name].component
        inputs = [p.name for p in comp.ports_of("input")]

        def recording(t: float, h: float, _comp=comp, _step=comp.step, _name=name, _inputs=inputs) -> None:
            calls.append((_name, t, h, {p: copy.copy(_comp.values[p]) for p in _inputs}))
            _step(t, h)
        comp.step = recording
    ex.run()
    ex.terminate()
    ex = _system(stop).build("inprocess")
    ex.start()
    comps = {name: ex.slaves[name].component for name in list(ex.members)}
    plan = [(comps[name].step, comps[name].put, t, h, values) for name, t, h, values in calls]
    cp = copy.copy
    pc, pt = time.perf_counter, time.thread_time
    wall = cpu = 0.0
    for step, put, t, h, values in plan:
        for p, v in values.items():  # the step's inputs, untimed
            put(p, cp(v))
        t0, c0 = pc(), pt()
        step(t, h)
        c1, t1 = pt(), pc()
        wall += t1 - t0
        cpu += c1 - c0
    # the timers' own cost inside the timed spans (same calls, nothing between them), subtracted
    tw = tc = float("inf")
    for _ in range(5):
        w = c = 0.0
        for _ in plan:
            t0, c0 = pc(), pt()
            c1, t1 = pt(), pc()
            w += t1 - t0
            c += c1 - c0
        tw, tc = min(tw, w), min(tc, c)
    ex.terminate()
    return wall - tw, cpu - tc


def run_times(system, master: str) -> tuple[float, float]:
    """``(wall, cpu)`` seconds of ``system.build(master).run()`` alone (build and initialisation excluded)."""
    ex = system.build(master)
    ex.start()
    t, c = time.perf_counter(), time.thread_time()
    ex.run()
    wall, cpu = time.perf_counter() - t, time.thread_time() - c
    ex.terminate()
    return wall, cpu


def child(what: str, stop: float) -> None:
    """One measurement in this process; prints ``{"wall": seconds, "cpu": seconds}``."""
    if what == "bare":
        wall, cpu = bare_wall(stop)
    elif what == "replay":
        wall, cpu = replay_wall(stop)
    elif what == "reference":
        from hooptruss.reference import run_reference

        t, c = time.perf_counter(), time.thread_time()
        run_reference(stop, "smc", controller_params={"sample_time": 1e-3}, record_every=10)
        wall, cpu = time.perf_counter() - t, time.thread_time() - c
    else:
        wall, cpu = run_times(_system(stop), what)
    print(json.dumps({"wall": wall, "cpu": cpu}), flush=True)
    os._exit(0)  # an FMU with pythonfmu's binary can abort at exit (a use-after-free in its exit code) (cosim.slaves.fmu.exit_without_teardown)


def _measure(tree: Path, what: str, stop: float, cache: Path) -> tuple[float, float]:
    env = dict(os.environ, PYTHONPATH=str(tree), COSIM_FMU_CACHE=str(cache))
    out = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--child", what,
                          "--stop-time", repr(stop)], env=env, capture_output=True, text=True,
                         timeout=3600, cwd=str(tree))
    if out.returncode != 0:
        raise SystemExit(f"bench_paper: {what} in {tree} failed: {out.stderr.strip()[-600:]}")
    got = json.loads(out.stdout.strip().splitlines()[-1])
    return got["wall"], got.get("cpu", float("nan"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop-time", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--baseline", type=Path, default=None, help="a checkout of the commit to compare with")
    ap.add_argument("--no-reference", action="store_true", help="skip the monolithic reference")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    args = ap.parse_args()
    stop = args.stop_time
    if args.child:
        child(args.child, stop)
        return
    cache = Path(os.environ.get("COSIM_FMU_CACHE", Path.home() / ".cache" / "hooptruss-cosim" / "fmus"))
    runs = [("this", ROOT, "fmu"), ("this", ROOT, "inprocess"), ("this", ROOT, "bare"), ("this", ROOT, "replay")]
    if args.baseline is not None:
        base = args.baseline.resolve()
        runs += [("baseline", base, "fmu"), ("baseline", base, "inprocess")]
    if not args.no_reference:
        runs.append(("this", ROOT, "reference"))
    for k, tree in {k: t for k, t, _ in runs}.items():  # FMUs into each tree's cache, not timed
        _measure(tree, "fmu", 0.01, cache / k)
    walls: dict[str, list[float]] = {f"{k}/{w}": [] for k, _, w in runs}
    cpus: dict[str, list[float]] = {f"{k}/{w}": [] for k, _, w in runs}
    for _ in range(args.repeat):
        for k, tree, what in runs:  # interleaved
            wall, cpu = _measure(tree, what, stop, cache / k)
            walls[f"{k}/{what}"].append(wall)
            cpus[f"{k}/{what}"].append(cpu)
    best = {k: min(v) for k, v in walls.items()}
    cbest = {k: min(v) for k, v in cpus.items()}
    steps = int(round(stop / 1e-3))
    per = {k: v / steps * 1e3 for k, v in best.items()}  # ms per macro step
    cper = {k: v / steps * 1e3 for k, v in cbest.items()}
    cmd = (f"python benchmarks/bench_paper.py --stop-time {stop:g} --repeat {args.repeat}"
           + (f" --baseline {args.baseline}" if args.baseline else "") + (" --no-reference" if args.no_reference else ""))
    lines = [
        f"examples/paper/paper.toml, {stop:g} s controlled run ({steps} macro steps of 1 ms, thermal every "
        f"10, Gauss-Seidel, 489 signals recorded every 10 ms, no CSV or Rerun); best of {args.repeat}, "
        "each measurement in its own process, interleaved.",
        f"Measured on {machine()} with `{cmd}`.",
        "",
        "| run | wall (s) | per macro step (ms) | CPU per macro step (ms) |",
        "|---|---|---|---|",
    ]
    names = {"this/fmu": "FMU master (4 FMUs)", "this/inprocess": "in-process master",
             "this/bare": "bare components, inputs held (their own step() only)",
             "this/replay": "bare components, the run's inputs replayed (their own step() only)",
             "baseline/fmu": f"FMU master, baseline ({args.baseline})",
             "baseline/inprocess": f"in-process master, baseline ({args.baseline})",
             "this/reference": "monolithic reference (solve_ivp DOP853, rtol 1e-12)"}
    for k in walls:
        lines.append(f"| {names[k]} | {best[k]:.2f} | {per[k]:.3f} | {cper[k]:.3f} |" if k != "this/reference"
                     else f"| {names[k]} | {best[k]:.2f} | - | - |")
    fi = best["this/fmu"] / best["this/inprocess"]
    ib = best["this/inprocess"] / best["this/bare"]
    ir = best["this/inprocess"] / best["this/replay"]
    cfi = cbest["this/fmu"] / cbest["this/inprocess"]
    cib = cbest["this/inprocess"] / cbest["this/bare"]
    cir = cbest["this/inprocess"] / cbest["this/replay"]
    # the ratio of each interleaved pair (the FMU run and the in-process run right after it): on a
    # machine whose speed drifts over minutes, the two bests can come from different spells
    pairs = sorted(a / b for a, b in zip(walls["this/fmu"], walls["this/inprocess"]))
    pair = pairs[len(pairs) // 2] if len(pairs) % 2 else 0.5 * (pairs[len(pairs) // 2 - 1] + pairs[len(pairs) // 2])
    lines += ["",
              f"- FMU / in-process: **{fi:.2f}x** (target <= 1.15); the median of the {len(pairs)} interleaved "
              f"pairs' ratios: {pair:.2f}x (from {pairs[0]:.2f} to {pairs[-1]:.2f})",
              f"- in-process / bare, the run's inputs replayed: **{ir:.2f}x** (target <= 1.15); with the inputs "
              f"held: {ib:.2f}x",
              f"- the same in CPU time: FMU / in-process {cfi:.2f}x, in-process / bare {cir:.2f}x (replayed), "
              f"{cib:.2f}x (held)",
              f"- the FMU run against real time: **{stop / best['this/fmu']:.2f}x** faster than real time (target >= 2)"]
    ratios = {"fmu_over_inprocess": fi, "fmu_over_inprocess_pair_median": pair, "inprocess_over_bare": ib, "inprocess_over_replay": ir,
              "cpu_inprocess_over_replay": cir, "fmu_realtime_factor": stop / best["this/fmu"],
              "cpu_fmu_over_inprocess": cfi, "cpu_inprocess_over_bare": cib}
    if args.baseline is not None:
        sf = best["baseline/fmu"] / best["this/fmu"]
        si = best["baseline/inprocess"] / best["this/inprocess"]
        csf = cbest["baseline/fmu"] / cbest["this/fmu"]
        csi = cbest["baseline/inprocess"] / cbest["this/inprocess"]
        lines.append(f"- speed-up against the baseline: FMU run **{sf:.2f}x** (target >= 4), in-process {si:.2f}x; "
                     f"in CPU time {csf:.2f}x and {csi:.2f}x")
        ratios.update(fmu_speedup=sf, inprocess_speedup=si, cpu_fmu_speedup=csf, cpu_inprocess_speedup=csi)
    if "this/reference" in best:
        lines.append(f"- monolithic reference / in-process: {best['this/reference'] / best['this/inprocess']:.2f}x")
    body = "\n".join(lines)
    print(body)
    update_section("Paper system: controlled 10 s run", body)
    save_json("bench_paper", {"command": cmd, "machine": machine(), "stop_time": stop, "repeat": args.repeat,
                              "walls_s": walls, "cpu_s": cpus, "per_step_ms": per, "cpu_per_step_ms": cper,
                              "ratios": ratios,
                              "baseline": str(args.baseline) if args.baseline else None})


if __name__ == "__main__":
    main()
