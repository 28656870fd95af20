"""The orbit scenario converges to its monolithic reference (hooptruss/reference_orbit.py).

The reference integrates orbit (closed form), environment, thermal, structure, attitude with
gravity gradient, wheels and the PID's continuous law as one ODE (DOP853, rtol 1e-10). The
co-simulation (in-process master; FMU = in-process is tested in tests/test_orbit_scenario.py) steps
every component at the macro step ``h`` (``step_multiples = (1, 1)``: the scenario's slower orbit
and thermal rates would hold their inputs for 1 s and 10 s whatever ``h``) with the controller
sampled at ``h``, Gauss-Seidel. The window starts from the orbit-periodic thermal state 30 s (fast
test) or 100 s (slow test) before the penumbra entry, so it holds the start-up transient and the
eclipse entry (shadow 1 -> 0). Errors: the attitude (hub Euler angles) relative to its motion over
the window, the wheel momentum relative to its peak, the beam temperatures relative to their change;
the observed order ``log2(err(2h) / err(h))`` must lie in [0.8, 1.3] for the attitude and the wheels
(first order: the zero-order hold of the exchanged signals and of the controller) and in [1.7, 2.3]
for the temperatures (second order: the orbit's outputs reach the thermal as linear ramps with their
derivatives, and the thermal depends on nothing held; both reference and component use the diffuse
Earth model).
"""


from __future__ import annotations

import math

import numpy as np
import pytest

from components.errors import ParameterError
from hooptruss.orbit_scenario import scenario_parameters
from hooptruss.reference_orbit import (OrbitReference, convergence_errors, convergence_study, cosim_histories,
                                       u0_before_eclipse)


def _order_ok(k: str, v: float) -> bool:
    return 1.7 <= v <= 2.3 if k == "T_mean" else 0.8 <= v <= 1.3


def _params(lead_s: float) -> dict:
    return scenario_parameters(u0_deg=u0_before_eclipse(lead_s))


@pytest.fixture(scope="module")
def params_30():
    return _params(30.0)


def _orders(ref, params: dict, steps: tuple[float, ...], stop: float) -> tuple[list[dict], list[dict]]:
    errs = [convergence_errors(ref, cosim_histories(params, h, stop)) for h in steps]
    orders = [{k: math.log2(a[k] / b[k]) for k in a} for a, b in zip(errs, errs[1:])]
    return errs, orders


def _check_window(ref) -> None:
    # the window crosses the eclipse entry, and the reference stayed in its smooth range
    assert ref.shadow[0] == 1.0 and ref.shadow.min() == 0.0
    assert ref.extra["max_command_Nm"] < 0.5 * ref.extra["torque_limit_Nm"]
    assert ref.extra["max_wheel_momentum_Nms"] < 0.5 * ref.extra["h_max_Nms"]
    # something happens: the attitude moves (from the static start only the eclipse moves it:
    # ~8e-6 rad in this window), the wheels take momentum, the beams cool in the shadow
    assert np.abs(ref.euler - ref.euler[0]).max() > 2e-6 and np.abs(ref.h).max() > 1e-2
    assert np.any(ref.T_mean[-1] < ref.T_mean[0] - 1.0)


def test_cosimulation_converges_to_the_orbit_reference_at_first_order(params_30):
    """60 s, penumbra entry at 30 s; h = 0.2, 0.1, 0.05 s (measured orders 1.00, 1.00; T_mean 2.01, ~10 s)."""
    ref = OrbitReference(params_30).run(60.0)
    _check_window(ref)
    errs, orders = _orders(ref, params_30, (0.2, 0.1, 0.05), 60.0)
    for o in orders:
        for k, v in o.items():
            assert _order_ok(k, v), (k, orders, errs)
    assert max(errs[1].values()) < 0.05   # at the scenario's 0.1 s: a few per cent of each motion


def test_reference_tolerance_is_far_below_the_cosimulation_error(params_30):
    """rtol 1e-10 against 1e-12: the reference's own error is < 1e-4 of the finest step's error above."""
    a = OrbitReference(params_30, rtol=1e-10).run(20.0)
    b = OrbitReference(params_30, rtol=1e-12).run(20.0)
    motion = np.abs(b.euler - b.euler[0]).max()
    assert np.abs(a.euler - b.euler).max() < 1e-6 * motion
    assert np.abs(a.h - b.h).max() < 1e-6 * np.abs(b.h).max()
    assert np.abs(a.T_mean - b.T_mean).max() < 1e-7


