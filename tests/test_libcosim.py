"""Our FMUs under libcosim (libcosimpy) equal our own Jacobi run, every row, t = 0 included.

libcosim's fixed-step algorithm is a Jacobi scheme (every slave steps, then
values move); it reads outputs in Initialization Mode and computes each step
size as t(n+1) - t(n) from integer nanoseconds. The oscillator and the
paper's four FMUs run under it with the parameters and connections of our
system (benchmarks/libcosim_run.py maps them), and every recorded column must
equal our FMU master's Jacobi run to 1e-12 (relative to the column's scale);
Boolean outputs are left out (libcosim's time-series observer keeps none).
libcosimpy 0.0.6 has no per-slave step multiple, so the paper's thermal steps
every macro step in both runs here.

Each pair of runs happens in a child process (bounded in time): libcosim
loads the FMUs itself, and pythonfmu's binary can abort at interpreter
teardown, after the results are saved.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("libcosimpy")

ROOT = Path(__file__).resolve().parent.parent

CHILD = '''
import os, sys
import numpy as np
sys.path.insert(0, {bench!r})
from cosim.system.system import System
from libcosim_run import LibcosimRun

s = System.from_toml({toml!r})
s.algorithm = "jacobi"
s.stop_time = {stop!r}
s.record_every = 1
for spec in s.components.values():
    spec.step_multiple = 1
with s.build("fmu") as ex:
    ours = ex.run()
lib = LibcosimRun(s.build("fmu"))
lib.run()
t, values = lib.table()
keep = [ours.columns.index(c) for c in lib.columns]  # (libcosim keeps no Boolean series)
np.savez({out!r}, columns=np.array(lib.columns), ours_t=ours.time, ours=ours.values[:, keep], lib_t=t, lib=values)
sys.stdout.flush()
os._exit(0)
'''


def _both(toml: Path, stop: float, tmp_path: Path) -> dict:
    out = tmp_path / "runs.npz"
    code = textwrap.dedent(CHILD).format(bench=str(ROOT / "benchmarks"), toml=str(toml), stop=stop, out=str(out))
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0 and out.exists(), proc.stderr[-2000:]
    return dict(np.load(out))


def _assert_equal_rows(r: dict) -> None:
    ours, lib = r["ours"], r["lib"]
    assert ours.shape == lib.shape and ours.shape[0] >= 2
    np.testing.assert_allclose(r["lib_t"], r["ours_t"], rtol=0, atol=1e-12)
    scale = np.maximum(np.max(np.abs(ours), axis=0), 1e-300)
    err = np.abs(lib - ours) / scale
    worst = np.unravel_index(np.argmax(err), err.shape)
    assert err.max() <= 1e-12, (f"{r['columns'][worst[1]]} at t={r['ours_t'][worst[0]]}: "
                                f"ours {ours[worst]!r}, libcosim {lib[worst]!r}")
    # t = 0 is the first row of both and equal (outputs computed in Initialization Mode)
    np.testing.assert_allclose(lib[0], ours[0], rtol=1e-12, atol=1e-300)


def test_oscillator_under_libcosim_equals_our_jacobi(tmp_path):
    r = _both(ROOT / "examples" / "oscillator.toml", 2.0, tmp_path)
    assert np.any(r["ours"][0] != 0)  # the initial displacement is in the t = 0 row
    _assert_equal_rows(r)


def test_paper_fmus_under_libcosim_equal_our_jacobi(tmp_path):
    r = _both(ROOT / "examples" / "paper" / "paper.toml", 0.1, tmp_path)
    assert r["ours"].shape[1] > 400
    _assert_equal_rows(r)
