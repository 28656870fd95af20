"""Model-exchange FMUs as members (cosim.slaves.me, cosim.slaves.me_solver).

The FMUs are compiled here from C (tests/data/cfmu_me/me.c, one source and three models):
a bouncing ball (a state event), a linear two-state system with direct feedthrough (stiff
when asked), and a model with a time event, an event iteration, a step event, a
termination request, a sliding mode that chatters and NaN derivatives. Checked against
closed forms (bounce times, the matrix exponential, piecewise-linear motion), against
fmpy's own model-exchange run with CVode (an independent integrator and event loop), in a
loop with a co-simulation FMU against the monolithic solution (convergence order), and for
one-line errors naming the member and the time.
"""

from __future__ import annotations

import math
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

from cosim import System
from cosim.errors import ConfigurationError, SlaveStepError
from cosim.slaves.me import FMU2MESlave
from cosim.slaves.me_solver import SCIPY_METHODS, cvode_available, crossed
from cosim.slaves.me import open_member

DATA = Path(__file__).resolve().parent / "data" / "cfmu_me"
METHODS = (["CVODE"] if cvode_available() else []) + ["BDF", "Radau"]


def _compile(out: Path, model: int, ident: str) -> Path:
    import shutil

    import fmpy

    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler on this machine")
    so = out / f"{ident}.so"
    subprocess.run([cc, "-shared", "-fPIC", "-O2", f"-DMODEL={model}", f"-I{Path(fmpy.__file__).parent / 'c-code'}",
                    str(DATA / "me.c"), "-o", str(so), "-lm"], check=True, capture_output=True)
    fmu = out / f"{ident}.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.write(DATA / f"{ident}.xml", "modelDescription.xml")
        z.write(so, f"binaries/linux64/{ident}.so")
        z.write(DATA / "me.c", "sources/me.c")
    return fmu


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("cfmu_me")
    return {ident: _compile(out, model, ident) for model, ident in ((1, "ball"), (2, "linear"), (3, "events"))}


def _run(path: Path, params: dict | None = None, stop: float = 1.0, h: float = 0.1, solver: dict | None = None,
         **kw) -> object:
    s = System(stop_time=stop, macro_step=h, isolate=False, **kw)
    s.add("m", fmu=path, parameters=params or {}, solver=solver)
    with s.build("fmu") as ex:
        return ex.run()


def _bounce_times(g: float, e: float, h0: float, n: int) -> np.ndarray:
    """Closed form: the first impact after sqrt(2 h0 / g), then flights of 2 e^k v1 / g."""
    t1 = math.sqrt(2 * h0 / g)
    v1 = g * t1
    return t1 + np.concatenate([[0.0], np.cumsum([2 * e ** k * v1 / g for k in range(1, n)])])


def test_it_is_picked_for_a_model_exchange_only_fmu(fmus):
    s = open_member("m", fmus["ball"])
    assert isinstance(s, FMU2MESlave) and s.nx == 2 and s.nz == 1
    assert s.can_get_set_state and s.ports["h"].causality == "output"


@pytest.mark.parametrize("method", METHODS)
def test_bounce_times_equal_the_closed_form(fmus, method):
    r = _run(fmus["ball"], stop=3.0, h=0.01, solver={"method": method, "rtol": 1e-9})
    n = r.column("m.bounces")
    at = np.flatnonzero(np.diff(n)) + 1
    got = r.column("m.t_bounce")[at]
    want = _bounce_times(9.81, 0.8, 1.0, len(got))
    assert len(got) == 6  # the sixth at 2.88 s, the seventh after 3 s
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-6)


@pytest.mark.parametrize("method", METHODS)
def test_a_stiff_linear_system_equals_the_matrix_exponential(fmus, method):
    a = np.array([[-1000.0, 1.0], [0.0, -1.0]])  # eigenvalues -1000 and -1
    x0 = np.array([1.0, 2.0])
    params = {"a11": a[0, 0], "a12": a[0, 1], "a21": a[1, 0], "a22": a[1, 1], "x1_0": x0[0], "x2_0": x0[1]}
    s = System(stop_time=1.0, macro_step=0.05, isolate=False, record=["m.y"])
    s.add("m", fmu=fmus["linear"], parameters=params, solver={"method": method, "rtol": 1e-8, "atol": 1e-10})
    with s.build("fmu") as ex:
        r = ex.run()
    exact = np.array([(expm(a * t) @ x0)[0] for t in r.time])
    np.testing.assert_allclose(r.column("m.y"), exact, rtol=0, atol=1e-7)


