"""The module closure of an FMU's component is found once and remembered with a stamp of its files.

Finding it parses every module on the way; remembering it cuts that from every later start with
FMUs. The checks: a remembered answer equals a fresh one, it is not re-parsed while nothing changed,
a changed or added module is seen (the stamp), a damaged store is ignored, and the store serves
another process.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

import fmus.adapter as adapter
from components.oscillator import CoupledMass
from components.structure.component import StructureModal

ROOT = Path(__file__).resolve().parent.parent


def _fresh(cls):
    """The closure found again from the sources, nothing remembered."""
    saved, store = dict(adapter._MEMO), adapter.CLOSURE_STORE
    adapter._MEMO.clear()
    adapter.CLOSURE_STORE = None
    try:
        return adapter.code_files(cls)
    finally:
        adapter._MEMO.clear()
        adapter._MEMO.update(saved)
        adapter.CLOSURE_STORE = store


@pytest.fixture
def store(tmp_path, monkeypatch):
    monkeypatch.setattr(adapter, "CLOSURE_STORE", tmp_path / "closures.json")
    monkeypatch.setattr(adapter, "_MEMO", {})
    return tmp_path / "closures.json"


def _no_parsing(monkeypatch):
    def refuse(*a, **k):
        raise AssertionError("parsed a module although nothing changed")
    monkeypatch.setattr(adapter, "_imports_of", refuse)


@pytest.mark.parametrize("cls", [CoupledMass, StructureModal])
def test_a_remembered_closure_equals_a_fresh_one_and_is_not_parsed_again(store, monkeypatch, cls):
    first = adapter.code_files(cls)
    assert first == _fresh(cls)
    assert store.is_file()
    adapter._MEMO.clear()  # from the store alone, as a new process would
    _no_parsing(monkeypatch)
    assert adapter.code_files(cls) == first
    remembered = adapter.code_hash(cls)
    monkeypatch.undo()
    adapter._MEMO.clear()
    saved, adapter.CLOSURE_STORE = adapter.CLOSURE_STORE, None
    try:
        assert remembered == adapter.code_hash(cls)  # the hash of the modules found afresh
    finally:
        adapter.CLOSURE_STORE = saved


@pytest.fixture
def package(tmp_path, monkeypatch):
    pkg = tmp_path / "memopkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "helpers.py").write_text("GAIN = 2.0\n")
    (pkg / "lag.py").write_text(textwrap.dedent("""
        from components.base import Component, input_port, output_port
        from .helpers import GAIN


        class Lag(Component):
            model_name = "MemoLag"

            def declare_ports(self):
                return [input_port("u"), output_port("y")]

            def on_initialize(self, t0):
                self["y"] = 0.0

            def on_step(self, t, h):
                self["y"] = GAIN * self["u"]
    """))
    monkeypatch.syspath_prepend(str(tmp_path))
    yield pkg
    for name in [n for n in sys.modules if n == "memopkg" or n.startswith("memopkg.")]:
        del sys.modules[name]


def _names(out) -> set[str]:
    return {f"{top}/{p.relative_to(root)}" for top, (root, files) in out.items() for p in files}


def test_a_changed_import_is_seen(store, package):
    assert "memopkg/extra.py" not in _names(adapter.code_files("memopkg.lag:Lag"))
    (package / "extra.py").write_text("OFFSET = 1.0\n")
    text = (package / "lag.py").read_text().replace("from .helpers import GAIN",
                                                    "from .helpers import GAIN\nfrom .extra import OFFSET")
    time.sleep(0.01)
    (package / "lag.py").write_text(text)
    os.utime(package / "lag.py", ns=(time.time_ns(), time.time_ns() + 10**9))  # a coarse clock
    out = adapter.code_files("memopkg.lag:Lag")
    assert "memopkg/extra.py" in _names(out) and out == _fresh("memopkg.lag:Lag")


def test_an_edited_module_changes_the_hash_even_with_its_stamp_kept(store, package):
    """The hash is of the bytes: a file rewritten within the clock's resolution still counts."""
    before = adapter.code_hash("memopkg.lag:Lag")
    st = os.stat(package / "helpers.py")
    (package / "helpers.py").write_text("GAIN = 3.0\n")  # same size
    os.utime(package / "helpers.py", ns=(st.st_atime_ns, st.st_mtime_ns))
    assert adapter.code_hash("memopkg.lag:Lag") != before


@pytest.mark.parametrize("damage", ["garbage", "list", "wrong shapes", "directory", "deep", "outside its root",
                                    "another package"])
def test_a_damaged_or_crafted_store_is_ignored(store, damage, tmp_path):
    adapter.code_files(CoupledMass)
    good = json.loads(store.read_text())
    (key, entry), = good.items()
    if damage == "directory":
        store.unlink()
        store.mkdir()
    elif damage in ("outside its root", "another package"):
        evil = tmp_path / "evil.py"
        evil.write_text("import os\n")
        files = entry["files"]
        if damage == "outside its root":
            root = files["components"][0]
            files["components"][1].append(os.path.join(root, os.path.relpath(evil, root)))  # root/../../evil.py
        else:
            files["evilpkg"] = [str(tmp_path), [str(evil)]]
        entry["stamp"] = adapter._stamp([f for _, fs in files.values() for f in fs])  # a matching stamp
        store.write_text(json.dumps({key: entry}))
    else:
        store.write_text({"garbage": "{not json", "list": "[1, 2, 3]", "deep": "[" * 100000 + "]" * 100000,
                          "wrong shapes": json.dumps({key: {"files": 3, "stamp": None}})}[damage])
    adapter._MEMO.clear()
    assert adapter.code_files(CoupledMass) == _fresh(CoupledMass)


def test_an_edit_that_keeps_size_and_time_is_seen(store, package):
    """The stamp is of the files' contents: an import changed within the clock's resolution counts."""
    (package / "helperz.py").write_text("GAIN = 2.0\n")
    assert "memopkg/helperz.py" not in _names(adapter.code_files("memopkg.lag:Lag"))
    lag = package / "lag.py"
    st = lag.stat()
    lag.write_text(lag.read_text().replace("from .helpers import", "from .helperz import"))
    os.utime(lag, ns=(st.st_atime_ns, st.st_mtime_ns))
    assert lag.stat().st_size == st.st_size
    assert "memopkg/helperz.py" in _names(adapter.code_files("memopkg.lag:Lag"))


def test_the_store_serves_another_process(store):
    adapter.code_files(CoupledMass)
    code = textwrap.dedent(f"""
        import fmus.adapter as a
        from pathlib import Path
        a.CLOSURE_STORE = Path({str(store)!r})
        def refuse(*x, **k):
            raise SystemExit("parsed")
        a._imports_of = refuse
        from components.oscillator import CoupledMass
        print(sorted(str(p) for _, fs in a.code_files(CoupledMass).values() for p in fs))
    """)
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                       env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == str(sorted(str(p) for _, fs in _fresh(CoupledMass).values() for p in fs))
