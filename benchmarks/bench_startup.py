"""Start-up of `cosim run` with FMUs against in process, and what remembering module closures saves.

Runs ``cosim run examples/paper/paper.toml --stop-time 0.001`` (one macro step: almost all of
it is start-up) in a fresh interpreter, interleaved: in process, with FMUs (closure store warm,
the normal case after the first run), and with FMUs while the closure store is unusable (every
start parses the component modules again, as before the store). Best of ``--repeat``. The FMUs
are built into the cache first, so no build is timed.

    python benchmarks/bench_startup.py --repeat 5 [--baseline CHECKOUT]

``--baseline`` interleaves another checkout's in-process and FMU starts with these and prints
both; it saves nothing (the committed figures are this tree's alone).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _util import child_env, machine, save_json, update_section  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "examples" / "paper" / "paper.toml"


def _run(master: str, csv: Path, env: dict, tree: Path = ROOT) -> float:
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "cosim", "run", str(tree / PAPER.relative_to(ROOT)), "--stop-time", "0.001",
                    "--master", master, "--quiet", "--csv", str(csv)], check=True, env=env, cwd=tree,
                   stdout=subprocess.DEVNULL)
    return time.perf_counter() - t


def _median(xs: list[float]) -> float:
    xs = sorted(xs)
    n = len(xs)
    return xs[n // 2] if n % 2 else 0.5 * (xs[n // 2 - 1] + xs[n // 2])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--baseline", type=Path, default=None,
                    help="a checkout of another commit: its in-process and FMU starts interleaved with these")
    args = ap.parse_args(argv)
    env = child_env(ROOT)
    base = args.baseline.resolve() if args.baseline else None
    benv = child_env(base) if base else None
    runs: dict[str, list[float]] = {"inprocess": [], "fmu": [], "base_inprocess": [], "base_fmu": []}
    with tempfile.TemporaryDirectory() as tmp:
        csv = Path(tmp) / "s.csv"
        _run("fmu", csv, env)  # builds or finds the FMUs, fills the closure store
        if base:
            _run("fmu", csv, benv, base)
        # the store made unusable for the third case: its path taken by a folder in a private cache copy
        cold = {**env, "COSIM_FMU_CACHE": str(Path(tmp) / "cache")}
        _run("fmu", csv, cold)  # builds into the private cache
        store = Path(tmp) / "cache" / "closures.json"
        if store.exists():
            store.unlink()
        store.mkdir()
        best = {"inprocess": float("inf"), "fmu": float("inf"), "fmu_no_store": float("inf")}
        for _ in range(args.repeat):
            for m in ("inprocess", "fmu"):
                runs[m].append(_run(m, csv, env))
            best["fmu_no_store"] = min(best["fmu_no_store"], _run("fmu", csv, cold))
            if base:
                for m in ("inprocess", "fmu"):
                    runs[f"base_{m}"].append(_run(m, csv, benv, base))
    best["inprocess"], best["fmu"] = min(runs["inprocess"]), min(runs["fmu"])
    extra = best["fmu"] - best["inprocess"]
    saved = best["fmu_no_store"] - best["fmu"]
    # each FMU start less the in-process start right before it: on a machine whose speed drifts,
    # the two bests can come from different spells
    pair = _median([f - i for i, f in zip(runs["inprocess"], runs["fmu"])])
    print(f"in process {best['inprocess']:.2f} s, FMUs {best['fmu']:.2f} s (+{extra:.2f} s; median of the "
          f"pairs +{pair:.2f} s), FMUs without the closure store {best['fmu_no_store']:.2f} s (the store saves "
          f"{saved:.2f} s)")
    out = {"machine": machine(), "repeat": args.repeat, "best_s": best, "fmu_extra_s": extra,
           "fmu_extra_pair_median_s": pair, "store_saves_s": saved, "runs_s": runs}
    if base:
        bi, bf = min(runs["base_inprocess"]), min(runs["base_fmu"])
        bpair = _median([f - i for i, f in zip(runs["base_inprocess"], runs["base_fmu"])])
        print(f"baseline {base}: in process {bi:.2f} s, FMUs {bf:.2f} s (+{bf - bi:.2f} s; median of the "
              f"pairs +{bpair:.2f} s)")
        out.update(baseline=str(base), baseline_extra_s=bf - bi, baseline_extra_pair_median_s=bpair)
        return 0  # a comparison: the committed figures stay those of this tree alone
    save_json("bench_startup", out)
    update_section("Start-up: FMUs against in process", f"""
Measured on {machine()} with `python benchmarks/bench_startup.py --repeat {args.repeat}`: `cosim run
examples/paper/paper.toml --stop-time 0.001` (one macro step, so start-up is nearly all of it) in a
fresh interpreter, best of {args.repeat} interleaved runs, the FMUs already in the cache.

| run | wall (s) |
|---|---|
| in process | {best['inprocess']:.2f} |
| FMUs (module closures remembered) | {best['fmu']:.2f} |
| FMUs, closure store unusable (every start parses the modules) | {best['fmu_no_store']:.2f} |

FMUs add {extra:.2f} s to the start (the median of the {args.repeat} interleaved pairs' differences:
{pair:.2f} s); remembering the module closures
(`fmus.adapter.CLOSURE_STORE`) saves {saved:.2f} s of it. The children run with Python's bytecode
cache on, as a user's Python has it (`PYTHONDONTWRITEBYTECODE` dropped from their environment).
The FMUs carry hash-checked `.pyc` files of their modules, so loading them compiles nothing on
this Python; a cache entry's full check is remembered (`<entry>.verified`) and it is extracted
once (`<entry>.<sha>.unpacked`); the four FMUs share the modules they have in common
(`fmus/shared_code.py`), so the structure's modal model is computed once. What is left is fmpy's
import, reading the four model descriptions back from their store, loading the binaries, the
FMUs' variable tables, and the master importing the components a second time (for their
parameters and the cache key) beside the FMUs' copy.
""")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
