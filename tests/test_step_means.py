"""Step means in the structure/attitude exchange (``exchange = 'mean'``): exact and conservative.

* the structure's mean ``D`` equals the average of ``D`` over the exact trajectory, computed
  independently by sub-stepping the point-value structure (``exchange = 'end'``) and
  Richardson-extrapolating the sub-step averages: held inputs, inputs linear in time, twelve
  modes (``omega h`` up to ~60 at 0.1 s, where a quadrature of the trajectory fails) and the
  paper's torque model (validation of the closed form, not a re-run of it);
* the attitude's mean ``w_dot`` integrates to the rate change it reports;
* the converged implicit exchange of step means conserves the free spacecraft's momentum at
  second order in the step, where the exchange of point values drifts at first order
  (the conservation law the exchange is built for);
* the FMU master gives the in-process results bit for bit;
* a bad ``exchange`` value is one line naming the parameter.
"""

from __future__ import annotations

import numpy as np
import pytest

from components.attitude import Attitude
from components.errors import CosimError
from components.structure.component import StructureModal
from cosim.algorithms import Implicit
from hooptruss.slew_scenario import tumble_system

RNG = np.random.default_rng(7)
#: step-mean outputs of the tumble: held under a linear waveform (cosim/algorithms/implicit.py)
HELD = ["attitude.w_dot", "structure.D", "wheels.T_body", "wheels.h_w", "wheels.h_w_dot", "controller.Tc"]


def _structure(exchange: str, eta0, eta_dot0, **params) -> StructureModal:
    c = StructureModal(zeta=0.02, exchange=exchange, **params)
    c.set("eta0", list(eta0))
    c.set("eta_dot0", list(eta_dot0))
    return c


def _inputs(nb: int) -> dict[str, np.ndarray]:
    return {"T_mean": 330.0 + 20.0 * RNG.random(nb), "T_y": 5.0 * RNG.standard_normal(nb),
            "T_z": 5.0 * RNG.standard_normal(nb), "w": np.array([0.01, -0.02, 0.015]),
            "w_dot": np.array([1e-3, 2e-3, -1.5e-3])}


def _one_step(c: StructureModal, inputs: dict, slopes: dict | None, h: float, n: int) -> np.ndarray:
    """Step ``c`` over ``h`` in ``n`` equal sub-steps from the inputs (and slopes); the mean of D at their ends."""
    for k, v in inputs.items():
        c.set(k, v)
    c.initialize(0.0)
    total = np.zeros(3)
    dt = h / n
    for i in range(n):
        if slopes:
            for k, v in inputs.items():
                c.set(k, v + i * dt * slopes[k])
            for k, d in slopes.items():
                c.set_input_derivative(k, 1, d)
        c.step(i * dt, dt)
        total += c["D"]
    return total / n


@pytest.mark.parametrize("params, linear", [
    ({}, False),
    ({}, True),
    ({"n_modes": 12}, False),
    ({"torque_model": "external_torque", "alpha_T": 1.2e-5}, True),
])
def test_mean_torque_is_the_average_of_the_exact_trajectory(params, linear):
    h = 0.1
    probe = StructureModal(**params)
    nm = int(probe.structural["n_modes"])
    eta0, eta_dot0 = 1e-3 * RNG.standard_normal(nm), 1e-3 * RNG.standard_normal(nm)
    inputs = _inputs(4 * int(probe.structural["n_bays"]))
    slopes = {k: 0.3 * v / h * RNG.standard_normal(v.shape) for k, v in inputs.items()} if linear else None
    mean = _one_step(_structure("mean", eta0, eta_dot0, **params), inputs, slopes, h, 1)
    m1 = _one_step(_structure("end", eta0, eta_dot0, **params), inputs, slopes, h, 2000)
    m2 = _one_step(_structure("end", eta0, eta_dot0, **params), inputs, slopes, h, 4000)
    ref = 2.0 * m2 - m1  # the right-endpoint rule's O(1/n) error removed
    end = _one_step(_structure("end", eta0, eta_dot0, **params), inputs, slopes, h, 1)
    scale = np.abs(ref).max()
    assert scale > 0.0
    np.testing.assert_allclose(mean, ref, rtol=0.0, atol=1e-7 * scale)
    # and the mean is not the end value (the test sees the difference it is about)
    assert np.abs(end - ref).max() > 1e-4 * scale


def test_mean_rate_derivative_integrates_to_the_rate_change():
    a = Attitude(exchange="mean", w0=[0.01, -0.02, 0.03])
    a.set("Tc", [0.01, 0.02, -0.01])
    a.initialize(0.0)
    w0 = a["w"].copy()
    a.step(0.0, 0.7)
    np.testing.assert_array_equal(a["w_dot"], (a["w"] - w0) / 0.7)
    b = Attitude(exchange="end", w0=[0.01, -0.02, 0.03])
    b.set("Tc", [0.01, 0.02, -0.01])
    b.initialize(0.0)
    b.step(0.0, 0.7)
    np.testing.assert_array_equal(a["w"], b["w"])            # the state is the same either way
    assert not np.allclose(a["w_dot"], b["w_dot"], rtol=1e-6)  # only the published w_dot differs


def _drift(exchange: str, h: float, stop: float = 20.0, master: str = "inprocess",
           derivatives: bool = True) -> tuple[float, object]:
    s = tumble_system(macro_step=h, stop_time=stop, record_every=1)
    for comp in ("structure", "attitude"):
        s.components[comp].parameters["exchange"] = exchange
    s.algorithm, s.order = Implicit(waveform="linear", hold=HELD, coupling_tolerance=1e-12,
                                       input_derivatives=derivatives), None
    s.record = ["attitude.H", "attitude.w", "structure.eta"]
    with s.build(master) as ex:
        r = ex.run()
    H = r.values[:, [r.columns.index(f"attitude.H[{i}]") for i in (1, 2, 3)]]
    return float((np.linalg.norm(H - H[0], axis=1) / np.linalg.norm(H[0])).max()), r


def test_converged_exchange_of_step_means_conserves_momentum_at_second_order():
    mean = {h: _drift("mean", h)[0] for h in (0.2, 0.1)}
    end = {h: _drift("end", h)[0] for h in (0.2, 0.1)}
    order_mean = np.log2(mean[0.2] / mean[0.1])
    order_end = np.log2(end[0.2] / end[0.1])
    assert order_mean > 1.8, mean
    assert 0.8 < order_end < 1.2, end
    assert mean[0.1] < 1e-3 * end[0.1], (mean, end)


def test_fmu_master_equals_in_process_with_step_means():
    # our FMUs take no input derivatives (docs/cosim.md): both masters given the ends' mean
    _, a = _drift("mean", 0.1, stop=1.0, master="fmu", derivatives=False)
    _, b = _drift("mean", 0.1, stop=1.0, master="inprocess", derivatives=False)
    assert a.columns == b.columns
    np.testing.assert_array_equal(a.values, b.values)
    assert a.stats == b.stats


@pytest.mark.parametrize("cls", [StructureModal, Attitude])
def test_a_bad_exchange_is_one_line_naming_the_parameter(cls):
    with pytest.raises(CosimError) as e:
        cls(exchange="middle")
    msg = str(e.value)
    assert "exchange" in msg and "'end'" in msg and "'mean'" in msg and "\n" not in msg
