"""FMU-master study runs happen in a run process the worker keeps: crash isolation, reuse."""

from __future__ import annotations

import os
import signal

import pytest

from components.oscillator import CoupledMass
from cosim.study import run_point_isolated, run_process, stop_run_process
from cosim.system.system import System


class Crasher(CoupledMass):
    """A mass whose first step kills its process (an FMU's segfault, here by signal)."""

    def on_step(self, t, h):
        os.kill(os.getpid(), signal.SIGSEGV)


def _system(component) -> System:
    s = System(stop_time=0.01, macro_step=1e-3)
    s.add("m", component=component)
    return s


@pytest.mark.skipif(os.name != "posix", reason="signals")
def test_a_crashing_run_is_a_failed_row_and_the_next_run_gets_a_new_process():
    row = run_point_isolated(_system(Crasher(x0=0.1)), {}, master="fmu", metrics=[])
    assert row["status"] == "failed"
    assert "the run's process died (signal SIGSEGV)" in row["error"]
    first = None
    for _ in range(2):   # a healthy run afterwards, twice in the same (new) run process
        row = run_point_isolated(_system(CoupledMass(x0=0.1)), {}, master="fmu", metrics=[])
        assert row["status"] == "ok", row["error"]
        pid = run_process().pid
        assert first in (None, pid)
        first = pid
    assert os.getpid() != first   # not this process
    assert stop_run_process() == 0   # the run process ends at the end of its input
    assert run_process() is None
