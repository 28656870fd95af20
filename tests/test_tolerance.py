"""The system's ``tolerance``: the relative tolerance the master gives every FMU at set-up.

FMI 2 ``fmi2SetupExperiment(toleranceDefined, tolerance, ...)`` and FMI 3
``fmi3EnterInitializationMode(toleranceDefined, tolerance, ...)`` carry a tolerance for the
FMU's own integrator (a co-simulation FMU with a variable-step solver inside: Dymola's with
CVODE). OMSimulator always gives its system's (1e-4 by default, in its ``org.openmodelica``
annotation); without it such an FMU runs at its own default and its results differ from
OMSimulator's. Checked here: the value reaches both calls (FMI 2 and 3, isolated too), none by
default; the system file, ``System.to_toml`` and our SSP
annotation keep it; OMSimulator's ``relativeTolerance`` becomes it; bad values are one line.
(Verification of the plumbing; that it makes OMSimulator's archives agree is the local run
benchmarks/omsimulator_ssp2.py.)
"""

from __future__ import annotations

import math

import pytest

from cosim import System
from cosim.errors import ConfigurationError

from .fmi3_fixtures import compile_alltypes, have_gcc, pack


def _spy(monkeypatch, cls, method):
    seen = []
    orig = getattr(cls, method)

    def spy(self, *a, **kw):
        seen.append(kw.get("tolerance"))
        return orig(self, *a, **kw)
    monkeypatch.setattr(cls, method, spy)
    return seen


def _lag(c_fmu, **kw) -> System:
    s = System(name="lag", stop_time=0.2, macro_step=0.1, isolate=False, **kw)
    s.add("lag", fmu=c_fmu, parameters={"k": 2.0})
    return s


@pytest.mark.parametrize("tol", [None, 1e-4])
def test_fmi2_setup_experiment_gets_the_systems_tolerance(c_fmu, monkeypatch, tol):
    from fmpy.fmi2 import FMU2Slave

    seen = _spy(monkeypatch, FMU2Slave, "setupExperiment")
    with _lag(c_fmu, tolerance=tol).build("fmu") as ex:
        ex.run()
    assert seen == [tol]


@pytest.mark.skipif(not have_gcc(), reason="no C compiler")
def test_fmi3_enter_initialization_mode_gets_the_systems_tolerance(tmp_path, monkeypatch):
    from fmpy.fmi3 import FMU3Slave

    fmu = pack(compile_alltypes(tmp_path), tmp_path / "AllTypes3.fmu")
    seen = _spy(monkeypatch, FMU3Slave, "enterInitializationMode")
    s = System(name="a", stop_time=0.2, macro_step=0.1, isolate=False, tolerance=2.5e-5)
    s.add("a", fmu=fmu)
    with s.build("fmu") as ex:
        ex.run()
    assert seen == [2.5e-5]


def test_an_isolated_fmu_gets_it_in_its_worker(c_fmu, monkeypatch):
    from cosim.slaves.isolation import IsolatedSlave

    sent = []
    orig = IsolatedSlave._request

    def spy(self, req, *a, **kw):
        if req[0] == "setup":
            sent.append(req[3])
        return orig(self, req, *a, **kw)
    monkeypatch.setattr(IsolatedSlave, "_request", spy)
    s = _lag(c_fmu, tolerance=1e-4)
    s.isolate = True
    with s.build("fmu") as ex:
        r = ex.run()
    assert sent == [1e-4] and r.values.shape[0] == 3  # the worker set it up with it and ran


def test_the_system_file_and_to_toml_keep_it(c_fmu, tmp_path):
    (tmp_path / "lag.fmu").write_bytes(c_fmu.read_bytes())
    f = tmp_path / "s.toml"
    f.write_text('[system]\nname = "s"\nstop_time = 0.2\nmacro_step = 0.1\ntolerance = 1e-4\n'
                 '[components.lag]\nfmu = "lag.fmu"\n')
    s = System.from_toml(f)
    assert s.tolerance == 1e-4
    text = s.to_toml(tmp_path / "t.toml")
    assert "tolerance = 0.0001" in text
    assert System.from_toml(tmp_path / "t.toml").tolerance == 1e-4
    assert "tolerance" not in System.from_toml(_plain(tmp_path)).to_toml()


def _plain(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text('[system]\nname = "p"\nstop_time = 0.2\nmacro_step = 0.1\n[components.lag]\nfmu = "lag.fmu"\n')
    return f


@pytest.mark.parametrize("version", ["1.0", "2.0"])
def test_our_ssp_annotation_keeps_it(c_fmu, tmp_path, version):
    from cosim.system.ssp import read_ssp, write_ssp

    write_ssp(_lag(c_fmu, tolerance=3e-6), tmp_path / "a.ssp", version=version)
    assert read_ssp(tmp_path / "a.ssp").tolerance == 3e-6
    write_ssp(_lag(c_fmu), tmp_path / "b.ssp", version=version)
    assert read_ssp(tmp_path / "b.ssp").tolerance is None


def test_omsimulators_relative_tolerance_becomes_the_systems(c_fmu, tmp_path):
    from .test_ssp import _archive, _flat_ssd
    from cosim.system.ssp import read_ssp
    from cosim.system.ssp.schema import SSPError

    def arc(attrs: str, name: str):
        oms = ('<ssd:Annotations><ssc:Annotation type="org.openmodelica">'
               '<oms:Annotations xmlns:oms="https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/'
               f'oms.xsd"><oms:SimulationInformation><oms:FixedStepMaster description="oms-ma" {attrs}/>'
               "</oms:SimulationInformation></oms:Annotations></ssc:Annotation></ssd:Annotations>")
        ssd = _flat_ssd().replace("</ssd:Connections></ssd:System>", "</ssd:Connections>" + oms + "</ssd:System>")
        return _archive(tmp_path / name, ssd, c_fmu)

    s = read_ssp(arc('stepSize="0.010000" relativeTolerance="0.000100"', "oms.ssp"))
    assert (s.macro_step, s.tolerance) == (0.01, 1e-4)
    assert read_ssp(arc('stepSize="0.010000"', "none.ssp")).tolerance is None
    with pytest.raises(SSPError, match=r"FixedStepMaster relativeTolerance 'tight' is not a number") as e:
        read_ssp(arc('stepSize="0.01" relativeTolerance="tight"', "bad.ssp"))
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("bad", [0.0, 1.0, -1e-4, math.nan, math.inf, 1e306, True, "1e-4", [1e-4]])
def test_a_bad_tolerance_is_one_line(c_fmu, bad):
    with pytest.raises(ConfigurationError, match=r"tolerance must be a number between 0 and 1 \(the relative "
                                                 r"tolerance given to the FMUs\), got") as e:
        _lag(c_fmu, tolerance=bad).build("fmu")
    assert str(e.value).count("\n") == 0


def test_cosim_run_tolerance_overrides_and_a_bad_one_is_one_line(c_fmu, tmp_path, monkeypatch, capsys):
    from fmpy.fmi2 import FMU2Slave

    from cosim.cli.main import main

    (tmp_path / "lag.fmu").write_bytes(c_fmu.read_bytes())
    seen = _spy(monkeypatch, FMU2Slave, "setupExperiment")
    f = _plain(tmp_path)
    assert main(["run", str(f), "--tolerance", "1e-5", "--quiet", "--no-isolate", "--csv", str(tmp_path / "a.csv")]) == 0
    assert seen == [1e-5]
    assert main(["run", str(f), "--tolerance", "nan", "--quiet", "--no-isolate"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "tolerance must be a number between 0 and 1" in err[0]
