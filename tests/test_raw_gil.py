"""Raw FMI 2 calls keep the GIL only for FMUs with our own binary (which takes it for each whole call).

A foreign C binary may run for long without Python: its calls release the GIL as ctypes does
by default. Both kinds still give the values of the in-process run (checked elsewhere bit for
bit); here the choice itself, from what the extracted FMU carries.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

from cosim.slaves.fmu import carries_own_binary
from cosim.system.system import System

ROOT = Path(__file__).resolve().parent.parent


def _keeps_gil(fn) -> bool:
    if isinstance(fn, ctypes._CFuncPtr):  # ctypes' pointer (no compiler for cosim.slaves.fmicall)
        return bool(fn._flags_ & ctypes._FUNCFLAG_PYTHONAPI)
    return fn.__name__.endswith("_hold")  # cosim.slaves.fmicall's builtins: getset_hold, dostep_release ...


def test_our_binary_keeps_the_gil_foreign_releases_it(tmp_path, c_fmu):
    s = System.from_toml(ROOT / "examples" / "oscillator.toml")
    s.stop_time = 0.01
    ex = s.build("fmu")
    try:
        ex.start()
        ours = ex.slaves["mass1"]
        assert carries_own_binary(ours._unzip)
        assert all(_keeps_gil(f) for f in (ours._raw.doStep, *ours._raw.get.values(), *ours._raw.set.values()))
        ex.run()
    finally:
        ex.terminate()
    p = tmp_path / "lag.toml"
    p.write_text(f'[system]\nstop_time = 0.05\nmacro_step = 0.01\n\n[components.lag]\nfmu = "{c_fmu}"\nisolate = false\n')
    ex = System.from_toml(p).build("fmu")
    try:
        ex.start()
        foreign = ex.slaves["lag"]
        assert not carries_own_binary(foreign._unzip)
        assert not any(_keeps_gil(f) for f in (foreign._raw.doStep, *foreign._raw.get.values()))
        ex.run()
    finally:
        ex.terminate()


def test_carries_own_binary_needs_record_and_bridge(tmp_path):
    res = tmp_path / "resources"
    res.mkdir()
    assert not carries_own_binary(tmp_path) and not carries_own_binary(None)
    (res / "cosim_native.txt").write_text("x")
    assert not carries_own_binary(tmp_path)
    (res / "cosim_bridge.so").write_bytes(b"")
    assert carries_own_binary(tmp_path)
