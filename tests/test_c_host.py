"""Our FMUs in a plain C host: no Python in the process, no LD_PRELOAD (fmus/native).

``tests/c_host/host.c`` (compiled here) loads an FMU's binary with dlopen, instantiates,
initialises, steps, reads the Float64 outputs, terminates, frees and dlcloses, for FMI 2.0
and 3.0. Its rows must equal, bit for bit, fmpy's run of the same FMU with the same calls in
this process (where the binary uses the interpreter already running): the same code reached
through two hosts and two start-up paths (verification). Also: load/unload cycles never
abort, SIGINT ends the host (its default disposition is kept), an FMU built in a venv whose
base Python has no numpy finds the venv's numpy, and a missing libpython is an FMI error
with a logger message.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from fmus import native_build

HOST_SRC = Path(__file__).parent / "c_host" / "host.c"
#: a plain environment: no Python variables, no LD_PRELOAD
PLAIN_ENV = {"PATH": "/usr/bin:/bin", "HOME": os.environ.get("HOME", "/root")}
STEPS = 4

pytestmark = pytest.mark.skipif(native_build.compiler() is None or sys.platform != "linux",
                                reason="needs a C compiler on Linux (the FMUs then carry pythonfmu's binary)")


@pytest.fixture(scope="module")
def host(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("c_host") / "host"
    subprocess.run([*native_build.compiler(), "-O1", "-o", str(out), str(HOST_SRC), "-ldl"], check=True)
    return out


def _models() -> list[str]:
    from cosim.registry import registry

    return list(registry.model_names(fmu=True))


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """Every model's FMU, FMI 2 and 3, unzipped: (fmi, model) -> folder."""
    from fmus.adapter import build_fmu

    from cosim.registry import registry

    root = tmp_path_factory.mktemp("c_host_fmus")
    out = {}
    for fmi in (2, 3):
        for m in _models():
            entry = registry.model(m)
            fmu = build_fmu(entry.load(), root / f"fmi{fmi}", model_name=entry.name, fmi=fmi)
            folder = root / f"fmi{fmi}_{m}"
            zipfile.ZipFile(fmu).extractall(folder)
            out[fmi, m] = folder
    return out


def _plan(folder: Path):
    """Float64 output VRs, the step and the start time of an unzipped FMU (fmpy's reading)."""
    from fmpy import read_model_description

    md = read_model_description(str(folder))
    outs = [v.valueReference for v in md.modelVariables
            if v.causality == "output" and v.type in ("Real", "Float64")]
    de = md.defaultExperiment
    step = float(de.stepSize) if de is not None and de.stepSize else 0.01
    start = float(de.startTime) if de is not None and de.startTime else 0.0
    return md, outs, step, start


def _run_host(host: Path, fmi: int, folder: Path, model: str, outs, t0: float, dt: float, steps: int = STEPS,
              cycles: int = 1, env=None, **kw) -> subprocess.CompletedProcess:
    args = [str(host), str(fmi), str(folder), model, "token", repr(t0), repr(dt), str(steps), str(cycles),
            ",".join(map(str, outs)) or "-"]
    return subprocess.run(args, capture_output=True, text=True, env=env or PLAIN_ENV, timeout=300, **kw)


def _rows(text: str) -> list[np.ndarray]:
    """The host's rows of each cycle."""
    cycles: list[list[list[float]]] = []
    for line in text.splitlines():
        if line.startswith("cycle,"):
            cycles.append([])
        else:
            cycles[-1].append([float(x) for x in line.split(",")])
    return [np.array(c) for c in cycles]


def _fmpy_rows(fmi: int, folder: Path, md, outs, t0: float, dt: float, steps: int = STEPS) -> np.ndarray:
    """The same calls through fmpy in this process."""
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    cls = FMU2Slave if fmi == 2 else FMU3Slave
    ident = md.coSimulation.modelIdentifier
    fmu = cls(guid=md.guid, unzipDirectory=str(folder), modelIdentifier=ident, instanceName="fmpy")
    fmu.instantiate()
    if fmi == 2:
        fmu.setupExperiment(startTime=t0)
        fmu.enterInitializationMode()
    else:
        fmu.enterInitializationMode(startTime=t0)
    fmu.exitInitializationMode()
    get = fmu.getReal if fmi == 2 else fmu.getFloat64
    rows = []
    for n in range(steps + 1):
        if n > 0:
            fmu.doStep(t0 + (n - 1) * dt, dt)
        rows.append([t0 + n * dt, *(get(outs) if outs else [])])
    fmu.terminate()
    fmu.freeInstance()
    return np.array(rows)


