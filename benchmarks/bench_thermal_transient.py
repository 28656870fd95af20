"""Wall time of the long thermal scenario (examples/paper/thermal_transient.toml) with FMUs.

Prints one line per master: the wall time of the 4000 s run (thermal every 1 s,
structure every 0.5 s) with FMU slaves and with in-process slaves, build and
initialisation excluded, best of ``--repeat``; optionally with the Rerun recorder
attached (``--rrd``). The target is under a minute with FMUs.

    python benchmarks/bench_thermal_transient.py [--repeat 1] [--rrd]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _util import run_wall  # noqa: E402

from cosim.system.system import System  # noqa: E402

SCENARIO = Path(__file__).resolve().parent.parent / "examples" / "paper" / "thermal_transient.toml"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--rrd", action="store_true", help="attach the Rerun recorder (to a temporary file)")
    args = ap.parse_args()
    for master in ("fmu", "inprocess"):
        best = float("inf")
        for _ in range(args.repeat):
            s = System.from_toml(SCENARIO)
            observers = []
            if args.rrd:
                from cosim.registry import registry
                from cosim.observers.rerun import RerunRecorder

                tmp = Path(tempfile.mkdtemp()) / "tt.rrd"
                observers.append(RerunRecorder(path=tmp, extras=registry.extras_for(s)))
            best = min(best, run_wall(s, master, observers))
        print(f"thermal_transient {s.stop_time:g} s, {master} master{' + rrd' if args.rrd else ''}: "
              f"{best:.2f} s wall")


if __name__ == "__main__":
    main()
