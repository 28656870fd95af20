"""A rigid antenna (``coupling = 'rigid'`` or ``'hub_only'``) with the structure's D connected is refused.

The structure's flexible torque ``D`` (eq. 24) comes from the antenna's deformation; with
``delta = 0`` there is none, and a ``D`` left connected from a flexible structure changes the
angular momentum of a body that no external torque acts on (the free tumble's ``H`` drifted by
1.7 times its initial value in 200 s). The system build names the input and the reason in one
line, in process and with FMUs alike; without that connection a rigid body conserves ``H``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from components.attitude import Attitude
from cosim import System
from cosim.errors import ConfigurationError

TUMBLE = Path(__file__).resolve().parent.parent / "examples" / "orbit" / "tumble.toml"


def _tumble(coupling: str) -> System:
    s = System.from_toml(TUMBLE)
    s.components["attitude"].parameters["coupling"] = coupling
    s.stop_time = 0.2
    return s


@pytest.mark.parametrize("coupling", ["rigid", "hub_only"])
def test_rigid_antenna_with_d_connected_is_refused_in_one_line(coupling):
    with pytest.raises(ConfigurationError) as info:
        _tumble(coupling).build(master="inprocess")
    msg = str(info.value)
    assert "\n" not in msg
    assert f"attitude.D is connected, but coupling = {coupling!r} models a rigid antenna" in msg


def test_flexible_coupling_with_d_connected_builds():
    ex = _tumble("flexible").build(master="inprocess")
    ex.terminate()


def test_rigid_antenna_without_the_d_connection_builds():
    s = _tumble("rigid")
    s.connections = [c for c in s.connections if not str(getattr(c, "target", c)).endswith("attitude.D")]
    ex = s.build(master="inprocess")
    try:
        ex.run()
    finally:
        ex.terminate()


@pytest.mark.slow
def test_the_fmu_master_refuses_the_same():
    with pytest.raises(ConfigurationError, match=r"attitude\.D is connected, but coupling = 'rigid'"):
        _tumble("rigid").build(master="fmu")


def _momentum_drift(coupling: str, d_amplitude: float, steps: int = 200, h: float = 0.1) -> float:
    """max |H(t) - H(0)| / |H(0)| of a free tumble of the attitude alone, fed a random D."""
    rng = np.random.default_rng(7)
    a = Attitude(coupling=coupling, w0=[0.001, -0.002, 0.0015])
    a.initialize(0.0)
    h0 = a.get("H")
    drift = 0.0
    for k in range(steps):
        a.set("D", d_amplitude * rng.standard_normal(3))
        a.step(k * h, h)
        drift = max(drift, float(np.linalg.norm(a.get("H") - h0) / np.linalg.norm(h0)))
    return drift


@pytest.mark.parametrize("coupling", ["rigid", "hub_only"])
def test_a_free_rigid_body_conserves_its_momentum_and_d_would_break_it(coupling):
    assert _momentum_drift(coupling, d_amplitude=0.0) < 1e-9  # Euler's equations, RK4 at 0.1 s
    assert _momentum_drift(coupling, d_amplitude=0.05) > 1e-3  # why a connected D is refused
