"""examples/paper/thermal_transient.toml: the long shock run ends at the closed-form steady states."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from components.structure.geometry import BEAM_CLASSES
from components.thermal import Thermal, paper_class_betas
from cosim.system.system import System

SCENARIO = Path(__file__).resolve().parent.parent / "examples" / "paper" / "thermal_transient.toml"


def test_class_temperatures_end_within_1pct_of_steady_state():
    s = System.from_toml(SCENARIO)
    assert s.stop_time >= 3000.0
    ex = s.build(master="inprocess")
    ex.start()
    try:
        res = ex.run()
    finally:
        ex.terminate()
    comp = Thermal()
    comp.initialize(0.0)
    tube, cls = comp.tube(), comp.truss().beam_class
    betas = paper_class_betas(60.0)
    tm = np.column_stack([res.column(f"thermal.T_mean[{i + 1}]") for i in range(cls.size)])
    for k, name in enumerate(BEAM_CLASSES):
        ss = float(tube.steady_mean(betas[name]))
        final = tm[-1, cls == k].mean()
        assert abs(final - ss) / ss < 0.01, (name, final, ss)
        # the recording shows the rise (or, for beta = 75 deg, the fall) and the settling
        traj = tm[:, cls == k].mean(axis=1)
        assert abs(traj[0] - 330.0) < 1e-9
        assert abs(traj[-1] - traj[0]) > 10.0
        half = traj[len(traj) // 2]
        assert abs(traj[-1] - half) < abs(half - traj[0])
    u = np.column_stack([res.column(f"structure.u_nodes[{i + 1}]") for i in range(96)])
    assert np.all(np.isfinite(u)) and np.abs(u).max() > 0.0
