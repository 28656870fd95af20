"""FMI 1.0 co-simulation FMUs in the master (cosim.slaves.fmi1).

The FMU is compiled here from C (tests/data/cfmu1: a first-order lag with Integer,
Boolean and String variables, a vector output, a deliberate failure and a refused step).
Checked: the analytic solution; fmpy's own FMI 1.0 run of the same FMU, bit for bit; a
mixed system (FMI 1.0 into FMI 2.0) under Jacobi and Gauss-Seidel against the exact
solution of the chain; the types (a ``char`` Boolean); ``cosim run model.fmu`` and
``cosim inspect``; and one-line errors for what FMI 1.0 cannot do or an FMU gets wrong.
"""

from __future__ import annotations

import math
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from cosim import System
from cosim.errors import ConfigurationError, FMUError
from cosim.slaves.fmi1 import FMU1Slave
from cosim.slaves.fmi3 import open_fmu
from tests.conftest import compile_c_fmu

DATA = Path(__file__).resolve().parent / "data" / "cfmu1"
GUID = "{8c2f6a1e-4b3d-4e7a-9f10-2d6c5b4a3e21}"


@pytest.fixture(scope="module")
def fmu1(tmp_path_factory) -> Path:
    return compile_c_fmu(DATA, tmp_path_factory.mktemp("cfmu1"), "lag1", "Lag1.fmu")


def _variant(src: Path, out: Path, old: str, new: str) -> Path:
    """A copy of the FMU with its model description edited."""
    with zipfile.ZipFile(src) as z, zipfile.ZipFile(out, "w") as w:
        for item in z.infolist():
            data = z.read(item)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                assert old in text
                data = text.replace(old, new).encode()
            w.writestr(item, data)
    return out


def _run(path: Path, params: dict, stop: float = 2.0, h: float = 0.25, **kw) -> object:
    s = System(stop_time=stop, macro_step=h, isolate=False, **kw)
    s.add("lag", fmu=path, parameters=params)
    with s.build("fmu") as ex:
        return ex.run()


def test_it_is_picked_by_version_and_reads_its_capabilities(fmu1):
    s = open_fmu("lag", fmu1)
    assert isinstance(s, FMU1Slave)
    assert s.md.coSimulation.canHandleVariableCommunicationStepSize is True
    assert s.can_get_set_state is False
    assert s.ports["v"].size == 2 and s.ports["k"].causality == "parameter"
    assert {s.variables[n].type for n in ("steps", "above", "label")} == {"Integer", "Boolean", "String"}


def test_free_decay_equals_the_exact_solution(fmu1):
    r = _run(fmu1, {"k": 2.0, "y0": 1.0, "gain": 3})
    t = r.time
    np.testing.assert_allclose(r.column("lag.y"), np.exp(-2.0 * t), rtol=1e-13, atol=0)
    np.testing.assert_array_equal(r.column("lag.v[2]"), 3 * r.column("lag.y"))
    # the Boolean (a char in FMI 1.0) and the Integer are read with their own widths
    np.testing.assert_array_equal(r.column("lag.above"), (np.exp(-2.0 * t) > 0.5).astype(float))
    np.testing.assert_array_equal(r.column("lag.steps"), np.arange(len(t)))


def test_equals_fmpys_own_fmi1_run_bit_for_bit(fmu1):
    import fmpy

    ref = fmpy.simulate_fmu(str(fmu1), start_time=0.0, stop_time=2.0, step_size=0.25, output_interval=0.25,
                            start_values={"k": 1.5, "y0": 0.75, "u": 0.2}, output=["y", "steps"])
    ours = _run(fmu1, {"k": 1.5, "y0": 0.75, "u": 0.2})
    np.testing.assert_array_equal(ours.time, ref["time"])
    np.testing.assert_array_equal(ours.column("lag.y"), ref["y"])
    np.testing.assert_array_equal(ours.column("lag.steps"), ref["steps"])


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_a_mixed_fmi1_fmi2_chain_converges_to_the_exact_solution(fmu1, c_fmu, algorithm):
    """lag1 (FMI 1.0, y1' = -k1 y1) drives lag (FMI 2.0, y2' = k2 (y1 - y2)): exact solution
    y2 = k2 y0 (e^{-k1 t} - e^{-k2 t}) / (k2 - k1); the held input makes the error O(h)
    (Jacobi and Gauss-Seidel alike for this one-way chain, Gauss-Seidel one step ahead)."""
    k1, k2, y0, stop = 1.0, 3.0, 1.0, 2.0
    errors = []
    for h in (0.02, 0.01, 0.005):
        s = System(stop_time=stop, macro_step=h, algorithm=algorithm, isolate=False, order=["a", "b"])
        s.add("a", fmu=fmu1, parameters={"k": k1, "y0": y0})
        s.add("b", fmu=c_fmu, parameters={"k": k2})
        s.connect("a.y", "b.u")
        with s.build("fmu") as ex:
            r = ex.run()
        t = r.time
        exact = k2 * y0 * (np.exp(-k1 * t) - np.exp(-k2 * t)) / (k2 - k1)
        errors.append(float(np.max(np.abs(r.column("b.y") - exact))))
    orders = [math.log2(errors[i] / errors[i + 1]) for i in range(2)]
    assert all(0.9 < o < 1.1 for o in orders), (errors, orders)


