"""Our master against ECOS (ecospy) on the same FMUs and the same SSP archives.

Both masters run one archive written by ``cosim export-ssp`` (cosim.system.ssp.write_ssp), so
the FMUs, parameter values and connections are the same bytes:

* ``oscillator``: examples/oscillator.toml under Jacobi, 10 s at 1 ms (10 000 macro steps);
* ``paper``: examples/paper/paper.toml under Jacobi, 1 s at 1 ms (1000 macro steps), every
  component stepping every macro step (the thermal model too: ECOS has no step multiples).

ECOS loads the archive with ``EcosSimulation(ssp_path=..., step_size=...)`` and applies the
archive's one parameter set with ``init(parameter_set=<system name>)``; ours reads it with
``read_ssp`` and runs it with the FMU master. Nothing is recorded by either (ECOS without a
listener or CSV writer, ours with ``record = []``). Each measurement is one host in its own
process (the FMUs load their own Python in it); the processes alternate (ours, ECOS, ours, ...)
so a change of machine load hits both alike, and the best of ``--repeat`` counts. Timed:

* ``start``: from nothing to ready to step (archive read, FMUs loaded and instantiated,
  parameters set, initialised);
* ``run``: the macro steps;
* ``whole``: both.

Before timing, both masters run each archive once more recording a few outputs at the end
time, and the values must agree to 1e-12 relative (the same system ran: an ECOS that applied
no parameter set would run on the FMUs' defaults and fail this check).

Prints the table and saves it (benchmarks/results/bench_ecos.json, benchmarks/README.md
section "ECOS"). Needs the ``bench`` extra (``pip install -e .[bench]``) and, on Debian, the
TBB runtime ECOS links against (``apt-get install libtbb12``).

    python benchmarks/bench_ecos.py [--repeat 5] [--case oscillator|paper|both] [--baseline TREE]

With ``--baseline TREE`` (a checkout of another commit) that tree's master runs the same archives
as a third host, interleaved with the other two.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

from _util import child_env, machine, save_json, update_section  # noqa: E402

#: case -> (system file, stop time, outputs compared at the end)
CASES = {
    "oscillator": (ROOT / "examples" / "oscillator.toml", 10.0,
                   ["mass1.x", "mass1.v", "mass2.x", "mass2.F_coupling"]),
    "paper": (ROOT / "examples" / "paper" / "paper.toml", 1.0,
              ["attitude.w[1]", "attitude.w[2]", "structure.eta[1]", "thermal.T_mean[1]", "controller.Tc[1]"]),
}


def export(case: str, out: Path) -> Path:
    """The case's archive: Jacobi, every component every macro step, the case's stop time."""
    from cosim.system.ssp import write_ssp
    from cosim.system.system import System

    toml, stop, _ = CASES[case]
    s = System.from_toml(toml)
    s.algorithm, s.order, s.stop_time = "jacobi", None, stop
    for spec in s.components.values():
        spec.step_multiple = 1
    write_ssp(s, out)
    return out


def _ours(ssp: str, record: list[str] | None) -> dict:
    from cosim.system.ssp import read_ssp

    t0 = time.perf_counter()
    s = read_ssp(ssp)
    s.record = record or []
    ex = s.build("fmu")
    ex.start()
    t1 = time.perf_counter()
    result = ex.run()
    t2 = time.perf_counter()
    last = {c: float(result.column(c)[-1]) for c in record} if record else {}
    ex.terminate()
    return {"start": t1 - t0, "run": t2 - t1, "last": last}


def _ecos(ssp: str, record: list[str] | None) -> dict:
    from ecospy import EcosSimulation

    from cosim.system.ssp import read_ssp

    spec = read_ssp(ssp)  # the step and the set's name (not timed: ECOS reads the archive itself)
    n = int(round((spec.stop_time - spec.start_time) / spec.macro_step))
    t0 = time.perf_counter()
    sim = EcosSimulation(ssp_path=ssp, step_size=spec.macro_step)
    sim.init(parameter_set=spec.name)
    t1 = time.perf_counter()
    sim.step(n)
    t2 = time.perf_counter()
    last = {c: sim.get_real(c.replace(".", "::", 1)) for c in record} if record else {}
    return {"start": t1 - t0, "run": t2 - t1, "last": last, "steps": n, "time": sim.get_time()}


def child(master: str, ssp: str, record: str) -> None:
    """One measurement in this process; prints its JSON."""
    cols = json.loads(record) if record else None
    out = (_ours if master == "ours" else _ecos)(ssp, cols)
    print(json.dumps(out), flush=True)
    os._exit(0)  # pythonfmu's binary can abort at interpreter teardown, after the results


def _measure(master: str, ssp: Path, record: list[str] | None = None, tree: Path | None = None) -> dict:
    """One measurement in a fresh process; ``tree``: run our master from that checkout instead."""
    root = tree or ROOT
    env = child_env(root)  # the bytecode cache on, as a user has it
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", "ours" if master == "base" else master,
           "--ssp", str(ssp), "--record", json.dumps(record) if record else ""]
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=3600, cwd=str(root))
    if out.returncode != 0 or not out.stdout.strip():
        raise SystemExit(f"bench_ecos: {master} on {ssp.name} failed (rc {out.returncode}): "
                         f"{out.stderr.strip()[-800:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def check_same(case: str, ssp: Path) -> float:
    """Both masters' outputs at the end time; the largest relative difference (SystemExit above 1e-12)."""
    cols = CASES[case][2]
    a, b = _measure("ours", ssp, cols)["last"], _measure("ecos", ssp, cols)["last"]
    worst = max(abs(a[c] - b[c]) / max(abs(a[c]), 1e-300) for c in cols)
    if worst > 1e-12:
        raise SystemExit(f"bench_ecos: {case}: the masters disagree (largest relative difference {worst:.3g}): "
                         f"ours {a}, ECOS {b}")
    return worst


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--case", choices=[*CASES, "both"], default="both")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--ssp", help=argparse.SUPPRESS)
    ap.add_argument("--record", default="", help=argparse.SUPPRESS)
    ap.add_argument("--baseline", type=Path, default=None,
                    help="a checkout of another commit: its master runs the same archives too (interleaved)")
    args = ap.parse_args()
    if args.child:
        child(args.child, args.ssp, args.record)
        return
    try:
        import ecospy  # noqa: F401
    except (ImportError, OSError) as exc:
        raise SystemExit(f"bench_ecos: ecospy cannot be loaded ({exc}); pip install -e .[bench], and on Debian "
                         "apt-get install libtbb12") from None
    cases = list(CASES) if args.case == "both" else [args.case]
    results: dict[str, dict] = {}
    with tempfile.TemporaryDirectory(prefix="bench_ecos_") as tmp:
        for case in cases:
            ssp = export(case, Path(tmp) / f"{case}.ssp")
            diff = check_same(case, ssp)
            runs: dict[str, list[dict]] = {"ours": [], "ecos": [], **({"base": []} if args.baseline else {})}
            for _ in range(args.repeat):
                for master in runs:  # interleaved, one host per process
                    runs[master].append(_measure(master, ssp, tree=args.baseline if master == "base" else None))
            best = {m: {k: min(r[k] for r in rs) for k in ("start", "run")} for m, rs in runs.items()}
            for m, rs in runs.items():
                best[m]["whole"] = min(r["start"] + r["run"] for r in rs)
            results[case] = {"runs": runs, "best": best, "end_values_max_rel_diff": diff,
                             "steps": int(round(CASES[case][1] / 1e-3))}
    cmd = f"python benchmarks/bench_ecos.py --repeat {args.repeat} --case {args.case}" + \
        (f" --baseline {args.baseline}" if args.baseline else "")
    rows = []
    for case, r in results.items():
        b = r["best"]
        for k in ("run", "start", "whole"):
            extra = f" {b['base'][k]:.3f} | {b['base'][k] / b['ours'][k]:.2f} |" if args.baseline else ""
            rows.append(f"| {case} ({r['steps']} steps) | {k} | {b['ours'][k]:.3f} | {b['ecos'][k]:.3f} | "
                        f"{b['ecos'][k] / b['ours'][k]:.2f} |{extra}")
    head = "| case | part | ours (s) | ECOS (s) | ECOS / ours |" + \
        (" ours, baseline (s) | baseline / ours |" if args.baseline else "")
    rule = "|---|---|---|---|---|" + ("---|---|" if args.baseline else "")
    body = "\n".join([
        "Our FMU master against ECOS (ecospy), the same SSP archive (`cosim export-ssp`: the same FMUs, "
        "parameter set and connections), Jacobi, every component every 1 ms macro step, nothing recorded; "
        f"best of {args.repeat}, each measurement one host in its own process, interleaved. `start` is reading "
        "the archive to ready to step (FMUs loaded, instantiated, initialised), `run` the macro steps. Both "
        "masters' outputs at the end time agree to 1e-12 relative (checked before timing).",
        f"Measured on {machine()} with `{cmd}`.",
        "",
        head,
        rule,
        *rows,
        "",
        "- a ratio below 1 means ECOS is faster" +
        (f"; baseline: our master from {args.baseline} on the same archives" if args.baseline else ""),
    ])
    print(body)
    save_json("bench_ecos", {"command": cmd, "machine": machine(), "repeat": args.repeat, "results": results,
                             "table": body})
    update_section("ECOS", body)


if __name__ == "__main__":
    main()
