"""FMI 3.0 model-exchange FMUs as members (cosim.slaves.me.FMU3MESlave).

The FMUs are compiled here from C: tests/data/cfmu_me3/me3.c puts the models of
tests/data/cfmu_me/me.c behind the FMI 3.0 model-exchange interface (fmpy's FMI 3 headers).
The checks are those of the FMI 2.0 members (tests/test_model_exchange.py): the bouncing
ball's state events against the closed form, a time event, an event iteration with a step
event, and fmpy's own FMI 3.0 model-exchange run with CVode (an independent integrator and
event loop); the FMI 2.0 and FMI 3.0 builds of one model give the same result bit for bit
(the same equations through either interface: verification of the FMI 3 calls).
"""

from __future__ import annotations

import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

from cosim import System
from cosim.slaves.me import FMU3MESlave, open_member
from cosim.slaves.me_solver import cvode_available
from tests.test_model_exchange import _bounce_times, _compile

DATA = Path(__file__).resolve().parent / "data" / "cfmu_me3"
METHODS = (["CVODE"] if cvode_available() else []) + ["BDF"]


def compile_me3(out: Path, model: int, ident: str) -> Path:
    """An FMI 3.0 model-exchange FMU of model ``model`` of me.c (``ident``: its modelIdentifier)."""
    import fmpy
    from fmpy import platform_tuple

    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler on this machine")
    so = out / f"{ident}.so"
    subprocess.run([cc, "-shared", "-fPIC", "-O2", f"-DMODEL={model}", f"-I{Path(fmpy.__file__).parent / 'c-code'}",
                    str(DATA / "me3.c"), str(DATA / "stubs3.c"), "-o", str(so), "-lm"],
                   check=True, capture_output=True, timeout=120)
    fmu = out / f"{ident}.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.write(DATA / f"{ident}.xml", "modelDescription.xml")
        z.write(so, f"binaries/{platform_tuple}/{ident}.so")
    return fmu


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("cfmu_me3")
    return {ident: compile_me3(out, model, ident) for model, ident in ((1, "ball3"), (3, "events3"))}


def _run(path: Path, params: dict | None = None, stop: float = 1.0, h: float = 0.1, solver: dict | None = None):
    s = System(stop_time=stop, macro_step=h, isolate=False)
    s.add("m", fmu=path, parameters=params or {}, solver=solver)
    with s.build("fmu") as ex:
        return ex.run()


def test_an_fmi3_model_exchange_only_fmu_is_an_fmi3_me_member(fmus):
    s = open_member("m", fmus["ball3"])
    assert isinstance(s, FMU3MESlave) and s.nx == 2 and s.nz == 1
    assert s.can_get_set_state and s.ports["h"].causality == "output"


@pytest.mark.parametrize("method", METHODS)
def test_fmi3_bounce_times_equal_the_closed_form(fmus, method):
    r = _run(fmus["ball3"], stop=3.0, h=0.01, solver={"method": method, "rtol": 1e-9})
    at = np.flatnonzero(np.diff(r.column("m.bounces"))) + 1
    got = r.column("m.t_bounce")[at]
    assert len(got) == 6  # the sixth at 2.88 s, the seventh after 3 s
    np.testing.assert_allclose(got, _bounce_times(9.81, 0.8, 1.0, 6), rtol=0, atol=1e-6)


def test_fmi3_time_event_switches_the_rate_at_its_time(fmus):
    """x' = 1 before t = 1/3 (between two macro steps), -2 after: x exact to rounding."""
    r = _run(fmus["events3"], {"r1": 1.0, "r2": -2.0, "t_switch": 1 / 3})
    t = r.time
    np.testing.assert_allclose(r.column("m.x"), np.where(t < 1 / 3, t, 1 / 3 - 2 * (t - 1 / 3)), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(r.column("m.k"), (t > 1 / 3).astype(float))


def test_fmi3_event_iteration_runs_its_updates_and_a_step_event_is_seen_once(fmus):
    r = _run(fmus["events3"], {"iterations": 7, "step_time": 0.55})
    np.testing.assert_array_equal(r.column("m.k"), np.where(r.time > 1 / 3, 7.0, 0.0))
    np.testing.assert_array_equal(r.column("m.stepped"), (r.time >= 0.6).astype(float))


def test_fmi2_and_fmi3_builds_of_one_model_agree_bit_for_bit(fmus, tmp_path):
    ball2 = _compile(tmp_path, 1, "ball")
    solver = {"method": "Radau", "rtol": 1e-8}
    r2, r3 = _run(ball2, stop=3.0, h=0.05, solver=solver), _run(fmus["ball3"], stop=3.0, h=0.05, solver=solver)
    assert r2.columns == r3.columns and len(r2.time) == 61
    np.testing.assert_array_equal(r2.values, r3.values)


def test_fmi3_state_round_trip_repeats_the_run_bit_for_bit(fmus):
    s = System(stop_time=2.0, macro_step=0.05, isolate=False)
    s.add("m", fmu=fmus["ball3"], solver={"method": "BDF"})
    with s.build("fmu") as ex:
        ex.start()
        ex.run(until_step=10)
        snap = ex.save_state()
        first = ex.run().values
        ex.restore_state(snap)
        again = ex.run().values
    np.testing.assert_array_equal(first[-1], again[-1])


def test_fmi3_equals_fmpys_model_exchange_run_with_cvode(fmus, tmp_path):
    from tests.conftest import simulate_in_subprocess

    ref = simulate_in_subprocess(fmus["ball3"], tmp_path, fmi_type="ModelExchange", solver="CVode",
                                 relative_tolerance=1e-8, output_interval=0.01, stop_time=3.0)
    ours = _run(fmus["ball3"], stop=3.0, h=0.01, solver={"method": METHODS[0], "rtol": 1e-8})
    keep = np.isin(ref["time"], ours.time) & np.concatenate([np.diff(ref["time"]) > 0, [True]])
    np.testing.assert_allclose(ref["time"][keep], ours.time)
    for col in ("h", "v"):
        scale = np.max(np.abs(ref[col]))
        np.testing.assert_allclose(ours.column(f"m.{col}"), ref[col][keep], rtol=0, atol=1e-4 * scale)
    at = np.flatnonzero(np.diff(ours.column("m.bounces"))) + 1
    ref_at = np.flatnonzero(np.diff(ref["bounces"])) + 1
    np.testing.assert_allclose(ours.column("m.t_bounce")[at], np.unique(ref["t_bounce"][ref_at]), atol=1e-6)
