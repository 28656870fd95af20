"""A run says what went wrong in one line on stderr: no numpy warnings, no traceback.

* numpy floating-point errors inside a component's step or initialisation become the one-line
  :class:`~components.errors.StepError` (or ParameterError) naming the component and the time;
* system files nested thousands deep or with a number of thousands of digits are refused in
  one line;
* ``cosim reproduce --report`` naming a folder is refused before any section runs.
"""

from __future__ import annotations

import re

import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from components.base import Component, input_port, output_port, parameter
from components.errors import ParameterError, StepError

ROOT = Path(__file__).resolve().parent.parent
TIMEOUT = 240


def _cosim(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cosim", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=TIMEOUT, env={**os.environ, "PYTHONPATH": str(ROOT)})


def _lines(text: str) -> list[str]:
    return [ln for ln in text.splitlines() if ln.strip()]


class Exploding(Component):
    """x' = x * gain: overflows after a few steps with a huge gain."""

    model_name = "Exploding"

    def declare_ports(self):
        return [parameter("gain", 1.0), parameter("x0", 1.0), input_port("u"), output_port("x")]

    def on_initialize(self, t0):
        self.state = {"x": np.array([self["x0"]])}
        self["x"] = float(np.log(self.state["x"])[0])

    def on_step(self, t, h):
        self.state["x"] = self.state["x"] * self["gain"]
        self["x"] = float(self.state["x"][0])


def test_overflow_in_a_step_is_a_step_error_naming_component_and_time():
    c = Exploding("boom", gain=1e200)
    c.initialize(0.0)
    c.step(0.0, 0.5)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a RuntimeWarning would fail the test
        with pytest.raises(StepError, match=r"^boom: numerical failure in the step from t=0\.5 s \(h=0\.5 s\): "
                                            r"overflow encountered in multiply"):
            c.step(0.5, 0.5)
    # numpy's own setting is untouched outside the step
    assert np.geterr()["over"] == "warn"


def test_invalid_operation_in_initialisation_is_one_line():
    c = Exploding("boom", x0=-1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ParameterError, match=r"^boom: numerical failure in the initialisation: invalid value"):
            c.initialize(0.0)


@pytest.mark.parametrize("master", ["inprocess", "fmu"])
def test_a_diverging_run_prints_only_the_one_line_error(tmp_path, master):
    """The tumble at h = 0.1 s with Gauss-Seidel and point values blows up near t = 82 s (docs/orbit.md)."""
    csv = tmp_path / "t.csv"
    p = _cosim("run", "examples/orbit/tumble.toml", "--macro-step", "0.1", "--algorithm", "gauss-seidel",
               "--set", "structure.exchange=end", "--set", "attitude.exchange=end",
               "--stop-time", "90", "--master", master, "--quiet", "--csv", str(csv))
    lines = _lines(p.stderr)
    assert p.returncode == 1, p.stderr
    assert len(lines) == 1, lines
    assert "Warning" not in p.stderr and "Traceback" not in p.stderr
    assert re.match(r"cosim: error: slave 'attitude': step at t=8[0-4](\.\d+)? s failed", lines[0]), lines[0]
    assert "numerical failure" in lines[0] and lines[0].count("step at t=") == 1, lines[0]
    assert csv.exists() and len(csv.read_text().splitlines()) > 10


def _toml(tmp_path: Path, value: str) -> Path:
    p = tmp_path / "s.toml"
    p.write_text('[system]\nstop_time = 0.1\nstart_time = 0.0\nmacro_step = 0.01\n'
                 '[components.m]\nmodel = "CoupledMass"\n[components.m.parameters]\n' f"m = {value}\n")
    return p


@pytest.mark.parametrize("value, match", [
    ("[" * 100000 + "]" * 100000, "nested too deep"),
    ("{a = " * 50000 + "1" + "}" * 50000, "nested too deep"),
    ("9" * 100000, "a value cannot be read"),
    ('"' + "x" * 1000000 + '"', "expected a Real"),
])
def test_deep_or_huge_toml_values_are_one_short_line(tmp_path, value, match):
    p = _cosim("run", str(_toml(tmp_path, value)), "--master", "inprocess", "--quiet")
    lines = _lines(p.stderr)
    assert p.returncode == 2, p.stderr[-500:]
    assert len(lines) == 1 and "Traceback" not in p.stderr, lines[:3]
    assert match in lines[0] and len(lines[0]) < 1000, lines[0][:300]


def test_reproduce_report_into_a_folder_is_one_line_before_any_work(tmp_path):
    p = _cosim("reproduce", "--only", "modal", "--report", str(tmp_path))
    lines = _lines(p.stderr)
    assert p.returncode == 2
    assert lines == [f"cosim: error: cosim reproduce: --report {tmp_path}: is a folder; give a file name "
                     f"(e.g. {tmp_path / 'report.md'})"], lines
    assert p.stdout == ""  # no section ran


def test_a_failed_fmu_step_is_reported_by_its_own_slave():
    """fmpy's logger proxy keeps one callback per process (the last FMU instantiated): the
    failing FMU's message must still reach its own slave, not the next FMI call of another."""
    from cosim import System
    from cosim.errors import SlaveStepError

    s = System(start_time=0.0, stop_time=0.05, macro_step=0.01, name="route")
    s.add("thermal", model="Thermal", parameters={"max_substep": 1e-300})
    s.add("mass", model="CoupledMass")  # instantiated after the thermal FMU
    ex = s.build(master="fmu")
    try:
        with pytest.raises(SlaveStepError, match=r"^slave 'thermal': step at t=0 s failed: .*internal sub-steps"):
            ex.run()
    finally:
        ex.terminate()
