"""Wall time of the one-orbit eclipse scenario, FMU and in-process masters (docs/orbit.md).

``python benchmarks/bench_orbit.py [--stop-time S]``

Both masters run the same system (:func:`hooptruss.orbit_scenario.scenario_system`, one orbit,
0.1 s base step, six components); the figures are the run alone (build, FMU instantiation and
initialisation excluded) in one process, one after the other, so their ratio is meaningful
on a shared machine. Writes the ``Orbit scenario`` section of ``benchmarks/README.md``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from _util import machine, run_wall, update_section  # noqa: E402

from hooptruss.orbit_scenario import scenario_parameters, scenario_system  # noqa: E402


def main() -> None:
    """Print and save the wall times of the scenario under both masters."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop-time", type=float, default=None, help="shorter run (s, a multiple of 10 s)")
    args = ap.parse_args()
    params = scenario_parameters()
    walls = {}
    for master in ("inprocess", "fmu"):
        s = scenario_system(params, stop_time=args.stop_time)
        walls[master] = run_wall(s, master)
        print(f"{master:9s}: {s.stop_time:g} s simulated in {walls[master]:.1f} s wall")
    what = "one orbit" if args.stop_time is None else "part of the orbit"
    body = (f"`python benchmarks/bench_orbit.py` ({machine()}): {what} ({s.stop_time:g} s, 0.1 s base step, "
            f"{round(s.stop_time / s.macro_step)} steps, six components): in-process {walls['inprocess']:.1f} s, "
            f"FMU {walls['fmu']:.1f} s (ratio {walls['fmu'] / walls['inprocess']:.2f}).")
    if args.stop_time is None:
        update_section("Orbit scenario", body)
    print(body)


if __name__ == "__main__":
    main()
