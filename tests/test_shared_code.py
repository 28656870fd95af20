"""FMUs of identical code share their modules in one process, and FMU cache entries are read once.

- The deep digests (fmus/shared_code.py): a property test over random import graphs (a
  module's digest changes exactly when a file it can reach changes), and the digests of
  two builds of one component are equal.
- The paper's four FMUs in one process hold one copy of each module they have in common
  (the structure's modal model is computed once), and run bit for bit as with sharing off
  (``COSIM_FMU_SHARED_CODE=0``, every FMU its own copies). That is a check of the coupling
  of identical code, not of the physics (which the in-process agreement tests cover).
- A late import inside a shared module still works after the folder of the FMU that
  imported the module first is gone.
- A cache entry's full check is remembered beside it, and its extracted copy is made once.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fmus.shared_code as shared_code
from fmus import slave_common, statecodec

ROOT = Path(__file__).resolve().parent.parent
TIMEOUT = 600


def test_the_marker_of_the_table_is_the_digest_scheme():
    assert slave_common._SHARED_MARK == shared_code.SCHEME


# -- deep digests ----------------------------------------------------------------------------------

NAMES = ["a", "b", "c", "d", "e"]


def _digests(edges: dict[str, set[str]], texts: dict[str, str], private: str = "fmu_p_000000000000"):
    root = Path("/pkgroot")
    files = [root / "__init__.py", *(root / f"{n}.py" for n in NAMES)]
    by_file = {root / "__init__.py": "", **{root / f"{n}.py": texts[n] for n in NAMES}}

    def imports_of(path, dotted, top):
        return {f"p.{d}" for d in edges.get(path.stem, set())} | {"p.not_a_module"}

    out = shared_code.deep_digests({"p": (root, files)}, {"p": private}, by_file, imports_of)
    return out[private]


def _reach(edges: dict[str, set[str]], start: str) -> set[str]:
    seen, todo = {start}, [start]
    while todo:
        for d in edges.get(todo.pop(), set()):
            if d not in seen:
                seen.add(d)
                todo.append(d)
    return seen


@settings(max_examples=60, deadline=None)
@given(edges=st.dictionaries(st.sampled_from(NAMES), st.sets(st.sampled_from(NAMES), max_size=3)),
       changed=st.sampled_from(NAMES))
def test_a_digest_changes_exactly_when_a_reachable_file_changes(edges, changed):
    texts = {n: f"X = {n!r}\n" for n in NAMES}
    before = _digests(edges, texts)
    after = _digests(edges, {**texts, changed: texts[changed] + "Y = 1\n"}, private="fmu_p_ffffffffffff")
    assert set(before) == set(NAMES)  # every plain module, the package's __init__ left out
    for n in NAMES:
        assert (before[n] != after[n]) == (changed in _reach(edges, n)), n
    assert len(set(before.values())) == len(NAMES)  # modules in one cycle still differ: each names itself


def test_two_builds_of_a_component_have_equal_digests(tmp_path):
    from fmus.adapter import build_fmu

    def digests(fmu):
        import json
        import re
        import zipfile

        with zipfile.ZipFile(fmu) as z:
            script = next(z.read(n).decode() for n in z.namelist() if re.fullmatch(r"resources/cosim_\w+\.py", n))
        line = next(ln for ln in script.splitlines() if ln.startswith("_SHARED_CODE = "))
        (private, mods), = json.loads(eval(line.split("json.loads(", 1)[1][:-1])).items()
        return private, mods

    p1, d1 = digests(build_fmu("components.oscillator:CoupledMass", tmp_path / "one"))
    p2, d2 = digests(build_fmu("components.oscillator:CoupledMass", tmp_path / "two"))
    assert p1 != p2 and d1 == d2 and "oscillator" in d1 and "base" in d1


def test_a_state_names_a_class_of_a_shared_module_by_its_package():
    cls = type("ModalModel", (), {"__module__": "fmu_components_0123456789ab.structure.coupling"})
    private = {"fmu_components_ffffffffffff": "components"}
    assert statecodec.private_type_name(cls, private) == "components.structure.coupling:ModalModel"
    alien = type("X", (), {"__module__": "fmu_userpkg_0123456789ab.x"})
    with pytest.raises(TypeError, match="is not a class of this FMU"):
        statecodec.private_type_name(alien, private)


# -- the paper's FMUs in one process ---------------------------------------------------------------

PAPER_RUN = textwrap.dedent("""
    import sys
    from cosim.system.system import System
    s = System.from_toml({toml!r})
    s.stop_time = 0.05
    with s.build(master="fmu") as ex:
        r = ex.run()
    import numpy as np
    np.save(sys.argv[1] + ".npy", r.values)
    couplings = {{id(m) for n, m in list(sys.modules.items())
                 if n.startswith("fmu_components_") and n.endswith(".structure.coupling")}}
    names = [n for n in sys.modules if n.startswith("fmu_components_") and n.endswith(".structure.coupling")]
    misses = sum(m._modal_model_cached.cache_info().misses for m in
                 {{id(sys.modules[n]): sys.modules[n] for n in names}}.values())
    print(len(names), len(couplings), misses)