def test_parameters_of_every_type_are_set(fmu1):
    r = _run(fmu1, {"k": 0.0, "y0": 0.9, "gain": -1, "label": "set here"}, stop=0.5)
    np.testing.assert_array_equal(r.column("lag.y"), 0.9)
    np.testing.assert_array_equal(r.column("lag.v[2]"), -0.9)


def test_a_failed_step_names_the_slave_the_time_and_the_fmus_message(fmu1):
    with pytest.raises(Exception, match=r"slave 'lag': step at t=0\.5 s failed: lag1: deliberate failure"):
        _run(fmu1, {"fail_time": 0.5})


def test_a_discarded_step_is_an_error_with_the_last_successful_time(fmu1):
    with pytest.raises(Exception, match=r"step at t=0\.75 s failed: fmiDoStep returned fmiDiscard.*"
                                        r"last successful time t=0\.75 s"):
        _run(fmu1, {"stop_at": 0.8})


def test_rollback_is_refused_in_one_line(fmu1):
    with pytest.raises(Exception) as e:
        _run(fmu1, {}, algorithm="implicit")
    msg = str(e.value)
    assert "\n" not in msg and "lag" in msg and ("state" in msg or "FMUstate" in msg), msg


def test_unknown_parameter_and_wrong_guid(fmu1, tmp_path):
    with pytest.raises(ConfigurationError, match=r"lag: no parameter 'kk'; parameters are: k, y0, fail_time"):
        _run(fmu1, {"kk": 1.0})
    bad = _variant(fmu1, tmp_path / "Guid.fmu", GUID, "{00000000-0000-0000-0000-000000000000}")
    with pytest.raises(ConfigurationError, match=r"slave .lag.: fmiInstantiateSlave failed: the FMU returned no instance"):
        _run(bad, {})


def test_model_exchange_only_and_unsafe_identifiers_are_refused(fmu1, tmp_path):
    text = (DATA / "modelDescription.xml").read_text()
    impl = text[text.index("  <Implementation>"):text.index("</fmiModelDescription>")]
    me = _variant(fmu1, tmp_path / "ME.fmu", impl, "")
    with pytest.raises(FMUError, match=r"no co-simulation interface \(model exchange only\)"):
        open_fmu("lag", me)
    evil = _variant(fmu1, tmp_path / "Evil.fmu", 'modelIdentifier="lag1"', 'modelIdentifier="../lag1"')
    with pytest.raises(FMUError, match=r"modelIdentifier '\.\./lag1' is not a C identifier"):
        open_fmu("lag", evil)


def test_cosim_run_and_inspect_a_single_fmi1_fmu(fmu1, tmp_path):
    csv = tmp_path / "out.csv"
    run = subprocess.run([sys.executable, "-m", "cosim", "run", str(fmu1), "--macro-step", "0.5",
                          "--set", "Lag1.y0=1", "--csv", str(csv)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert re.search(r"start time 0 s, stop time 2 s from the DefaultExperiment of Lag1\.fmu", run.stderr)
    data = np.genfromtxt(csv, delimiter=",", names=True)
    np.testing.assert_allclose(data["Lag1y"], np.exp(-data["time"]), rtol=1e-13)
    ins = subprocess.run([sys.executable, "-m", "cosim", "inspect", str(fmu1)], capture_output=True, text=True,
                         timeout=120)
    assert ins.returncode == 0, ins.stderr
    assert "FMI 1.0 co-simulation" in ins.stdout
    assert re.search(r"\| capabilities \| canHandleVariableCommunicationStepSize", ins.stdout)