@pytest.mark.parametrize("method", METHODS + ["RK45"])
def test_a_time_event_switches_the_rate_at_its_time(fmus, method):
    """x' = 1 before t = 1/3 (between two macro steps), -2 after: x exact to rounding."""
    r = _run(fmus["events"], {"r1": 1.0, "r2": -2.0, "t_switch": 1 / 3}, solver={"method": method})
    t = r.time
    exact = np.where(t < 1 / 3, t, 1 / 3 - 2 * (t - 1 / 3))
    np.testing.assert_allclose(r.column("m.x"), exact, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(r.column("m.k"), (t > 1 / 3).astype(float))


def test_an_event_iteration_runs_its_updates_and_a_step_event_is_seen_once(fmus):
    r = _run(fmus["events"], {"iterations": 7, "step_time": 0.55})
    np.testing.assert_array_equal(r.column("m.k"), np.where(r.time > 1 / 3, 7.0, 0.0))
    np.testing.assert_array_equal(r.column("m.stepped"), (r.time >= 0.6).astype(float))


def test_a_termination_request_ends_the_run_at_the_event(fmus):
    r = _run(fmus["events"], {"terminate_at_switch": 1.0})
    assert 1 / 3 <= r.time[-1] < 0.5 and r.time[-1] < 1.0


@pytest.mark.parametrize("params, solver, message", [
    ({"iterations": 1000}, None,
     r"slave 'm': step at t=0\.3 s failed: the event iteration at t=0\.333333333 s did not settle after 100 "
     r"discrete-state updates"),
    ({"chatter": 1.0, "x0": 1.0}, None, r"slave 'm': step at t=(0\.9|1) s failed: chattering: \d+ events within .* s of each other up to t=1(\.0*\d*)? s"),
    ({"chatter": 1.0, "x0": 0.25}, {"method": "RK45"}, r"slave 'm': step at t=0\.2 s failed: chattering"),
    ({"nan_time": 0.45}, None, r"slave 'm': step at t=0\.4 s failed: derivative 1 of 1 is nan at t=0\.(45|5)\d* s \(not finite\)"),
    ({"nan_time": 0.45}, {"method": "Radau"}, r"slave 'm': step at t=0\.4 s failed: derivative 1 of 1 is nan"),
])
def test_hostile_models_fail_in_one_line_naming_the_member_and_the_time(fmus, params, solver, message):
    with pytest.raises(SlaveStepError, match=message) as e:
        _run(fmus["events"], params, stop=1.5, solver=solver)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("solver, message", [
    ({"method": "Euler"}, r"m: solver method 'Euler' is unknown; methods are .*BDF, Radau"),
    ({"rtol": -1e-6}, r"m: rtol = -1e-06: expected a positive finite number"),
    ({"rtol": float("nan"), "atol": "x"}, r"rtol = nan: .*; atol = 'x': expected a positive number"),
    ({"max_step": 0}, r"max_step = 0: expected a positive number"),
    ({"max_event_iterations": 1.5}, r"max_event_iterations = 1\.5: expected an integer >= 1"),
    ({"tolerance": 1e-6}, r"unknown solver option 'tolerance'; options are method, rtol, atol, max_step"),
])
def test_bad_solver_settings_are_one_line_configuration_errors(fmus, solver, message):
    with pytest.raises(ConfigurationError, match=message) as e:
        _run(fmus["ball"], solver=solver)
    assert "\n" not in str(e.value)


def test_crossed_sees_sign_changes_and_arrivals_at_zero_only():
    z0 = np.array([1.0, -1.0, 0.0, 1.0, 2.0])
    z1 = np.array([-1.0, 1.0, 1.0, 0.0, 3.0])
    np.testing.assert_array_equal(crossed(z0, z1), [True, True, False, True, False])


def test_the_system_file_keys_interface_and_solver(fmus, tmp_path):
    toml = tmp_path / "ball.toml"
    toml.write_text(f'[system]\nstop_time = 1.0\nmacro_step = 0.1\n[components.b]\nfmu = "{fmus["ball"]}"\n'
                    'interface = "model-exchange"\n[components.b.solver]\nmethod = "Radau"\nrtol = 1e-9\n')
    with System.from_toml(toml).build("fmu") as ex:
        r = ex.run()
    at = np.flatnonzero(np.diff(r.column("b.bounces"))) + 1
    np.testing.assert_allclose(r.column("b.t_bounce")[at], _bounce_times(9.81, 0.8, 1.0, 1), atol=1e-9)
    toml.write_text(f'[components.b]\nfmu = "{fmus["ball"]}"\ninterface = "co-simulation"\n')
    with pytest.raises(ConfigurationError, match=r"b: interface = 'co-simulation' but ball\.fmu has model-exchange only"):
        System.from_toml(toml).build("fmu")
    toml.write_text(f'[components.b]\nfmu = "{fmus["ball"]}"\nsolver = "BDF"\n')
    with pytest.raises(ConfigurationError, match=r"\[components\.b\]: 'solver' must be a table"):
        System.from_toml(toml)


def test_cosim_run_of_a_model_exchange_fmu_uses_its_default_experiment(fmus, tmp_path):
    out = tmp_path / "ball.csv"
    p = subprocess.run([sys.executable, "-m", "cosim", "run", str(fmus["ball"]), "--csv", str(out), "--quiet"],
                       capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    data = np.genfromtxt(out, delimiter=",", names=True)
    assert data["time"][-1] == pytest.approx(3.0) and len(data) == 301
    p = subprocess.run([sys.executable, "-m", "cosim", "inspect", str(fmus["ball"])], capture_output=True, text=True,
                       timeout=120, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert "| model exchange | 2 continuous states, 1 event indicators" in p.stdout
    assert "canGetAndSetFMUstate" in p.stdout and "| cosim run | supported" in p.stdout


def test_equals_fmpys_model_exchange_run_with_cvode(fmus, tmp_path):
    from tests.conftest import simulate_in_subprocess

    ref = simulate_in_subprocess(fmus["ball"], tmp_path, fmi_type="ModelExchange", solver="CVode",
                                 relative_tolerance=1e-8, output_interval=0.01, stop_time=3.0)
    ours = _run(fmus["ball"], stop=3.0, h=0.01, solver={"method": METHODS[0], "rtol": 1e-8})
    # fmpy records each event twice (before and after): the grid rows only
    keep = np.isin(ref["time"], ours.time) & np.concatenate([np.diff(ref["time"]) > 0, [True]])
    np.testing.assert_allclose(ref["time"][keep], ours.time)
    for col in ("h", "v"):
        scale = np.max(np.abs(ref[col]))
        np.testing.assert_allclose(ours.column(f"m.{col}"), ref[col][keep], rtol=0, atol=1e-4 * scale)
    at = np.flatnonzero(np.diff(ours.column("m.bounces"))) + 1
    ref_at = np.flatnonzero(np.diff(ref["bounces"])) + 1
    np.testing.assert_allclose(ours.column("m.t_bounce")[at], np.unique(ref["t_bounce"][ref_at]), atol=1e-6)


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_a_feedthrough_member_in_a_loop_with_a_cosimulation_fmu_converges_at_order_one(fmus, c_fmu, algorithm):
    """me: x' = -x + b u, y = x + d u (direct feedthrough); lag (CS): z' = k (y - z), u = z.
    Monolithic: x' = -x + b z, z' = k (x + (d - 1) z); held inputs make the error O(h)."""
    b, d, k = 0.5, 0.5, 2.0
    a = np.array([[-1.0, b], [k, k * (d - 1.0)]])
    x0 = np.array([1.0, 0.0])
    errors = []
    for h in (0.02, 0.01, 0.005):
        s = System(stop_time=1.0, macro_step=h, algorithm=algorithm, isolate=False, order=["me", "lag"])
        s.add("me", fmu=fmus["linear"], parameters={"a11": -1.0, "a22": -1.0, "b": b, "d": d, "x1_0": 1.0},
              solver={"method": METHODS[0], "rtol": 1e-10, "atol": 1e-12})
        s.add("lag", fmu=c_fmu, parameters={"k": k})
        s.connect("me.y", "lag.u")
        s.connect("lag.y", "me.u")
        with s.build("fmu") as ex:
            r = ex.run()
        exact = np.array([expm(a * t) @ x0 for t in r.time])
        errors.append(float(np.max(np.abs(r.column("lag.y") - exact[:, 1]))))
    orders = [math.log2(errors[i] / errors[i + 1]) for i in range(2)]
    assert all(0.85 < o < 1.15 for o in orders), (errors, orders)


@pytest.mark.parametrize("method", METHODS)
def test_state_round_trip_repeats_the_run_bit_for_bit(fmus, method):
    """The solver continued over macro steps is restarted after a saved state, restored or not."""
    s = System(stop_time=2.0, macro_step=0.05, isolate=False)
    s.add("m", fmu=fmus["ball"], solver={"method": method})
    with s.build("fmu") as ex:
        ex.start()
        ex.run(until_step=10)
        snap = ex.save_state()
        first = ex.run().values
        ex.restore_state(snap)
        again = ex.run().values
    np.testing.assert_array_equal(first[-1], again[-1])


def test_the_scipy_methods_are_all_offered():
    assert set(SCIPY_METHODS) == {"BDF", "Radau", "LSODA", "RK45", "RK23", "DOP853"}
