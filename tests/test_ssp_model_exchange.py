"""Model-exchange FMUs in SSP archives: ``implementation="ModelExchange"`` read and written.

A component of ``implementation="ModelExchange"`` runs as a model-exchange member (the
master integrates it, cosim.slaves.me); ``"CoSimulation"`` as co-simulation; ``"any"`` as
co-simulation when the FMU has it. ``cosim export-ssp`` writes a model-exchange member as
``"ModelExchange"`` with its solver options in our annotation (``cosim:Solver``). Checked:
the archive runs bit for bit as the system it was written from (SSP 1.0 and 2.0, a
model-exchange FMU in a loop with a co-simulation one); the refusals are one line each.
The FMUs are the C model-exchange test FMUs of tests/test_model_exchange.py, built here.
"""

from __future__ import annotations

import re
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

from cosim import System
from cosim.system.ssp import read_ssp, write_ssp
from cosim.system.ssp.schema import SSPError

from .test_model_exchange import METHODS, _compile


@pytest.fixture(scope="module")
def linear(tmp_path_factory) -> Path:
    return _compile(tmp_path_factory.mktemp("cfmu_me_ssp"), 2, "linear")


def _loop(linear: Path, c_fmu: Path, solver: dict | None) -> System:
    """me (x' = -x + b u, y = x + d u) in a loop with the C lag (z' = k (y - z))."""
    s = System(name="loop", stop_time=1.0, macro_step=0.05, algorithm="gauss-seidel", isolate=False,
               order=["me", "lag"])
    s.add("me", fmu=linear, interface="model-exchange", solver=solver,
          parameters={"a11": -1.0, "a22": -1.0, "b": 0.5, "d": 0.5, "x1_0": 1.0})
    s.add("lag", fmu=c_fmu, parameters={"k": 2.0})
    s.connect("me.y", "lag.u")
    s.connect("lag.y", "me.u")
    return s


def _table(s: System) -> np.ndarray:
    with s.build("fmu") as ex:
        r = ex.run()
    return np.column_stack([r.time, *(r.column(c) for c in ("me.y", "lag.y"))])


@pytest.mark.parametrize("version", ["1.0", "2.0"])
def test_an_exported_model_exchange_member_runs_as_the_system_it_was_written_from(linear, c_fmu, tmp_path,
                                                                                   version):
    solver = {"method": METHODS[0], "rtol": 1e-9, "atol": 1e-11, "max_events": 50}
    s = _loop(linear, c_fmu, solver)
    path = tmp_path / f"loop{version}.ssp"
    write_ssp(s, path, version=version)
    with zipfile.ZipFile(path) as z:
        ssd = z.read("SystemStructure.ssd").decode()
    assert re.search(r'name="me"[^>]*implementation="ModelExchange"|implementation="ModelExchange"[^>]*name="me"',
                     ssd)
    assert re.search(r'name="lag"[^>]*implementation="CoSimulation"|implementation="CoSimulation"[^>]*name="lag"',
                     ssd)
    back = read_ssp(path)
    assert back.components["me"].interface == "model-exchange"
    assert back.components["me"].solver == solver  # numbers read back as numbers
    assert back.components["lag"].interface == "co-simulation"
    assert np.array_equal(_table(back), _table(s))


def _edit(src: Path, dst: Path, fn) -> Path:
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "SystemStructure.ssd":
                data = fn(data.decode()).encode()
            zout.writestr(item, data)
    return dst


