"""Other tools' FMUs that crash are contained by default: a one-line error, the results kept.

The C first-order lag of the tests (tests/data/cfmu) is compiled three more times with its
``fail_time`` turned into a segfault, an ``abort()`` or an ``exit(7)`` in ``fmi2DoStep``. An
FMU not built by this project runs in a worker process unless told otherwise
(:func:`cosim.system.system.foreign_fmu`), so ``cosim run`` ends with a message naming the
slave and the time, and the CSV and the Rerun recording hold every step before it.
``--no-isolate`` runs it in process, where its crash ends the master (the opt-out's price).
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from cosim import System
from cosim.slaves.isolation import IsolatedSlave
from cosim.system.system import foreign_fmu

ROOT = Path(__file__).resolve().parent.parent
CFMU = Path(__file__).resolve().parent / "data" / "cfmu"
TIMEOUT = 240
#: what the crashing lag does at fail_time, and how an unprotected master ends
MODES = {"segfault": ("*(volatile int *)0 = 1;", -signal.SIGSEGV),
         "abort": ("abort();", -signal.SIGABRT),
         "exit7": ("exit(7);", 7)}
_FAIL = '''    if (t >= l->r[VR_FAIL]) {
'''


def _compile(src: str, out: Path) -> Path:
    import fmpy

    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler on this machine")
    out.mkdir(parents=True, exist_ok=True)
    (out / "lag.c").write_text(src)
    subprocess.run([cc, "-shared", "-fPIC", "-O2", f"-I{Path(fmpy.__file__).parent / 'c-code'}",
                    str(out / "lag.c"), "-o", str(out / "lag.so"), "-lm"], check=True, capture_output=True)
    fmu = out / "Lag.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.write(CFMU / "modelDescription.xml", "modelDescription.xml")
        z.write(out / "lag.so", "binaries/linux64/lag.so")
    return fmu


@pytest.fixture(scope="module")
def crashing_fmus(tmp_path_factory) -> dict[str, Path]:
    """mode -> a lag FMU whose doStep from t >= fail_time crashes that way."""
    base = (CFMU / "lag.c").read_text()
    assert _FAIL in base
    root = tmp_path_factory.mktemp("crashing")
    return {mode: _compile(base.replace(_FAIL, _FAIL + f"        {code}\n"), root / mode)
            for mode, (code, _) in MODES.items()}


def _system_file(tmp: Path, fmu: Path) -> Path:
    p = tmp / "crash.toml"
    p.write_text(f'[system]\nname = "crash"\nstart_time = 0.0\nstop_time = 1.0\nmacro_step = 0.001\n\n'
                 f'[components.lag]\nfmu = "{fmu}"\n[components.lag.parameters]\nk = 2.0\nu = 1.0\n'
                 'fail_time = 0.5\n')
    return p


def _run(tmp: Path, fmu: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cosim", "run", str(_system_file(tmp, fmu)), "--quiet",
                           "--csv", str(tmp / "out.csv"), "--rrd", str(tmp / "out.rrd"), *extra],
                          cwd=tmp, capture_output=True, text=True, timeout=TIMEOUT,
                          env={**os.environ, "PYTHONPATH": str(ROOT), "RERUN": "on"})


@pytest.mark.parametrize("mode", list(MODES))
def test_a_crashing_foreign_fmu_is_one_line_and_the_results_are_kept(crashing_fmus, tmp_path, mode):
    p = _run(tmp_path, crashing_fmus[mode])
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert p.returncode > 0, (p.returncode, p.stderr)  # an exit status of cosim's, not a signal's
    assert len(lines) == 1 and "Traceback" not in p.stderr, lines
    assert lines[0].startswith("cosim: error:") and "'lag'" in lines[0], lines[0]
    assert re.search(r"t=0\.5\b|t=0\.499|t=0\.5 s", lines[0]), lines[0]
    rows = np.loadtxt(tmp_path / "out.csv", delimiter=",", skiprows=1, ndmin=2)
    assert rows[-1, 0] == pytest.approx(0.5, abs=2e-3) and len(rows) >= 499  # every step before the crash
    assert np.all(np.isfinite(rows))
    from cosim.observers.rrd import read_scalars

    t, y = read_scalars(tmp_path / "out.rrd")["lag/y"]
    assert len(t) >= 1 and t[-1] <= int(0.5e9) + 1 and np.all(np.isfinite(y))


@pytest.mark.parametrize("mode", list(MODES))
def test_no_isolate_runs_it_in_process_where_its_crash_ends_the_master(crashing_fmus, tmp_path, mode):
    p = _run(tmp_path, crashing_fmus[mode], "--no-isolate")
    assert p.returncode == MODES[mode][1], (p.returncode, p.stderr[-300:])


def test_only_foreign_fmus_are_isolated_by_default(crashing_fmus):
    s = System(start_time=0.0, stop_time=0.01, macro_step=0.001)
    s.add("lag", fmu=crashing_fmus["exit7"])
    s.add("mass", model="CoupledMass")
    ex = s.build(master="fmu")
    try:
        assert isinstance(ex.members["lag"].slave, IsolatedSlave)
        assert not isinstance(ex.members["mass"].slave, IsolatedSlave)
        assert not foreign_fmu(ex.members["mass"].slave)
    finally:
        ex.terminate()
    s.isolate = False  # the opt-out
    ex = s.build(master="fmu")
    try:
        assert not isinstance(ex.members["lag"].slave, IsolatedSlave)
        assert foreign_fmu(ex.members["lag"].slave)
    finally:
        ex.terminate()
