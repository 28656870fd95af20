"""The generic FMU adapter: standard conformance, self-containment, state."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from cosim.cli.main import main as cosim_main
from cosim.slaves.fmi2 import FMUSlave

from .conftest import simulate_in_subprocess


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("fmus")
    assert cosim_main(["build", "--out", str(out), "--model", "CoupledMass"]) == 0
    return out


def test_build_writes_valid_fmu(built):
    fmu = built / "CoupledMass.fmu"
    assert fmu.exists()
    assert validate_fmu(str(fmu)) == []
    md = read_model_description(str(fmu))
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    units = {v.name: v.unit for v in md.modelVariables}
    assert units["x"] == "m" and units["F_coupling"] == "N" and units["c"] == "N.s/m"
    assert {u.name for u in md.unitDefinitions} >= {"m", "N", "kg"}
    outputs = [u.variable.name for u in md.outputs]
    assert sorted(outputs) == ["F_coupling", "v", "x"]
    assert sorted(u.variable.name for u in md.initialUnknowns) == sorted(outputs)
    assert float(md.defaultExperiment.stopTime) == 10.0


def test_fmu_carries_its_script_the_shared_modules_and_its_closure_only(built):
    """Besides pythonfmu: the slave script, private copies of the modules both templates import
    (fmus.adapter.SHARED) and the component's import closure, all under one build id."""
    import re
    import zipfile

    from fmus.adapter import SHARED

    z = zipfile.ZipFile(built / "CoupledMass.fmu")
    every = sorted(n[len("resources/"):] for n in z.namelist()
                   if n.startswith("resources/") and "pythonfmu" not in n and n != "resources/slavemodule.txt")
    native = {"cosim_bridge.so", "cosim_native.txt"}  # our own binary's bridge and record (fmus/native_build.py)
    assert len(native & set(every)) in (0, 2)
    names = [n for n in every if "__pycache__/" not in n and n not in native]
    build_id = re.fullmatch(r"cosim_CoupledMass_([0-9a-f]{12})\.py", names[0]).group(1)
    shared = [f"fmu_{Path(f).stem}_{build_id}.py" for f in SHARED.values()]
    package = [f"fmu_components_{build_id}/{f}" for f in ("__init__.py", "base.py", "errors.py", "oscillator.py")]
    assert sorted(shared) == [f"fmu_model_structure_{build_id}.py", f"fmu_slave_common_{build_id}.py",
                              f"fmu_statecodec_{build_id}.py"]
    assert names == sorted([names[0], *shared, *package])
    # beside each source its compiled module, checked against the source's hash (PEP 552), not its time
    tag = sys.implementation.cache_tag
    pycs = sorted(n for n in every if "__pycache__/" in n)
    assert pycs == sorted(str(Path(n).parent / "__pycache__" / f"{Path(n).stem}.{tag}.pyc").removeprefix("./")
                          for n in names)
    for n in pycs:
        data = z.read(f"resources/{n}")
        assert int.from_bytes(data[4:8], "little") == 0b11, n  # hash-based and checked


def test_fmu_runs_alone_under_fmpy(built, tmp_path):
    """A free mass (neighbour input held at 0): x = x0 cos(w t)."""
    r = simulate_in_subprocess(built / "CoupledMass.fmu", tmp_path, stop_time=2.0, step_size=0.01,
                               start_values={"x0": 0.2, "k": 3.0, "kc": 1.0, "m": 1.0})
    np.testing.assert_allclose(r["x"], 0.2 * np.cos(2.0 * r["time"]), atol=1e-12)


def test_vector_ports_use_structured_names(tmp_path):
    from components.thermal import Thermal
    from fmus.adapter import build_fmu

    fmu = build_fmu(Thermal, tmp_path)
    assert validate_fmu(str(fmu)) == []
    names = [v.name for v in read_model_description(str(fmu)).modelVariables]
    assert "T_mean[1]" in names and "T_mean[64]" in names and "T_mean[65]" not in names
    assert "sun_dir[3]" in names


def test_two_of_our_fmus_in_one_process(built, tmp_path):
    """Two different FMUs (own module names, private packages) loaded and stepped together."""
    from components.thermal import Thermal
    from fmus.adapter import build_fmu

    thermal = build_fmu(Thermal, tmp_path)
    a = FMUSlave("mass", built / "CoupledMass.fmu")
    b = FMUSlave("thermal", thermal)
    c = FMUSlave("mass_b", built / "CoupledMass.fmu")  # and a second instance of the first
    try:
        for s in (a, b, c):
            s.setup(0.0, 1.0)
        a.set_parameters({"x0": 0.1})
        c.set_parameters({"x0": 0.3})
        for s in (a, b, c):
            s.exit_initialization()
        for k in range(10):
            for s in (a, b, c):
                s.do_step(0.1 * k, 0.1)
        xa, xc = a.reader(["x"])()[0], c.reader(["x"])()[0]
        assert xc == pytest.approx(3 * xa, rel=1e-12)  # linear, independent instances
        assert np.all(b.reader(["T_mean[1]", "T_mean[64]"])() > 0)
    finally:
        for s in (a, b, c):
            s.terminate()


