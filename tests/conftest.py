"""Shared fixtures: a private FMU cache per test session, the C test FMU."""

from __future__ import annotations

import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy
import pytest

ROOT = Path(__file__).resolve().parent.parent
DATA = Path(__file__).resolve().parent / "data"


@pytest.fixture(scope="session", autouse=True)
def _fmu_cache(tmp_path_factory):
    """Build FMUs into a fresh cache for this session (never a stale user cache)."""
    old = os.environ.get("COSIM_FMU_CACHE")
    os.environ["COSIM_FMU_CACHE"] = str(tmp_path_factory.mktemp("fmucache"))
    os.environ.setdefault("RERUN", "on")
    yield
    if old is None:
        os.environ.pop("COSIM_FMU_CACHE", None)
    else:
        os.environ["COSIM_FMU_CACHE"] = old


def compile_c_fmu(src: Path, out: Path, identifier: str, fmu_name: str) -> Path:
    """Compile ``src/<identifier>.c`` against the FMI headers fmpy ships and pack ``out/<fmu_name>``."""
    import fmpy

    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler on this machine")
    include = Path(fmpy.__file__).parent / "c-code"
    so = out / f"{identifier}.so"
    subprocess.run([cc, "-shared", "-fPIC", "-O2", f"-I{include}", str(src / f"{identifier}.c"),
                    "-o", str(so), "-lm"], check=True, capture_output=True)
    fmu = out / fmu_name
    with zipfile.ZipFile(fmu, "w") as z:
        z.write(src / "modelDescription.xml", "modelDescription.xml")
        z.write(so, f"binaries/linux64/{identifier}.so")
        z.write(src / f"{identifier}.c", f"sources/{identifier}.c")
    return fmu


@pytest.fixture(scope="session")
def c_fmu(tmp_path_factory) -> Path:
    """A third-party FMI 2.0 CS FMU compiled here from C (tests/data/cfmu)."""
    return compile_c_fmu(DATA / "cfmu", tmp_path_factory.mktemp("cfmu"), "lag", "Lag.fmu")


@pytest.fixture(scope="session")
def types_fmu(tmp_path_factory) -> Path:
    """A C FMU with every FMI 2.0 type, direct feedthrough, an event and a termination request
    (tests/data/cfmu_types)."""
    return compile_c_fmu(DATA / "cfmu_types", tmp_path_factory.mktemp("cfmu_types"), "types", "Types.fmu")


@pytest.fixture(scope="session")
def oscillator_toml() -> Path:
    return ROOT / "examples" / "oscillator.toml"


def simulate_in_subprocess(fmu: Path, tmp: Path, input_csv: Path | None = None, **kwargs) -> "numpy.ndarray":
    """``fmpy.simulate_fmu`` in a fresh interpreter (another master process), result as a record array.

    fmpy unloads an FMU's shared library when its simulation ends; doing that
    to a Python FMU inside the test process can leave objects whose code is
    unmapped, so other masters' runs happen in their own process, as they would
    in another tool. The child leaves with ``os._exit`` once its result is
    saved: an FMU with pythonfmu 0.7.0's binary (a fallback) can abort at exit, a use-after-free
    in its exit code (docs/cosim.md, "Using our FMUs in other tools"), after the simulation is done.
    """
    import json
    import subprocess
    import sys

    import numpy as np

    out = tmp / f"{fmu.stem}_result.npy"
    code = (
        "import json, sys, numpy as np\n"
        "from fmpy import simulate_fmu\n"
        "from fmpy.util import read_csv\n"
        "kw = json.loads(sys.argv[3])\n"
        "if sys.argv[2]:\n"
        "    kw['input'] = read_csv(sys.argv[2])\n"
        "r = simulate_fmu(sys.argv[1], **kw)\n"
        "np.save(sys.argv[4], r)\n"
        "import os; sys.stdout.flush(); sys.stderr.flush(); os._exit(0)\n"
    )
    p = subprocess.run([sys.executable, "-c", code, str(fmu), str(input_csv or ""), json.dumps(kwargs), str(out)],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    return np.load(out)


#: Paths the tools themselves keep in the repository (caches), not outputs of a test.
_TOOL_PATHS = (".venv/", ".hypothesis/", ".pytest_cache/", ".mypy_cache/", ".ruff_cache/", "build/")


def _repository_outputs() -> set[str] | None:
    """Untracked and ignored files of the repository (``git status``), tools' caches left out."""
    if not (ROOT / ".git").exists():
        return None
    p = subprocess.run(["git", "status", "--porcelain", "--ignored", "--untracked-files=all"], cwd=ROOT,
                       capture_output=True, text=True)
    if p.returncode != 0:
        return None
    paths = {line[3:] for line in p.stdout.splitlines() if line[:2] in ("??", "!!")}
    return {q for q in paths if not q.startswith(_TOOL_PATHS) and "__pycache__/" not in q and ".egg-info/" not in q}


def pytest_sessionstart(session):
    session.config._cosim_outputs_before = _repository_outputs()


def pytest_sessionfinish(session, exitstatus):
    """No test writes into the repository: a file that appeared in it during the session fails the run."""
    before = getattr(session.config, "_cosim_outputs_before", None)
    after = _repository_outputs() if before is not None else None
    new = sorted(after - before) if after is not None else []
    if new:
        tr = session.config.pluginmanager.get_plugin("terminalreporter")
        if tr is not None:
            tr.write("\n")
            tr.write_line(f"tests wrote into the repository (write into tmp_path instead): {', '.join(new)}", red=True)
        session.exitstatus = exitstatus = 1
    session.config._cosim_exitstatus = int(exitstatus)


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    """Leave without interpreter teardown once FMUs with pythonfmu 0.7.0's binary were loaded (a
    use-after-free in its exit code can abort the process; see cosim.slaves.fmu); else a normal exit."""
    from cosim.slaves.fmu import exit_without_teardown

    exit_without_teardown(getattr(config, "_cosim_exitstatus", 0))


@pytest.fixture
def default_sigint():
    """Python's default SIGINT handler for the test, restored after it.

    A background job (a CI runner, ``cmd &``) starts with SIGINT ignored; the tests of
    the signal deferral need the handler a terminal gives.
    """
    import signal

    before = signal.getsignal(signal.SIGINT)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, before)
