"""``cosim inspect FMU|SYSTEM`` (cosim.cli.describe): FMI 2 and FMI 3 FMUs, system files, and its errors."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from cosim.cli.main import main as cosim_main

from .fmi3_fixtures import compile_alltypes, have_gcc, pack, variant

ROOT = Path(__file__).resolve().parent.parent
needs_gcc = pytest.mark.skipif(not have_gcc(), reason="gcc is needed to compile the test FMI 3 FMU")


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    if not have_gcc():
        pytest.skip("gcc is needed")
    return compile_alltypes(tmp_path_factory.mktemp("alltypes3"))


@pytest.fixture(scope="module")
def fmu3(lib, tmp_path_factory):
    return pack(lib, tmp_path_factory.mktemp("fmu") / "AllTypes3.fmu")


def _rows(text: str) -> dict[str, list[str]]:
    """Variable-table rows by variable name: the cells after the name."""
    out = {}
    for line in text.splitlines():
        if line.startswith("| `"):
            cells = [c.strip() for c in line.strip("|").split(" | ")]
            out.setdefault(cells[0].strip("`"), cells[1:])  # the ports table comes first
    return out


@needs_gcc
def test_fmi3_fmu_header_capabilities_and_every_variable(fmu3, capsys):
    assert cosim_main(["inspect", str(fmu3)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("#### AllTypes3 (AllTypes3.fmu, FMI 3.0 co-simulation)")
    assert "| instantiation token | {a11e3c0d-7f3a-4b7e-9d2c-0c0ffee00003} |" in out
    assert "| generation tool | hooptruss-cosim tests (tests/data/fmi3/alltypes.c) |" in out
    assert "| default experiment | start 0 s, stop 2 s, step 0.1 s |" in out
    assert "canHandleVariableCommunicationStepSize, canGetAndSetFMUState, canSerializeFMUState" in out
    assert "| cosim run | supported |" in out
    variables = out.split("Variables (38):")[1]
    rows = _rows(variables)
    assert len(rows) == 38  # every variable, once
    assert rows["k"][:7] == ["parameter", "fixed", "Float64", "(none)", "2", "0", "10"]
    assert rows["n"][:4] == ["structuralParameter", "fixed", "UInt64", "-"]
    assert rows["A"][2] == "Float64[2,3]" and rows["A"][4] == "1 2 3 4 5 6"
    assert rows["u"][2:5] == ["Float64[3]", "m", "1 2 3"]
    assert rows["e_in"][2] == "Enumeration (Color)"
    assert rows["s_in"][4] == "'abc'" and rows["bin_in"][2:5] == ["Binary", "-", "0102"]
    assert rows["i32_in"][5:7] == ["-100", "100"]
    assert rows["x"][3] == "m.s" and rows["f32_in"][3] == "(none)"
    assert "no unit declared" in out
    ports = _rows(out.split("Variables (")[0])
    assert ports["u"] == ["input", "Real", "3", "m", "array input"]
    assert ports["A"][:3] == ["parameter", "Real", "6"] and "bin_in" not in ports


@needs_gcc
def test_an_fmu_cosim_cannot_run_is_still_described_with_the_reason(lib, tmp_path, capsys):
    clocked = pack(lib, tmp_path / "AllTypes3.fmu", variant({
        r'<Float64 name="Asum"[^>]*/>': '<Float64 name="Asum" valueReference="37" causality="output"/>'
                                        '<Clock name="tick" valueReference="38" causality="input" '
                                        'intervalVariability="constant" intervalDecimal="0.1"/>'}))
    assert cosim_main(["inspect", str(clocked)]) == 0
    out = capsys.readouterr().out
    assert "| cosim run | not supported: slave 'AllTypes3': AllTypes3.fmu declares Clock variable 'tick'" in out
    assert "| `tick` | input | " in out and "Ports (" not in out


def test_fmi2_fmu_of_our_own(tmp_path, capsys):
    from fmus.adapter import build_fmu

    from components.oscillator import CoupledMass

    fmu = build_fmu(CoupledMass, tmp_path)
    assert cosim_main(["inspect", str(fmu)]) == 0
    out = capsys.readouterr().out
    assert "FMI 2.0 co-simulation" in out and "| GUID | " in out
    assert "| generation tool | PythonFMU 0.7.0 |" in out and "| author / version / license | hooptruss-cosim / " in out
    assert "canGetAndSetFMUstate" in out and "hasEventMode" not in out  # FMI 2 attribute names only
    rows = _rows(out.split("Variables (")[1])
    assert rows["x"][:4] == ["output", "continuous", "Real", "m"]
    assert rows["k"][:5] == ["parameter", "fixed", "Real", "N/m", "1"]


def test_system_members_connections_units_and_steps(tmp_path, capsys):
    toml = tmp_path / "sys.toml"
    toml.write_text((ROOT / "examples" / "oscillator.toml").read_text().replace(
        'model = "CoupledMass"', 'model = "CoupledMass"\nstep_multiple = 2', 1))
    assert cosim_main(["inspect", str(toml)]) == 0
    out = capsys.readouterr().out
    assert "| base macro step | 0.001 s (10000 base steps) |" in out
    assert "| mass1 | model | CoupledMass | 2 | 5000 of 0.002 s |" in out  # the model named once
    assert "| mass2 | model | CoupledMass | 1 | 10000 of 0.001 s |" in out
    assert "| `mass1.x` | m | Real | `mass2.x_other` | m | Real | 1 | - |" in out


@needs_gcc
def test_system_with_an_fmi3_fmu_notes_undeclared_units(fmu3, tmp_path, capsys):
    toml = tmp_path / "s.toml"
    toml.write_text(f'[components.a]\nfmu = "{fmu3}"\n[components.b]\nfmu = "{fmu3}"\nstep_multiple = 4\n'
                    '[[connections]]\nfrom = "a.y"\nto = "b.u"\n'
                    '[[connections]]\nfrom = "a.Asum"\nto = "b.f64_in"\n')
    assert cosim_main(["inspect", str(toml)]) == 0
    out = capsys.readouterr().out
    assert "| a | FMU (FMI 3.0) |" in out and "| 4 | 250 of 0.004 s |" in out
    assert "| `a.y` | m | Real | `b.u` | m | Real | 3 | - |" in out
    assert "| `a.Asum` | (none) | Real | `b.f64_in` | m | Real | 1 | - |" in out
    assert "no unit declared" in out


@pytest.mark.parametrize("args,expected", [
    (["nope.fmu"], "cosim: error: inspect: no such FMU file: nope.fmu"),
    (["nope.toml"], "system file not found: nope.toml"),
    (["NoSuchModel"], "cosim: error: inspect 'NoSuchModel': not an FMU file, a system file (.toml) nor a model"),
])
def test_bad_arguments_are_one_line_errors(tmp_path, args, expected):
    p = subprocess.run([sys.executable, "-m", "cosim", "inspect", *args], capture_output=True, text=True,
                       timeout=120, cwd=tmp_path)
    assert p.returncode == 2 and expected in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1 and "Traceback" not in p.stderr


def test_not_an_fmu_is_a_one_line_error(tmp_path):
    bad = tmp_path / "x.fmu"
    bad.write_text("not a zip")
    p = subprocess.run([sys.executable, "-m", "cosim", "inspect", str(bad)], capture_output=True, text=True,
                       timeout=120, cwd=tmp_path)
    assert p.returncode == 2 and "cannot read modelDescription.xml of" in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1