def test_without_gravity_gradient_the_reference_conserves_total_momentum(params_30):
    """Without gravity gradient and SRP: R(q) (J w + delta^T eta' + A h) constant to 1e-9 of the wheels' momentum."""
    p = {k: dict(v) for k, v in params_30.items()}
    p["orbit"]["gravity_gradient"] = False
    p["orbit"]["srp"] = False                   # no external torque at all
    p["attitude"]["w0"] = [5e-5, -5e-5, 5e-5]   # the wheels take the body's momentum
    ref = OrbitReference(p).run(30.0)
    assert ref.extra["max_command_Nm"] < ref.extra["torque_limit_Nm"]
    exchanged = np.abs(ref.h).max()
    assert exchanged > 1e-3
    assert np.abs(ref.H - ref.H[0]).max() < 1e-9 * exchanged


def test_with_srp_alone_the_total_momentum_changes_by_its_impulse(params_30):
    """Gravity gradient off, SRP on (sun-pointing, lit): H(t) - H(0) = R(q0) T_srp t (constant body torque)."""
    from components.kinematics import quat_to_dcm
    from components.orbit import Orbit

    from hooptruss.orbit_scenario import equilibrium_integral, orbit_controller_gains

    p = {k: dict(v) for k, v in params_30.items()}
    p["orbit"]["gravity_gradient"] = False
    assert p["orbit"]["srp"] is True
    # the wheels balance this environment's initial torque (SRP alone): the body stays at q0
    p["controller"]["integral0"] = equilibrium_integral(p["orbit"], p["orbit"]["q"],
                                                        orbit_controller_gains()).tolist()
    ref = OrbitReference(p).run(20.0)                     # lit: the penumbra starts at 30 s
    o = Orbit(**p["orbit"])
    o.initialize(0.0)
    T = np.asarray(o["T_srp"])
    assert np.linalg.norm(T) > 5e-5 and o["shadow"] == 1.0
    expected = (quat_to_dcm(np.asarray(p["attitude"]["q0"])) @ T)[None, :] * (ref.t - ref.t[0])[:, None]
    assert np.abs(ref.H - ref.H[0] - expected).max() < 1e-5 * np.abs(expected).max()


def test_convergence_study_matches_the_test_and_refuses_mismatched_records(params_30):
    """The reproduce section's function gives the numbers of the test above (two steps, 20 s)."""
    st = convergence_study(window_s=20.0, steps=(0.2, 0.1), params=params_30)
    ref = OrbitReference(params_30).run(20.0)
    errs, orders = _orders(ref, params_30, (0.2, 0.1), 20.0)
    assert st["errors"] == errs and st["orders"] == orders
    with pytest.raises(ParameterError, match="different instants"):
        convergence_errors(ref, cosim_histories(params_30, 0.2, 10.0))


def test_a_saturating_command_stops_the_reference_in_one_line(params_30):
    """Outside the smooth range (here a 1e-3 rad/s initial rate: Kd w ~ 0.1 N m > 0.03 N m) it refuses."""
    from components.errors import StepError

    p = {k: dict(v) for k, v in params_30.items()}
    p["attitude"]["w0"] = [1e-3, 1e-3, 1e-3]
    with pytest.raises(StepError, match="torque_limit") as e:
        OrbitReference(p).run(2.0)
    assert "\n" not in str(e.value)


def test_coulomb_friction_is_refused_in_one_line(params_30):
    p = {k: dict(v) for k, v in params_30.items()}
    p["wheels"]["coulomb"] = 1e-4
    with pytest.raises(ParameterError, match=r"wheels\.coulomb") as e:
        OrbitReference(p)
    assert "\n" not in str(e.value)


def test_u0_before_eclipse_places_the_penumbra_entry(params_30):
    ref = OrbitReference(params_30).run(40.0)
    k = int(np.argmax(ref.shadow < 1.0))
    assert ref.t[k - 1] <= 30.0 <= ref.t[k] and ref.shadow[k - 1] == 1.0   # parallax: well under 1 s
    with pytest.raises(ParameterError, match="critical beta"):
        u0_before_eclipse(10.0, beta_deg=70.0)


@pytest.mark.slow
def test_cosimulation_converges_over_300_s_through_the_eclipse_entry():
    """300 s, penumbra entry at 100 s; h = 0.2, 0.1, 0.05, 0.025 s (measured orders 1.00 each, T_mean 2; ~25 s)."""
    params = _params(100.0)
    ref = OrbitReference(params).run(300.0)
    _check_window(ref)
    errs, orders = _orders(ref, params, (0.2, 0.1, 0.05, 0.025), 300.0)
    for o in orders:
        for k, v in o.items():
            assert _order_ok(k, v), (k, orders, errs)