""")


def _paper(tmp_path: Path, shared: str) -> tuple[list[int], object]:
    import numpy as np

    out = tmp_path / f"paper_{shared}"
    code = PAPER_RUN.format(toml=str(ROOT / "examples" / "paper" / "paper.toml"))
    env = dict(os.environ, PYTHONPATH=str(ROOT), COSIM_FMU_SHARED_CODE=shared, PYTHONWARNINGS="default")
    r = subprocess.run([sys.executable, "-c", code, str(out)], env=env, cwd=tmp_path, capture_output=True,
                       text=True, timeout=TIMEOUT)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stderr == "", r.stderr[-2000:]  # no ImportWarning: a shared module keeps its own spec
    return [int(x) for x in r.stdout.split()[-3:]], np.load(str(out) + ".npy")


def test_the_paper_fmus_share_one_copy_of_each_module_and_run_as_with_their_own(tmp_path):
    import numpy as np

    (names, copies, misses), shared = _paper(tmp_path, "1")
    (names0, copies0, misses0), alone = _paper(tmp_path, "0")
    # the FMUs importing the structure's coupling module: each name one object, one modal model
    assert names >= 2 and copies == 1 and misses == 1
    assert names0 == copies0 >= 3 and misses0 >= 3  # each FMU its own copy and its own modal model
    np.testing.assert_array_equal(shared, alone)


# -- a late import after the first FMU's folder is gone ---------------------------------------------

COMPONENT = '''
from components.base import Component, output_port
from .common import late_value


class {cls}(Component):
    model_name = "{cls}"

    def declare_ports(self):
        return [output_port("y")]

    def on_initialize(self, t0):
        self["y"] = 0.0

    def on_step(self, t, h):
        self["y"] = late_value()
'''

LATE_RUN = textwrap.dedent("""
    import shutil, sys
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    a, b = sys.argv[1], sys.argv[2]
    slaves = []
    for path, ident in ((a, "ShareA"), (b, "ShareB")):
        md = read_model_description(path)
        folder = extract(path)
        f = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=ident, instanceName=ident)
        f.instantiate()
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
        f.exitInitializationMode()
        slaves.append((f, folder, {v.name: v.valueReference for v in md.modelVariables}))
    common = [m for n, m in sys.modules.items() if n.startswith("fmu_sharepkg_") and n.endswith(".common")]
    assert len(common) == 2 and common[0] is common[1], common  # one module for both FMUs
    first = common[0].__name__.split(".")[0]
    assert not any(n.startswith(first) and n.endswith(".late") for n in sys.modules)  # not imported yet
    (fa, folder_a, _), (fb, _, vrs) = slaves
    fa.terminate()
    fa.freeInstance()
    shutil.rmtree(folder_a)  # the host removes the first FMU's folder
    fb.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.1)
    print(fb.getReal([vrs["y"]])[0])
