"""Step independence and cost of the thermal component (the figures of ``docs/thermal.md``).

``python benchmarks/bench_thermal.py``
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from components.thermal import Thermal  # noqa: E402


def main() -> None:
    """Print the step-independence and cost figures of ``docs/thermal.md``.

    ``python benchmarks/bench_thermal.py``
    """
    import time

    def run(h: float, t_end: float, every_s: float, **kw: Any) -> np.ndarray:
        c = Thermal(**kw)
        c.initialize(0.0)
        if c["mode"] == "geometric":
            c.set("sun_dir", [0.3, -0.4, 0.85])
        n, every = int(round(t_end / h)), int(round(every_s / h))
        out = []
        for i in range(n):
            c.step(i * h, h)
            if (i + 1) % every == 0:
                out.append(np.concatenate([c["T_mean"], c["T_y"], c["T_z"]]))
        return np.array(out)

    kw = {"t_eclipse_exit": 3.7, "penumbra_s": 8.0}
    nb = 64
    print("step independence, paper mode, eclipse exit 3.7 s, penumbra 8 s, 0..600 s, every 10 s")
    ref = run(1e-3, 600.0, 10.0, **kw)
    amp = np.max(np.hypot(ref[:, nb:2 * nb], ref[:, 2 * nb:]))
    for h in (1e-2, 0.1, 1.0, 10.0):
        r = run(h, 600.0, 10.0, **kw)
        dm = np.max(np.abs(r[:, :nb] - ref[:, :nb]) / ref[:, :nb])
        dp = np.max(np.abs(r[:, nb:] - ref[:, nb:])) / amp
        print(f"  h = {h:6g} s vs 1 ms: max |dT_mean|/T_mean = {dm:.1e}, "
              f"max |dT_y|,|dT_z| / max amplitude = {dp:.1e}")
    r1, r2 = run(1e-2, 600.0, 10.0, **kw), run(10.0, 600.0, 10.0, **kw)
    print(f"  h = 0.01 s vs 10 s: mean {np.max(np.abs(r1[:, :nb] - r2[:, :nb]) / r2[:, :nb]):.1e}, "
          f"perturbation {np.max(np.abs(r1[:, nb:] - r2[:, nb:])) / amp:.1e}")
    print("cost per step() call (64 beams)")
    for mode in ("paper", "geometric"):
        for h in (1e-3, 1e-2, 1.0, 10.0):
            c = Thermal(mode=mode)
            c.initialize(0.0)
            n = 20000 if h < 1 else 2000
            t0 = time.perf_counter()
            for i in range(n):
                c.step(i * h, h)
            print(f"  {mode:9s} h = {h:6g} s: {(time.perf_counter() - t0) / n * 1e6:6.1f} us")
    c = Thermal()
    c.initialize(0.0)
    t0 = time.perf_counter()
    for _ in range(2000):
        c.set_state(c.get_state())
    print(f"  get_state + set_state: {(time.perf_counter() - t0) / 2000 * 1e6:.1f} us")
    # budgets that used to be asserted in tests/test_thermal*.py (a wall time is not a unit test)
    c = Thermal()
    c.initialize(0.0)
    n = 2000
    t0 = time.perf_counter()
    for i in range(n):
        c.step(i * 1e-3, 1e-3)
    per = (time.perf_counter() - t0) / n
    print(f"  paper mode, h = 1 ms, {n} steps from t = 0: {per * 1e6:.1f} us per step (budget 500 us)")
    from hooptruss.reproduce import thermal as section

    t0 = time.perf_counter()
    section.run("thermal")
    print(f"`cosim reproduce --only thermal` section run: {time.perf_counter() - t0:.2f} s (budget 10 s)")


if __name__ == "__main__":
    main()
