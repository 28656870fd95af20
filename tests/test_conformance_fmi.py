"""Issue 13: FMI conformance of our FMUs and of the master's FMU import."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cosim.cli import main as cosim_main
from cosim.slaves import FMUSlave


@pytest.fixture(scope="module")
def mass_fmu(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("fmus13")
    assert cosim_main(["build", "--out", str(out), "--model", "CoupledMass"]) == 0
    return out / "CoupledMass.fmu"


def test_outputs_are_computed_in_initialization_mode(mass_fmu):
    """Outputs are InitialUnknowns: in Initialization Mode they follow the parameters and inputs set."""
    s = FMUSlave("mass", mass_fmu)
    try:
        s.setup(0.0, 1.0)
        s.set_parameters({"x0": 0.1, "kc": 5.0})
        s.enter_initialization()
        s.writer(["x_other"])(np.array([0.3]))
        read = s.reader(["x", "F_coupling"])
        np.testing.assert_allclose(read(), [0.1, 1.0], rtol=1e-15)
        s.writer(["x_other"])(np.array([0.5]))  # an input set again in Initialization Mode
        np.testing.assert_allclose(read(), [0.1, 2.0], rtol=1e-15)
        s.initialize()
        np.testing.assert_allclose(read(), [0.1, 2.0], rtol=1e-15)
        s.do_step(0.0, 0.01)
        assert read()[0] != 0.1
    finally:
        s.terminate()
