"""Seeded stand-alone runs of the four paper components: the reference outputs of their numerics.

Each case builds one component, initialises it and steps it ``N`` times with
seeded random inputs (set from outside with :meth:`components.base.Component.set`,
as a master does), recording every output after every step. The same script
ran on 464965c (the components' numpy formulation) and
its output is committed as ``tests/data/component_reference.npz``, together
with the table of the paper's 1 s controlled run in process (:func:`paper_run`,
the CSV's columns); ``tests/test_component_reference.py`` checks today's code
against both.

Regenerate (only when a physics change is intended, and say so in the commit)::

    git -C /work/main worktree add /tmp/base12 464965c     # or the commit to compare with
    OPENBLAS_NUM_THREADS=1 PYTHONPATH=/tmp/base12 python tests/component_cases.py tests/data/component_reference.npz

One BLAS thread: the modal eigensolve's last bits depend on the number of BLAS
threads, and the structure and attitude outputs (and, through the sliding-mode
switching, the whole paper run) carry them. Today's code runs the solve on one
thread by default (``components.blas_threads``, needs threadpoolctl, in the
``test`` extra), so the reference is made the same way.

Run as a script, ``sys.path[0]`` is ``tests/``, so ``components`` comes from
``PYTHONPATH``: the tree under test. The script only uses the public API that
both trees share.
"""

from __future__ import annotations

import math
import sys
from typing import Callable

import numpy as np

#: case name -> (component factory, step size, number of steps, input generator per step)
Case = tuple[Callable[[], object], Callable[[int], float], int, Callable[[np.random.Generator, int], dict]]


def _thermal_inputs(rng: np.random.Generator, k: int) -> dict:
    return {"sun_dir": rng.standard_normal(3)}


def _structure_inputs(rng: np.random.Generator, k: int, state: dict) -> dict:
    # temperatures change every 5 steps (the thermal runs at a multiple of the structure's step);
    # rates every step
    if k % 5 == 0 or "T_mean" not in state:
        state["T_mean"] = 330.0 + 40.0 * rng.standard_normal(64)
        state["T_y"] = 3.0 * rng.standard_normal(64)
        state["T_z"] = 3.0 * rng.standard_normal(64)
    return {**state, "w": 2e-3 * rng.standard_normal(3), "w_dot": 1e-3 * rng.standard_normal(3)}


def _attitude_inputs(rng: np.random.Generator, k: int) -> dict:
    th = 1e-6 * rng.standard_normal(3) if k % 3 else np.zeros(3)  # zero theta_res too
    return {"Tc": 0.03 * rng.standard_normal(3), "D": 1e-3 * rng.standard_normal(3),
            "eta_dot": 1e-3 * rng.standard_normal(3), "theta_res": th}


def _controller_inputs(scale: float, lock: bool = False):
    def gen(rng: np.random.Generator, k: int) -> dict:
        e = scale * rng.standard_normal(3)
        if lock and k % 2 == 0:
            e[1] = math.pi / 2 - 1e-8 * rng.random()  # cos(pitch) < GIMBAL_LOCK_COS: the fallback
        return {"euler": e, "w": 0.1 * scale * rng.standard_normal(3),
                "euler_cmd": scale * rng.standard_normal(3)}
    return gen


