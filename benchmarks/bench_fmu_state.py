"""Size and cost of the FMU state layout (fmus/statecodec.py) for the paper's components.

    python benchmarks/bench_fmu_state.py [--write-readme]

For each component (paper defaults, initialised and stepped once in process)
prints the serialised state's size and the time to encode and to decode it
(best of 20); also the time to verify a cached FMU's SHA-256 (once per process
per entry). ``--write-readme`` refreshes its section of benchmarks/README.md.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

from fmus import statecodec  # noqa: E402


def _best(fn, n: int = 20) -> float:
    best = float("inf")
    for _ in range(n):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def main() -> dict:
    from _util import machine, update_section

    from cosim.registry import registry

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write-readme", action="store_true")
    args = ap.parse_args()

    rows = {}
    for model in ("CoupledMass", "Thermal", "Structure", "Attitude", "SlidingModeController", "PDController"):
        c = registry.model(model).load()()
        c.initialize(0.0)
        c.step(0.0, 0.01)
        snap = {"component": c.get_state()}
        names = lambda t: f"{t.__module__}:{t.__qualname__}"  # noqa: E731
        data = statecodec.encode(snap, "bench", names)
        resolve = lambda n: getattr(__import__(n.partition(":")[0], fromlist=["x"]), n.partition(":")[2])  # noqa: E731
        enc = _best(lambda: statecodec.encode(snap, "bench", names))
        dec = _best(lambda: statecodec.decode(data, "bench", resolve))
        rows[model] = {"bytes": len(data), "encode_ms": 1e3 * enc, "decode_ms": 1e3 * dec}
        print(f"{model:>22}: {len(data):>8} bytes  encode {1e3 * enc:7.3f} ms  decode {1e3 * dec:7.3f} ms")
    blob = np.random.default_rng(0).bytes(1 << 20)
    sha = _best(lambda: hashlib.sha256(blob).digest(), 5)
    rows["sha256_ms_per_MiB"] = 1e3 * sha
    print(f"SHA-256 of a cached FMU: {1e3 * sha:.2f} ms per MiB")
    if args.write_readme:
        lines = [f"Measured on {machine()} with `python benchmarks/bench_fmu_state.py --write-readme`: each",
                 "component with its defaults, initialised and stepped once, its whole state in the layout of",
                 "`fmus/statecodec.py` (docs/cosim.md); best of 20.", "",
                 "| component | bytes | encode (ms) | decode (ms) |", "|---|---|---|---|"]
        lines += [f"| {m} | {r['bytes']} | {r['encode_ms']:.3f} | {r['decode_ms']:.3f} |"
                  for m, r in rows.items() if isinstance(r, dict)]
        lines += ["", f"Verifying a cached FMU (SHA-256): {rows['sha256_ms_per_MiB']:.2f} ms per MiB, once per "
                  "entry and process."]
        update_section("FMU states and cache verification", "\n".join(lines))
    return rows


if __name__ == "__main__":
    main()
