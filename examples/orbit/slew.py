"""Master script: the flexible spacecraft through a 30 deg yaw slew (docs/orbit.md, "The slew scenario").

Run ``python examples/orbit/slew.py`` (in-process master; ``--master fmu`` for the FMUs,
``--variant saturating`` for the wheel-saturating variant, ``--reference`` to compare with
the monolithic reference, ``--write-toml`` to regenerate ``slew.toml``,
``slew_saturating.toml`` and ``tumble.toml``). The system is
:func:`hooptruss.slew_scenario.slew_system`: orbit (gravity gradient), structure, attitude,
the slew PID with feedforward, wheels and the slew command, every one at the 0.01 s macro
step, the controller sampling every 2 s.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from hooptruss.slew_scenario import slew_axis, slew_parameters, slew_system, write_system_files


def _cols(r, base: str) -> np.ndarray:
    names = sorted((c for c in r.columns if c.startswith(base + "[")), key=lambda c: int(c[len(base) + 1:-1]))
    return np.column_stack([r.column(c) for c in names])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--master", choices=("fmu", "inprocess"), default="inprocess")
    ap.add_argument("--variant", choices=("nominal", "saturating"), default="nominal")
    ap.add_argument("--macro-step", type=float, default=0.01, help="macro step (s), dividing 2 s")
    ap.add_argument("--reference", action="store_true", help="compare with the monolithic reference")
    ap.add_argument("--write-toml", action="store_true", help="regenerate the system files and stop")
    args = ap.parse_args()
    if args.write_toml:
        for p in write_system_files():
            print(f"wrote {p}")
        return
    params = slew_parameters(args.variant)
    s = slew_system(params, macro_step=args.macro_step, record_every=max(1, round(2.0 / args.macro_step)))
    t = time.perf_counter()
    with s.build(args.master) as ex:
        r = ex.run()
    print(f"{args.master} master, {args.variant}: {r.steps} steps in {time.perf_counter() - t:.1f} s")
    axis = slew_axis()
    euler, Tc, h, H = (_cols(r, b) for b in ("attitude.euler", "controller.Tc", "wheels.h", "attitude.H"))
    print(f"final attitude {np.degrees(euler[-1]).round(4)} deg (commanded "
          f"{math.degrees(params['command']['euler_end'][axis]):g} deg about axis {axis})")
    print(f"peak command {np.abs(Tc).max():.4g} N m, peak wheel momentum {np.abs(h).max():.4g} N m s, "
          f"torque limit reached: {bool(r.column('wheels.torque_saturated').any())}, "
          f"capacity reached: {bool(r.column('wheels.momentum_saturated').any())}")
    print(f"momentum drift from the first step: "
          f"{np.linalg.norm(H[1:] - H[1], axis=1).max() / max(np.linalg.norm(H[1]), 1e-300):.3e} (relative)")
    if args.reference:
        from hooptruss.reference_orbit import OrbitReference
        from hooptruss.reproduce.coupling import QUANTITIES, errors_vs_reference

        ref = OrbitReference(params, sampled=True).run(s.stop_time, record_interval=2.0)
        run = {k: _cols(r, v) for k, v in QUANTITIES.items()}
        run["t"] = r.time
        e = errors_vs_reference(run, {"t": ref.t, "euler": ref.euler, "w": ref.w, "eta": ref.eta, "h": ref.h})
        print("errors against the reference:", {k: f"{v:.3e}" for k, v in e.items()})


if __name__ == "__main__":
    main()
