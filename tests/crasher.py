"""What tests/test_isolation.py and tests/test_parallel.py share: the crashing test FMU, a worker killer,
and user slaves that are not FMUs (one a worker process can reopen, one it cannot)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from components.errors import PortError

from cosim.observers.base import Observer
from cosim.slaves.base import Slave, VarInfo, group_ports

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


class HeldSlave(Slave):
    """A user's slave that is no FMU: output ``y`` is ``value`` plus the time, stepped; it exists only here."""

    kind = "user"

    def __init__(self, name: str, value: float = 2.0) -> None:
        self.name, self.model_name, self.value = name, "Held", float(value)
        self.variables = {"y": VarInfo("y", "output", "Real", "m")}
        self.ports = group_ports(list(self.variables.values()))
        self.t = 0.0
        self.pid = os.getpid()

    def setup(self, start_time: float, stop_time: float) -> None:
        self.t = start_time

    def set_parameters(self, values: dict) -> None:
        if values:
            raise PortError(f"slave {self.name!r}: no parameters")

    def exit_initialization(self) -> None:
        self.pid = os.getpid()

    def do_step(self, t: float, h: float) -> None:
        self.t = t + h

    def terminate(self) -> None:
        pass

    def reader(self, scalars: Sequence[str]) -> Callable[[], np.ndarray]:
        return lambda: np.full(len(scalars), self.value + self.t)

    def writer(self, scalars: Sequence[str]) -> Callable[[np.ndarray], None]:
        raise PortError(f"slave {self.name!r}: no inputs")

    def get_state(self) -> float:
        return self.t

    def set_state(self, state: float) -> None:
        self.t = state


class ReopenableHeldSlave(HeldSlave):
    """:class:`HeldSlave` that a worker process can open again (``reopen_spec``)."""

    def reopen_spec(self) -> tuple[str, tuple]:
        return f"{type(self).__module__}.{type(self).__qualname__}", (self.name, self.value)


class HeldResolver:
    """Members of model ``Held`` / ``ReopenableHeld`` as those slaves (a user's resolver)."""

    def resolve(self, spec: Any, master: str, fmu_dir: Path | None) -> Any:
        from cosim.core.execution import Member

        cls = {"Held": HeldSlave, "ReopenableHeld": ReopenableHeldSlave}.get(spec.model)
        return None if cls is None else Member(cls(spec.name), spec.step_multiple, {})