def test_implementation_any_runs_a_model_exchange_only_fmu_as_model_exchange(linear, c_fmu, tmp_path):
    s = _loop(linear, c_fmu, None)
    write_ssp(s, tmp_path / "a.ssp")
    edited = _edit(tmp_path / "a.ssp", tmp_path / "any.ssp",
                   lambda t: t.replace('implementation="ModelExchange"', 'implementation="any"'))
    back = read_ssp(edited)
    assert back.components["me"].interface is None
    assert np.array_equal(_table(back), _table(s))  # the only interface the FMU has


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.replace('implementation="CoSimulation"', 'implementation="ModelExchange"'),
     r"component lag: implementation 'ModelExchange' but Lag\.fmu has no ModelExchange interface "
     r"\(it has: co-simulation\)"),
    (lambda t: t.replace('implementation="ModelExchange"', 'implementation="CoSimulation"'),
     r"component me: implementation 'CoSimulation' but Linear\.fmu has no CoSimulation interface "
     r"\(it has: model-exchange\)"),
    (lambda t: t.replace('implementation="ModelExchange"', 'implementation="Hybrid"'),
     r"Component', attribute 'implementation'.*'Hybrid' is not an element of the set"),  # the SSP 1.0 schema's words
    (lambda t: re.sub(r'rtol="[^"]*"', 'rtol="tight"', t),
     r"component me: solver option rtol = 'tight' is not a number"),
    (lambda t: re.sub(r'max_events="[^"]*"', 'max_events="1.5"', t),
     r"component me: solver option max_events = '1.5' is not an integer"),
])
def test_hostile_implementations_and_solver_options_are_one_line_errors(linear, c_fmu, tmp_path, edit, message):
    s = _loop(linear, c_fmu, {"method": METHODS[0], "rtol": 1e-8, "max_events": 50})
    write_ssp(s, tmp_path / "a.ssp")
    bad = _edit(tmp_path / "a.ssp", tmp_path / "bad.ssp", edit)
    with pytest.raises(SSPError, match=message) as e:
        read_ssp(bad)
    assert "\n" not in str(e.value)


def test_solver_options_on_a_cosimulation_component_are_refused(linear, c_fmu, tmp_path):
    s = _loop(linear, c_fmu, {"method": METHODS[0], "rtol": 1e-8})
    write_ssp(s, tmp_path / "a.ssp")

    def move(t: str) -> str:  # the me component's Solver element copied into the lag's annotation
        solver = re.search(r"<cosim:Solver[^>]*/>", t).group(0)
        lag = t.index('name="lag"')
        at = t.index('stepMultiple="1"/>', lag)
        return t[:at] + 'stepMultiple="1">' + solver + "</cosim:Component>" + t[at + len('stepMultiple="1"/>'):]
    bad = _edit(tmp_path / "a.ssp", tmp_path / "bad.ssp", move)
    with pytest.raises(SSPError, match=r"component lag: solver options for a component that is not "
                                       r"implementation='ModelExchange'"):
        read_ssp(bad)


def test_cosim_export_ssp_then_run_gives_the_system_files_run(linear, c_fmu, tmp_path):
    from cosim.cli.main import main

    for f in (linear, c_fmu):
        shutil.copy(f, tmp_path / f.name)
    (tmp_path / "loop.toml").write_text(f'''
[system]
name = "loop"
stop_time = 1.0
macro_step = 0.05
algorithm = "gauss-seidel"
order = ["me", "lag"]
isolate = false
[components.me]
fmu = "{linear.name}"
interface = "model-exchange"
solver = {{ method = "{METHODS[0]}", rtol = 1e-9 }}
[components.me.parameters]
b = 0.5
d = 0.5
x1_0 = 1.0
[components.lag]
fmu = "{c_fmu.name}"
[[connections]]
from = "me.y"
to = "lag.u"
[[connections]]
from = "lag.y"
to = "me.u"
''')
    assert main(["run", str(tmp_path / "loop.toml"), "--csv", str(tmp_path / "a.csv"), "--quiet"]) == 0
    assert main(["export-ssp", str(tmp_path / "loop.toml"), "-o", str(tmp_path / "loop.ssp")]) == 0
    assert main(["run", str(tmp_path / "loop.ssp"), "--csv", str(tmp_path / "b.csv"), "--quiet"]) == 0
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()
