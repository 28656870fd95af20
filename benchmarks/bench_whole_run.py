"""A whole `cosim run` of the paper's 10 s with FMUs against in process, start-up included.

Runs ``cosim run examples/paper/paper.toml --master {fmu,inprocess} --quiet --csv FILE`` (the
paper's 10 s controlled run, Gauss-Seidel, thermal every 10 steps, the CSV written) in a fresh
interpreter each time, interleaved (fmu, inprocess, fmu, ...), best of ``--repeat``, wall time
of the whole process: start-up (imports, FMU cache look-up, extraction, loading, instantiation),
the run and the CSV. The FMUs are built into the cache first, so no build is timed. Both
masters' CSVs must be equal byte for byte (checked on the first pair).

Prints and saves the figures (benchmarks/results/bench_whole_run.json, benchmarks/README.md
section "Whole run: FMUs against in process").

    python benchmarks/bench_whole_run.py [--repeat 5] [--stop-time 10]
"""

from __future__ import annotations

import argparse
import filecmp
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _util import child_env, machine, save_json, update_section  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "examples" / "paper" / "paper.toml"


def _run(master: str, stop: float, csv: Path, env: dict) -> float:
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "cosim", "run", str(PAPER), "--stop-time", repr(stop), "--master",
                    master, "--quiet", "--csv", str(csv)], check=True, env=env, cwd=ROOT, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--stop-time", type=float, default=10.0)
    args = ap.parse_args(argv)
    env = child_env(ROOT)
    best = {"fmu": float("inf"), "inprocess": float("inf")}
    with tempfile.TemporaryDirectory() as tmp:
        csv = {m: Path(tmp) / f"{m}.csv" for m in best}
        _run("fmu", 0.001, csv["fmu"], env)  # builds or finds the FMUs
        for k in range(args.repeat):
            for m in best:
                best[m] = min(best[m], _run(m, args.stop_time, csv[m], env))
            if k == 0 and not filecmp.cmp(csv["fmu"], csv["inprocess"], shallow=False):
                raise SystemExit("bench_whole_run: the FMU and in-process CSVs differ")
    ratio = best["fmu"] / best["inprocess"]
    cmd = f"python benchmarks/bench_whole_run.py --repeat {args.repeat} --stop-time {args.stop_time:g}"
    print(f"FMUs {best['fmu']:.2f} s, in process {best['inprocess']:.2f} s: {ratio:.2f}x")
    save_json("bench_whole_run", {"command": cmd, "machine": machine(), "repeat": args.repeat,
                                  "stop_time": args.stop_time, "best_s": best, "ratio": ratio})
    update_section("Whole run: FMUs against in process", f"""
Measured on {machine()} with `{cmd}`: `cosim run examples/paper/paper.toml --stop-time
{args.stop_time:g} --master fmu|inprocess --quiet --csv FILE` in a fresh interpreter (start-up, run and CSV),
best of {args.repeat} interleaved runs, the FMUs already in the cache; both CSVs equal byte for byte. The
children run with Python's bytecode cache on, as a user's Python has it (`PYTHONDONTWRITEBYTECODE`
dropped from their environment: with it, both masters compile their modules again at every start).

| run | wall (s) |
|---|---|
| FMUs | {best['fmu']:.2f} |
| in process | {best['inprocess']:.2f} |

- FMUs / in process: **{ratio:.2f}x**
""")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
