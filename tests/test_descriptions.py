"""Model descriptions kept per FMU file (cosim.slaves.descriptions) are the parse of that very file.

A kept description equals a fresh parse; changing the file (another FMU written over it) is a
new parse, never the old one; a damaged entry, a store turned off or an FMU that fails its
checks is parsed (or refused) as without the store.
"""

from __future__ import annotations

import os
import shutil
import zipfile
from pathlib import Path

import pytest

from cosim.errors import FMUError
from cosim.slaves import descriptions
from cosim.slaves.archive import read_description


def _summary(md) -> tuple:
    return (md.guid, md.fmiVersion, md.modelName, [(v.name, v.valueReference, v.causality, v.type, v.start)
                                                    for v in md.modelVariables])


@pytest.fixture
def store(tmp_path, monkeypatch) -> Path:
    monkeypatch.setenv("COSIM_FMU_CACHE", str(tmp_path / "cache"))
    monkeypatch.delenv("COSIM_DESCRIPTION_CACHE", raising=False)
    return tmp_path / "cache" / "descriptions"


def _renamed(src: Path, dst: Path, name: str) -> Path:
    """A copy of FMU ``src`` whose modelName is ``name`` (a different file, same variables)."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for info in zin.infolist():
            data = zin.read(info.filename)
            if info.filename == "modelDescription.xml":
                text = data.decode()
                head, _, rest = text.partition('modelName="')
                data = (head + f'modelName="{name}' + rest[rest.index('"'):]).encode()
            zout.writestr(info, data)
    return dst


def test_a_kept_description_is_a_fresh_parse_of_the_same_file(tmp_path, c_fmu, store, monkeypatch):
    fmu = Path(shutil.copy(c_fmu, tmp_path / "a.fmu"))
    first = read_description(fmu, "slave 'a'")
    assert len(list(store.glob("*.pickle"))) == 1
    again = read_description(fmu, "slave 'a'")
    assert again is not first and _summary(again) == _summary(first)
    monkeypatch.setenv("COSIM_DESCRIPTION_CACHE", "off")
    assert _summary(read_description(fmu, "slave 'a'")) == _summary(first)


def test_a_changed_file_is_parsed_again(tmp_path, c_fmu, store):
    fmu = Path(shutil.copy(c_fmu, tmp_path / "a.fmu"))
    assert read_description(fmu, "slave 'a'").modelName != "Renamed"
    other = _renamed(c_fmu, tmp_path / "b.fmu", "Renamed")
    os.replace(other, fmu)  # another FMU in the same place
    assert read_description(fmu, "slave 'a'").modelName == "Renamed"


def test_a_damaged_entry_is_parsed_again_and_replaced(tmp_path, c_fmu, store):
    fmu = Path(shutil.copy(c_fmu, tmp_path / "a.fmu"))
    want = _summary(read_description(fmu, "slave 'a'"))
    (entry,) = store.glob("*.pickle")
    entry.write_bytes(b"not a pickle")
    assert descriptions.load(fmu, True) is None
    assert _summary(read_description(fmu, "slave 'a'")) == want
    assert _summary(descriptions.load(fmu, True)) == want


def test_off_keeps_nothing_and_a_failing_fmu_is_never_kept(tmp_path, c_fmu, store, monkeypatch):
    fmu = Path(shutil.copy(c_fmu, tmp_path / "a.fmu"))
    monkeypatch.setenv("COSIM_DESCRIPTION_CACHE", "off")
    read_description(fmu, "slave 'a'")
    assert not store.exists()
    monkeypatch.delenv("COSIM_DESCRIPTION_CACHE")
    bad = tmp_path / "bad.fmu"
    with zipfile.ZipFile(bad, "w") as z:
        z.writestr("modelDescription.xml", "<fmiModelDescription fmiVersion='2.0'")
    for _ in range(2):
        with pytest.raises(FMUError, match="slave 'bad'"):
            read_description(bad, "slave 'bad'")
    assert not store.exists() or not list(store.glob("*.pickle"))


def test_an_empty_cache_setting_stores_nothing(tmp_path, c_fmu, monkeypatch):
    monkeypatch.setenv("COSIM_FMU_CACHE", "")
    fmu = Path(shutil.copy(c_fmu, tmp_path / "a.fmu"))
    assert read_description(fmu, "slave 'a'").modelName
    assert descriptions.load(fmu, True) is None
