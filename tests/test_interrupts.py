"""Ctrl-C lands between macro steps, and an interrupted recorder never writes a row twice.

The cause of a once-seen failure of ``test_ctrl_c_on_cli_keeps_results`` (a
recording with 4000 timestamps for 2000 CSV rows): a SIGINT that arrived
while the Rerun recorder was sending or flushing a batch left the batch in its
buffer, and ``finish`` sent it again. Two fixes, each tested here without
depending on timing: the recorder takes a batch out of its buffer before
sending it, and the run defers a first Ctrl-C to the next step boundary.
"""

from __future__ import annotations

import os
import signal

import numpy as np
import pytest

from cosim.errors import Interrupted
from cosim.observers.rerun import RerunRecorder
from cosim.observers.rrd import read_scalars
from cosim.system.system import System


def _oscillator(stop_time: float = 1.0) -> System:
    s = System(stop_time=stop_time, macro_step=1e-3, algorithm="gauss-seidel")
    s.add("mass1", model="CoupledMass", parameters={"x0": 0.1})
    s.add("mass2", model="CoupledMass")
    s.connect("mass1.x", "mass2.x_other").connect("mass2.x", "mass1.x_other")
    return s


@pytest.mark.parametrize("where", ["send_columns", "flush"])
def test_recorder_interrupted_inside_a_batch_writes_each_row_once(tmp_path, monkeypatch, where):
    """KeyboardInterrupt raised inside the recorder's sending (the old race, made deterministic)."""
    monkeypatch.setenv("RERUN", "on")
    rrd = tmp_path / "x.rrd"
    rec = RerunRecorder(path=rrd, batch=100)
    calls = {"n": 0}

    def start_and_sabotage(ex):
        RerunRecorder.start(rec, ex)
        real = getattr(rec.rec, where)

        def sabotaged(*a, **k):
            calls["n"] += 1
            real(*a, **k)
            if calls["n"] == 3:  # the third call has done its work, then Ctrl-C hits
                raise KeyboardInterrupt
        setattr(rec.rec, where, sabotaged)

    rec.start = start_and_sabotage
    with _oscillator().build(master="inprocess", observers=[rec]) as ex:
        result = ex.run(raise_errors=False)
    assert isinstance(result.error, Interrupted)
    series = read_scalars(rrd)
    want = np.round(result.time * 1e9).astype(np.int64)
    for col in ("mass1.x", "mass1.v", "mass2.x", "mass2.F_coupling"):
        t, y = series[col.replace(".", "/")]
        assert len(t) == len(np.unique(t)), f"{col}: a row was written twice"
        np.testing.assert_array_equal(t, want)  # and none is missing
        np.testing.assert_array_equal(y[:, 0], result.column(col))


def test_first_sigint_stops_the_run_at_a_step_boundary(tmp_path, default_sigint):
    """A SIGINT raised inside a slave's step: the step completes, the run stops after it, rows are whole."""
    from components.oscillator import CoupledMass

    class Signalling(CoupledMass):
        def on_step(self, t, h):
            if abs(t - 0.25) < 1e-9:
                os.kill(os.getpid(), signal.SIGINT)  # delivered while this step runs
            super().on_step(t, h)

    s = System(stop_time=1.0, macro_step=1e-3)
    s.add("mass1", component=Signalling(x0=0.1))
    s.add("mass2", model="CoupledMass")
    s.connect("mass1.x", "mass2.x_other").connect("mass2.x", "mass1.x_other")
    with s.build(master="inprocess") as ex:
        result = ex.run(raise_errors=False)
    assert isinstance(result.error, Interrupted)
    # the step from 0.25 s ran to its end and the recorded table stops at its end
    assert result.steps == 251
    assert result.time[-1] == pytest.approx(0.251)
    assert result.values.shape == (252, len(result.columns))
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # handler restored