""")


@pytest.fixture()
def share_package(tmp_path, monkeypatch):
    pkg = tmp_path / "site" / "sharepkg"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "common.py").write_text("def late_value():\n    from .late import VALUE  # late: at the first step\n"
                                   "    return VALUE\n")
    (pkg / "late.py").write_text("VALUE = 7.25\n")
    for name in ("ShareA", "ShareB"):
        (pkg / f"{name.lower()}.py").write_text(COMPONENT.format(cls=name))
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    yield pkg
    for name in [m for m in sys.modules if m == "sharepkg" or m.startswith("sharepkg.")]:
        del sys.modules[name]


def test_a_late_import_survives_the_removal_of_the_first_fmus_folder(share_package, tmp_path):
    from fmus.adapter import build_fmu

    a = build_fmu("sharepkg.sharea:ShareA", tmp_path / "out")
    b = build_fmu("sharepkg.shareb:ShareB", tmp_path / "out")
    env = dict(os.environ, PYTHONPATH=str(ROOT), PYTHONWARNINGS="default")
    r = subprocess.run([sys.executable, "-c", LATE_RUN, str(a), str(b)], env=env, cwd=tmp_path,
                       capture_output=True, text=True, timeout=TIMEOUT)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "Warning" not in r.stderr, r.stderr[-2000:]
    assert float(r.stdout.split()[-1]) == 7.25


# -- the cache entry, checked and extracted once ----------------------------------------------------

@pytest.fixture()
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("COSIM_FMU_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


def test_a_checked_entry_is_not_read_again_until_it_is_touched(cache, monkeypatch):
    from cosim.slaves import cache as c

    p = c.fmu_for("CoupledMass")
    assert p.with_name(p.name + ".verified").is_file()
    c._VERIFIED.clear()
    read = []
    monkeypatch.setattr(c, "_digest", lambda q: read.append(q) or "0")
    assert c.verify_entry(p) is None and read == []  # the record of the full check serves
    os.utime(p, ns=(p.stat().st_atime_ns, p.stat().st_mtime_ns))  # same times, but the change time moves
    c._VERIFIED.clear()
    assert "SHA-256 differs" in c.verify_entry(p) and read == [p]


@pytest.mark.parametrize("record", ["garbage", "[1, 2]", "directory", "1e306"])
def test_a_crafted_check_record_is_ignored(cache, monkeypatch, record):
    from cosim.slaves import cache as c

    p = c.fmu_for("CoupledMass")
    q = p.with_name(p.name + ".verified")
    q.unlink()
    if record == "directory":
        q.mkdir()
    else:
        q.write_text(record)
    c._VERIFIED.clear()
    read = []
    real = c._digest
    monkeypatch.setattr(c, "_digest", lambda path: read.append(path) or real(path))
    assert c.verify_entry(p) is None and read == [p]  # checked in full


def test_an_entry_is_extracted_once_and_a_partial_copy_is_replaced(cache, monkeypatch, tmp_path):
    import cosim.slaves.archive as archive
    from cosim.slaves import cache as c
    from cosim.system.system import System

    def run():
        s = System(stop_time=0.1, macro_step=0.01)
        s.add("m1", model="CoupledMass", parameters={"x0": 0.1})
        s.add("m2", model="CoupledMass")
        s.connect("m1.x", "m2.x_other").connect("m2.x", "m1.x_other")
        with s.build(master="fmu") as ex:
            return ex.run().values

    first = run()
    p = c.fmu_for("CoupledMass")
    copies = list(p.parent.glob("*.unpacked"))
    assert len(copies) == 1 and (copies[0] / ".cosim-unpacked").is_file()
    assert (copies[0] / "modelDescription.xml").is_file()
    monkeypatch.setattr(archive, "safe_extract", lambda *a, **k: pytest.fail("extracted again"))
    import cosim.slaves.fmu as fmu_mod
    monkeypatch.setattr(fmu_mod, "safe_extract", lambda *a, **k: pytest.fail("extracted again"))
    assert (run() == first).all()
    monkeypatch.undo()
    monkeypatch.setenv("COSIM_FMU_CACHE", str(cache))
    (copies[0] / ".cosim-unpacked").unlink()  # a copy without its mark: not one we completed
    assert c.unpacked_entry(p, "slave 'm1'") == str(copies[0])
    assert (copies[0] / ".cosim-unpacked").is_file()
    assert not [q for q in p.parent.iterdir() if q.name.startswith(".cosim_fmu_")]  # no temporary left


def test_a_read_only_cache_extracts_into_a_temporary_folder(cache, monkeypatch):
    from cosim.slaves import cache as c

    p = c.fmu_for("CoupledMass")
    import cosim.slaves.archive as archive

    def refuse(path, who, where=None):
        if where is not None:
            raise OSError(30, "Read-only file system")
        return real(path, who)

    real = archive.safe_extract
    monkeypatch.setattr(archive, "safe_extract", refuse)
    assert c.unpacked_entry(p, "slave 'm'") is None
    assert c.unpacked_entry(p.parent / "elsewhere.fmu", "slave 'm'") is None  # not an entry


def test_a_rebuilt_entry_gets_a_new_copy_and_the_old_one_goes(cache, capsys):
    from cosim.slaves import cache as c

    p = c.fmu_for("CoupledMass")
    old = c.unpacked_entry(p, "slave 'm'")
    b = bytearray(p.read_bytes())
    b[len(b) // 2] ^= 0xFF
    p.write_bytes(bytes(b))  # damaged: the next look-up rebuilds it (another build, another SHA-256)
    assert c.unpacked_entry(p, "slave 'm'") is None  # a damaged entry is never extracted
    assert c.fmu_for("CoupledMass") == p and "rebuilding it" in capsys.readouterr().err
    new = c.unpacked_entry(p, "slave 'm'")
    assert new is not None and new != old and not Path(old).exists()
    assert [q.name for q in p.parent.glob("*.unpacked")] == [Path(new).name]


@pytest.mark.parametrize("obstacle", ["file", "fifo"])
def test_something_else_in_the_copys_place_means_a_temporary_extraction(cache, obstacle):
    from cosim.slaves import cache as c
    from cosim.system.system import System

    p = c.fmu_for("CoupledMass")
    digest = p.with_name(p.name + ".sha256").read_text().split()[0]
    target = p.with_name(f"{p.stem}.{digest[:16]}.unpacked")
    if obstacle == "file":
        target.write_text("not a folder")
    else:
        os.mkfifo(target)
    assert c.unpacked_entry(p, "slave 'm1'") is None
    assert not [q for q in p.parent.iterdir() if q.name.startswith(".cosim_fmu_")]  # no temporary left
    s = System(stop_time=0.05, macro_step=0.01)
    s.add("m1", model="CoupledMass", parameters={"x0": 0.1})
    s.add("m2", model="CoupledMass")
    s.connect("m1.x", "m2.x_other").connect("m2.x", "m1.x_other")
    with s.build(master="fmu") as ex:
        r = ex.run()
    assert r.values.shape[0] == 6 and np.isfinite(r.values).all()