def test_the_fmus_binary_has_no_python_symbols(built):
    for (fmi, model), folder in built.items():
        so = next((folder / "binaries").glob(f"*/{model}.so"))
        undefined = subprocess.run(["nm", "-u", str(so)], capture_output=True, text=True, check=True).stdout
        assert not [s for s in undefined.split() if s.startswith(("Py", "_Py"))], (fmi, model)


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("model", _models())
def test_a_plain_c_host_runs_each_fmu_as_fmpy_does_bit_for_bit(host, built, fmi, model):
    folder = built[fmi, model]
    md, outs, dt, t0 = _plan(folder)
    proc = _run_host(host, fmi, folder, model, outs, t0, dt)
    assert proc.returncode == 0, proc.stderr
    (rows,) = _rows(proc.stdout)
    expected = _fmpy_rows(fmi, folder, md, outs, t0, dt)
    assert rows.shape == expected.shape == (STEPS + 1, len(outs) + 1)
    assert rows.tobytes() == expected.tobytes()  # bit for bit (NaN patterns included)


def _cycles_ok(host, built, runs: int) -> list[int]:
    folder = built[2, "CoupledMass"]
    md, outs, dt, t0 = _plan(folder)
    rcs = []
    for _ in range(runs):
        proc = _run_host(host, 2, folder, "CoupledMass", outs, t0, dt, steps=3, cycles=3)
        rcs.append(proc.returncode)
        if proc.returncode == 0:
            first, *others = _rows(proc.stdout)
            assert all(o.tobytes() == first.tobytes() for o in others)  # a new instance starts afresh
    return rcs


def test_three_load_unload_cycles_in_one_host(host, built):
    assert _cycles_ok(host, built, 2) == [0, 0]


@pytest.mark.slow
def test_a_hundred_hosts_of_three_load_unload_cycles_never_abort(host, built):
    """100 host processes per FMI version, each loading, running and unloading the FMU three
    times: every one ends with rc 0 (pythonfmu's binary aborted at exit in 5 of 5 such hosts)."""
    for fmi in (2, 3):
        folder = built[fmi, "CoupledMass"]
        md, outs, dt, t0 = _plan(folder)
        rcs = [_run_host(host, fmi, folder, "CoupledMass", outs, t0, dt, steps=3, cycles=3).returncode
               for _ in range(100)]
        assert rcs == [0] * 100, (fmi, sorted(set(rcs)))


@pytest.mark.parametrize("fmi", [2, 3])
def test_sigint_ends_the_host(host, built, fmi):
    """Python installs no SIGINT handler in the host: its default disposition ends it."""
    folder = built[fmi, "CoupledMass"]
    md, outs, dt, t0 = _plan(folder)
    args = [str(host), str(fmi), str(folder), "CoupledMass", "token", "0", "0.001", "100000000", "1",
            ",".join(map(str, outs))]
    # the child starts with SIGINT at its default (a background job would inherit "ignored")
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=PLAIN_ENV,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        for _ in range(3):  # rows are printed once stepping runs in Python
            assert proc.stdout.readline()
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert rc == -signal.SIGINT


@pytest.mark.parametrize("fmi", [2, 3])
def test_a_missing_libpython_is_an_fmi_error_with_a_message(host, built, fmi):
    folder = built[fmi, "CoupledMass"]
    md, outs, dt, t0 = _plan(folder)
    env = {**PLAIN_ENV, "COSIM_FMU_LIBPYTHON": "/nonexistent/libpython3.11.so"}
    proc = _run_host(host, fmi, folder, "CoupledMass", outs, t0, dt, env=env)
    assert proc.returncode == 3  # instantiation failed, no crash
    assert "COSIM_FMU_LIBPYTHON=/nonexistent/libpython3.11.so cannot be loaded" in proc.stderr
    assert "status 3" in proc.stderr  # through the FMU's logger, with status error


def test_a_value_the_component_refuses_is_an_error_status_with_its_message(host, built):
    """The component's ParameterError (a negative mass) gives fmi2Error and its message in the logger."""
    folder = built[2, "CoupledMass"]
    md, outs, dt, t0 = _plan(folder)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    args = [str(host), "2", str(folder), "CoupledMass", "t", "0", "0.01", "3", "1", ",".join(map(str, outs)),
            f"{vr['m']}=-1"]
    proc = subprocess.run(args, capture_output=True, text=True, env=PLAIN_ENV, timeout=120)
    assert proc.returncode == 4, proc.stderr  # an error status, not a crash
    assert "fmi2SetReal: status 3" in proc.stderr
    assert any("status 3" in line and "m" in line for line in proc.stderr.splitlines()[:-1])


