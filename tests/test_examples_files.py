"""The example system files say what they run: every time given, so a run prints no note on times."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from cosim.system.system import System

ROOT = Path(__file__).resolve().parent.parent
SYSTEMS = sorted(p for p in (ROOT / "examples").rglob("*.toml") if "[components." in p.read_text())


def test_the_examples_hold_system_files():
    names = {p.name for p in SYSTEMS}
    assert {"paper.toml", "oscillator.toml", "eclipse.toml", "slew.toml"} <= names, names


@pytest.mark.parametrize("path", SYSTEMS, ids=lambda p: str(p.relative_to(ROOT)))
def test_example_system_states_its_times(path):
    s = System.from_toml(path)
    s._default_times()  # what build() does first: fill the times not given, noting where from
    assert s.times_note == "", s.times_note
    assert s.start_time == 0.0 and s.stop_time > 0 and s.macro_step > 0


@pytest.mark.parametrize("master", ["inprocess", "fmu"])
@pytest.mark.parametrize("path", SYSTEMS, ids=lambda p: str(p.relative_to(ROOT)))
def test_example_run_prints_nothing_on_stderr(tmp_path, path, master):
    """``cosim run`` of every example, five macro steps with a recording and a table: not a
    warning, note or deprecation on stderr (run from an empty folder, as a user would)."""
    s = System.from_toml(path)
    stop = s.start_time + 5 * s.macro_step
    p = subprocess.run([sys.executable, "-m", "cosim", "run", str(path), "--master", master,
                        "--stop-time", repr(stop), "--csv", "r.csv", "--rrd", "r.rrd"],
                       cwd=tmp_path, capture_output=True, text=True, timeout=600,
                       env={**os.environ, "PYTHONPATH": str(ROOT), "PYTHONWARNINGS": "default"})
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stderr == "", p.stderr[-2000:]
    rows = (tmp_path / "r.csv").read_text().splitlines()
    assert len(rows) >= 3 and float(rows[-1].split(",")[0]) == pytest.approx(stop), rows[-1][:80]
    assert (tmp_path / "r.rrd").stat().st_size > 0
