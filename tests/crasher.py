"""What tests/test_isolation.py and tests/test_parallel.py share: the crashing test FMU, a worker killer."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

from cosim.observers.base import Observer

ROOT = Path(__file__).resolve().parent.parent

#: a component that integrates its input and crashes on purpose at ``t_crash``
CRASHER = '''
"""Integrates its input and crashes on purpose at t_crash (tests of cosim.slaves.isolation only)."""
import ctypes
import os
import time

from components.base import Component, Range, input_port, output_port, parameter

MODES = {0: "none", 1: "abort", 2: "exit7", 3: "segfault", 4: "hang"}


class Crasher(Component):
    """y' = u; at t >= t_crash the step does what ``mode`` says."""

    model_name = "Crasher"
    model_description = "integrator that crashes on purpose (tests)"

    def declare_ports(self):
        return [parameter("mode", 0, "", "0 none, 1 abort, 2 exit(7), 3 segfault, 4 hang", type="Integer"),
                parameter("t_crash", 0.5, "s", "time of the crash", check=Range()),
                input_port("u", "m", "input"),
                output_port("y", "m", "integral of u plus the time")]

    def on_initialize(self, t0):
        self.state = {"y": 0.0}
        self["y"] = 0.0

    def on_step(self, t, h):
        if self["mode"] and t >= self["t_crash"] - 1e-12:
            mode = MODES[self["mode"]]
            if mode == "abort":
                os.abort()
            if mode == "exit7":
                os._exit(7)
            if mode == "segfault":
                ctypes.string_at(0)
            if mode == "hang":
                time.sleep(600)
        self.state["y"] += h * (self["u"] + 1.0)
        self["y"] = self.state["y"]
'''


def build_crasher_fmu(site: Path, out: Path) -> Path:
    """Write the component's package under ``site`` and build ``out/Crasher.fmu`` from it.

    Built in a fresh interpreter: the test process must not import the FMU's modules.
    """
    pkg = site / "crashpkg"
    pkg.mkdir(parents=True, exist_ok=True)
    (pkg / "__init__.py").write_text('"""Test-only crashing components."""\n')
    (pkg / "crasher.py").write_text(textwrap.dedent(CRASHER))
    code = f"import sys; sys.path.insert(0, {str(site)!r}); from fmus.adapter import build_fmu; " \
           f"print(build_fmu('crashpkg.crasher:Crasher', {str(out)!r}))"
    subprocess.run([sys.executable, "-c", code], check=True, timeout=300, capture_output=True,
                   env={**os.environ, "PYTHONPATH": str(ROOT)})
    return out / "Crasher.fmu"


def crash_system_file(tmp: Path, fmu: Path, mode: int, isolate: str = "[system]", algorithm: str = "jacobi") -> Path:
    """A system file: the crasher FMU ``fmu`` (``mode``, crashing at 0.5 s) coupled to a mass.

    ``isolate``: ``"[system]"`` (isolate = true for every FMU), ``"component"`` (for the
    crasher only) or anything else (no isolate line).
    """
    text = f"""
[system]
name = "crash"
stop_time = 1.0
macro_step = 0.01
algorithm = "{algorithm}"
{'isolate = true' if isolate == '[system]' else ''}

[components.c]
fmu = "{fmu}"
parameters = {{ mode = {mode}, t_crash = 0.5 }}
{'isolate = true' if isolate == 'component' else ''}

[components.mass]
model = "CoupledMass"

[[connections]]
from = "c.y"
to = "mass.x_other"

[[connections]]
from = "mass.x"
to = "c.u"
"""
    p = tmp / "crash.toml"
    p.write_text(text)
    return p


class KillWorkerAt(Observer):
    """Kills slave ``slave``'s worker process (SIGKILL) when base step ``n`` is recorded.

    Observers are not given the execution: set :attr:`execution` once it is built.
    """

    def __init__(self, slave: str, n: int) -> None:
        self.slave, self.n = slave, n
        self.execution = None

    def record(self, n, t, row, text=()) -> None:
        if n == self.n:
            os.kill(self.execution.slaves[self.slave].worker_pid, signal.SIGKILL)