debian = Path("/usr/bin/python3.11")


@pytest.mark.skipif(not debian.exists() or not Path("/usr/include/python3.11/Python.h").exists(),
                    reason="needs Debian's Python 3.11 with its headers")
def test_an_fmu_built_in_a_venv_finds_the_venvs_numpy(host, tmp_path):
    """Built by a venv of a base Python without numpy: the host's interpreter has the venv's sys.path."""
    if subprocess.run([str(debian), "-c", "import numpy"], capture_output=True).returncode == 0:
        pytest.skip("Debian's base Python has numpy")
    import sysconfig

    venv = tmp_path / "venv"
    subprocess.run([str(debian), "-m", "venv", "--without-pip", str(venv)], check=True)
    site = next((venv / "lib").glob("python3.*/site-packages"))
    # the packages (numpy, scipy, pythonfmu, this project) come from this venv's site-packages, seen only
    # by the new venv: its base still has no numpy
    (site / "project.pth").write_text(f"import site; site.addsitedir({sysconfig.get_paths()['purelib']!r})\n")
    out = tmp_path / "fmus"
    cache = tmp_path / "native"
    script = ("import sys; from fmus.adapter import build_fmu; from cosim.registry import registry; "
              "e = registry.model('CoupledMass'); print(build_fmu(e.load(), sys.argv[1], model_name=e.name))")
    env = {**PLAIN_ENV, "COSIM_NATIVE_CACHE": str(cache)}
    subprocess.run([str(venv / "bin" / "python"), "-c", script, str(out)], check=True, env=env, timeout=300,
                   cwd=str(Path(__file__).parents[1]))
    folder = tmp_path / "unzipped"
    zipfile.ZipFile(out / "CoupledMass.fmu").extractall(folder)
    record = (folder / "resources" / "cosim_native.txt").read_text()
    assert f"executable={venv / 'bin' / 'python'}" in record and "/usr/lib/" in record
    md, outs, dt, t0 = _plan(folder)
    proc = _run_host(host, 2, folder, "CoupledMass", outs, t0, dt)
    assert proc.returncode == 0, proc.stderr
    (rows,) = _rows(proc.stdout)
    assert rows.shape == (STEPS + 1, len(outs) + 1) and np.isfinite(rows).all()


def test_without_a_compiler_the_fmu_keeps_pythonfmus_binary(tmp_path, monkeypatch, capsys):
    from fmus.adapter import build_fmu

    from cosim.registry import registry

    monkeypatch.setattr(native_build, "compiler", lambda: None)
    monkeypatch.setattr(native_build, "_NOTICED", set())
    e = registry.model("CoupledMass")
    fmu = build_fmu(e.load(), tmp_path, model_name=e.name)
    names = zipfile.ZipFile(fmu).namelist()
    assert "resources/cosim_native.txt" not in names and "binaries/linux64/CoupledMass.so" in names
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("notice: no C compiler found")



def test_a_python_master_with_our_fmus_exits_normally(built, tmp_path):
    """No os._exit is needed after our binary (only pythonfmu's has the use-after-free at exit):
    exit_without_teardown returns, and the interpreter's normal teardown ends with status 0."""
    fmu = tmp_path / "CoupledMass.fmu"
    folder = built[2, "CoupledMass"]
    with zipfile.ZipFile(fmu, "w") as z:
        for p in sorted(folder.rglob("*")):
            if p.is_file():
                z.write(p, p.relative_to(folder).as_posix())
    script = f"""
import sys
from cosim.slaves.fmi2 import FMUSlave
from cosim.slaves.fmu import exit_without_teardown, fmus_loaded
for k in range(3):
    s = FMUSlave("m%d" % k, {str(fmu)!r})
    s.setup(0.0, 1.0)
    s.enter_initialization()
    s.exit_initialization()
    for n in range(3):
        s.do_step(n * 0.01, 0.01)
    s.get_state()
    s.terminate()
assert fmus_loaded() and not fmus_loaded(pythonfmu=True)
exit_without_teardown(5)
print("returned")
sys.exit(0)
"""
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120,
                          cwd=str(Path(__file__).parents[1]))
    assert (proc.returncode, proc.stdout.strip()) == (0, "returned"), proc.stderr