def cases() -> dict[str, Case]:
    """Every reference case (name -> factory, step size of step ``k``, steps, inputs)."""
    from components.attitude import Attitude
    from components.controller import PDController, SlidingModeController
    from components.structure.component import StructureModal
    from components.thermal import Thermal

    def stateful(f):
        state: dict = {}
        return lambda rng, k: f(rng, k, state)

    none = lambda rng, k: {}  # noqa: E731
    return {
        "thermal_paper": (lambda: Thermal(mode="paper", beta0_deg=60.0, T0=330.0), lambda k: 1e-2, 60, none),
        "thermal_paper_rk4": (lambda: Thermal(mode="paper", T0=300.0), lambda k: 3.0, 8, none),
        "thermal_geometric": (lambda: Thermal(mode="geometric", t_eclipse_exit=0.015, penumbra_s=0.05),
                              lambda k: 1e-2, 40, _thermal_inputs),
        "thermal_geometric_rk4": (lambda: Thermal(mode="geometric", t_eclipse_exit=1.0, penumbra_s=4.0,
                                                  max_substep=0.7),
                                  lambda k: 2.5, 8, _thermal_inputs),
        "structure": (lambda: StructureModal(), lambda k: 1e-3, 40, stateful(_structure_inputs)),
        "structure_variants": (lambda: StructureModal(torque_model="external_torque", centrifugal=False,
                                                      zeta=0.02, eta0=[1e-4, -2e-4, 3e-4]),
                               lambda k: 1e-3 * (1 + k % 3), 30, stateful(_structure_inputs)),
        "structure_pinned": (lambda: StructureModal(recoil=False, static_correction=False, zeta=0.01,
                                                    eta_dot0=[1e-3, 0.0, -1e-3]),
                             lambda k: 2e-3, 30, stateful(_structure_inputs)),
        "attitude": (lambda: Attitude(w0=[1e-3, -2e-3, 5e-4]), lambda k: 1e-3, 60, _attitude_inputs),
        "attitude_substeps": (lambda: Attitude(q0=[0.9, 0.1, -0.3, 0.2], w0=[0.02, 0.01, -0.03],
                                               torque_model="external_torque"),
                              lambda k: 0.035, 30, _attitude_inputs),
        "attitude_rigid": (lambda: Attitude(coupling="rigid", w0=[0.1, 0.0, 0.0]), lambda k: 1e-3, 30,
                           _attitude_inputs),
        "attitude_hub_only": (lambda: Attitude(coupling="hub_only", q0=[0.0, 1.0, 0.0, 0.0]),
                              lambda k: 1e-2, 30, _attitude_inputs),
        "smc": (lambda: SlidingModeController(sample_time=1e-3), lambda k: 1e-3, 60, _controller_inputs(0.01)),
        "smc_sign_backward": (lambda: SlidingModeController(switching="sign", derivative="backward"),
                              lambda k: 1e-3, 40, _controller_inputs(0.01)),
        "smc_windup_lock": (lambda: SlidingModeController(anti_windup=True, sample_time=2e-3),
                            lambda k: 1e-3, 40, _controller_inputs(0.5, lock=True)),
        "pd": (lambda: PDController(Ki=[0.01, 0.02, 0.03]), lambda k: 1e-3, 30, _controller_inputs(0.05)),
    }


def output_row(c) -> np.ndarray:
    """Every output of ``c``, flattened in declaration order (Booleans as 0/1)."""
    return np.concatenate([np.atleast_1d(np.asarray(c.get(p.name), dtype=float))
                           for p in c.ports_of("output")])


def run_case(case: Case, seed: int = 12) -> np.ndarray:
    """Outputs after initialisation and after each step, shape ``(N + 1, n_outputs)``."""
    make, step, n, inputs = case
    rng = np.random.default_rng(seed)
    c = make()
    c.initialize(0.0)
    rows = [output_row(c)]
    t = 0.0
    for k in range(n):
        for name, v in inputs(rng, k).items():
            c.set(name, v)
        h = step(k)
        c.step(t, h)
        t += h  # the same sum in both trees: only the components differ
        rows.append(output_row(c))
    return np.array(rows)


def run_all() -> dict[str, np.ndarray]:
    """Every case's recorded outputs."""
    return {name: run_case(case) for name, case in cases().items()}


def paper_run(stop_time: float = 1.0) -> tuple[list[str], np.ndarray]:
    """The paper's controlled run (examples/paper/paper.toml), in process: CSV columns and rows."""
    from pathlib import Path

    from cosim.system.system import System

    s = System.from_toml(Path(__file__).resolve().parent.parent / "examples" / "paper" / "paper.toml")
    s.stop_time = stop_time
    ex = s.build("inprocess")
    ex.start()
    res = ex.run()
    ex.terminate()
    return ["time", *res.columns], np.column_stack([res.time, res.values])


if __name__ == "__main__":
    out = sys.argv[1] if len(sys.argv) > 1 else "component_reference.npz"
    res = run_all()
    cols, rows = paper_run(1.0)
    res["paper_1s"] = rows
    res["paper_1s_columns"] = np.array(cols)
    np.savez_compressed(out, **res)
    print(f"{out}: " + ", ".join(f"{k} {v.shape}" for k, v in res.items()))
