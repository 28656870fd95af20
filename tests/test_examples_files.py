"""The example system files say what they run: every time given, so a run prints no note on times."""

from __future__ import annotations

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