def test_fmu_state_round_trip(built):
    s = FMUSlave("m", built / "CoupledMass.fmu")
    s.setup(0.0, 10.0)
    s.set_parameters({"x0": 0.1, "c": 0.3})
    s.exit_initialization()
    write = s.writer(["x_other"])
    read = s.reader(["x", "v", "F_coupling"])
    t = 0.0
    for k in range(20):
        write(np.array([0.01 * k]))
        s.do_step(t, 0.01)
        t += 0.01
    snap = s.get_state()
    after = []
    for k in range(20):
        write(np.array([np.sin(k)]))
        s.do_step(0.2 + 0.01 * k, 0.01)
        after.append(read())
    s.set_state(snap)
    again = []
    for k in range(20):
        write(np.array([np.sin(k)]))
        s.do_step(0.2 + 0.01 * k, 0.01)
        again.append(read())
    s.terminate()
    np.testing.assert_array_equal(np.array(after), np.array(again))


def test_fmus_run_without_our_package(built, tmp_path):
    """A Python that has fmpy, numpy and scipy but not hooptruss-cosim (nor python-control) runs
    every one of our FMUs.

    The interpreter starts with ``-S -I`` (no site-packages, no user paths) and
    gets a path holding only links to the third-party packages it needs.
    """
    import numpy

    from cosim.slaves.cache import fmu_for
    from hooptruss.catalog import CATALOG

    site = Path(numpy.__file__).resolve().parent.parent
    lib = tmp_path / "lib"
    lib.mkdir()
    for entry in site.iterdir():
        name = entry.name.lower()
        if name.startswith(("numpy", "scipy", "fmpy", "lxml", "attr", "jinja2", "markupsafe", "lark",
                            "msgpack", "nbformat", "fastjsonschema", "jsonschema", "referencing", "rpds",
                            "traitlets", "jupyter_core", "platformdirs", "typing_extensions")):
            (lib / entry.name).symlink_to(entry)
    fmus = {m: str(fmu_for(m)) for m in CATALOG}
    code = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(lib)!r})
        for forbidden in ("components", "cosim", "control"):
            try:
                __import__(forbidden)
            except ImportError:
                pass
            else:
                raise SystemExit(forbidden + " is importable: the test is not isolated")
        from fmpy import simulate_fmu
        r = simulate_fmu({fmus['CoupledMass']!r}, stop_time=1.0, step_size=0.01,
                         start_values={{'x0': 0.2, 'k': 3.0, 'kc': 1.0}}, validate=False)
        print(repr(float(r['x'][-1])))
        for name, path in {fmus!r}.items():
            simulate_fmu(path, stop_time=0.05, step_size=0.01, validate=False)
            print("ran", name)
        # skip the exit code of pythonfmu 0.7.0's binary if a fallback FMU carries it (a use-after-free)
        import os
        sys.stdout.flush()
        os._exit(0)
    """)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    p = subprocess.run([sys.executable, "-S", "-I", "-c", code], capture_output=True, text=True,
                       env=env, cwd=tmp_path, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    lines = p.stdout.strip().splitlines()
    assert float(lines[0]) == pytest.approx(0.2 * np.cos(2.0), abs=1e-12)
    assert sorted(l.split()[1] for l in lines[1:]) == sorted(CATALOG)


def test_fmu_step_failure_reports_component_message(built):
    s = FMUSlave("m", built / "CoupledMass.fmu")
    s.setup(0.0, 1.0)
    s.exit_initialization()
    from cosim.errors import SlaveStepError

    with pytest.raises(SlaveStepError, match=r"slave 'm': step at t=0 s failed: .*step size must be > 0"):
        s.do_step(0.0, -1.0)
    s.terminate()


def test_fmu_rejects_bad_parameter_with_its_message(built):
    from cosim.errors import FMUError

    s = FMUSlave("m", built / "CoupledMass.fmu")
    s.setup(0.0, 1.0)
    with pytest.raises(FMUError, match=r"m.m = -1.0: expected a finite number in \(0, inf\)"):
        s.set_parameters({"m": -1.0})
    s.terminate()


@pytest.mark.parametrize("model", ["CoupledMass", "Thermal", "Structure", "Attitude", "SlidingModeController",
                                   "PDController", "Orbit", "Wheels"])
def test_every_catalogued_fmu_validates_clean(model):
    from cosim.slaves.cache import fmu_for
    from cosim.registry import registry

    fmu = fmu_for(model)
    assert validate_fmu(str(fmu)) == []
    md = read_model_description(str(fmu))
    comp = registry.component_class(model)()
    n_scalars = sum(p.n for p in comp.ports.values())
    assert len(md.modelVariables) == n_scalars
    real_with_unit = [v for v in md.modelVariables if v.type == "Real" and v.unit]
    assert {v.unit for v in real_with_unit} <= {u.name for u in md.unitDefinitions}
    assert len(md.initialUnknowns) == len(md.outputs) > 0
