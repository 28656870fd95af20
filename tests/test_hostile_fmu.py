"""Hostile FMU archives, model descriptions, FMU caches, FMU states and structural parameters.

Every archive is built here with :mod:`zipfile`; every case ends in a one-line
error that names the FMU (or parameter) and what was expected, never a
traceback, and writes nothing outside its temporary folders. Cases that run a
child process are bounded by ``timeout``.
"""

from __future__ import annotations

import dataclasses
import errno
import hashlib
import json
import os
import pickle
import struct
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from components.errors import ComponentError, ParameterError, PortError
from cosim.errors import CosimError, FMUError, SlaveStepError
from fmus import statecodec

ROOT = Path(__file__).resolve().parent.parent
DATA = Path(__file__).resolve().parent / "data"
BASE_MD = (DATA / "cfmu" / "modelDescription.xml").read_text()
TIMEOUT = 240


def one_line(msg: str) -> bool:
    return "\n" not in str(msg).strip() and "Traceback" not in str(msg)


def _fmu_with(tmp: Path, name: str, md: str = BASE_MD, extra: dict[str, bytes] | None = None,
              infos: list[tuple[zipfile.ZipInfo, bytes]] | None = None, binary: Path | bytes | None = None) -> Path:
    """An FMU archive with this model description, extra entries and (optionally) the lag binary."""
    p = tmp / name
    with zipfile.ZipFile(p, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", md)
        if binary is not None:
            data = binary.read_bytes() if isinstance(binary, Path) else binary
            z.writestr("binaries/linux64/lag.so", data)
        for k, v in (extra or {}).items():
            z.writestr(k, v)
        for info, data in infos or []:
            z.writestr(info, data)
    return p


@pytest.fixture()
def private_tmp(tmp_path, monkeypatch):
    """Extraction goes into a private temporary folder (so 'nothing left behind' is checkable)."""
    d = tmp_path / "tmp"
    d.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(d))
    return d


@pytest.fixture(scope="module")
def lag_binary(tmp_path_factory) -> Path:
    from tests.conftest import compile_c_fmu

    fmu = compile_c_fmu(DATA / "cfmu", tmp_path_factory.mktemp("lagbin"), "lag", "Lag.fmu")
    out = fmu.parent / "lag.so"
    assert out.exists()
    return out


# ============================================================================ archives
@pytest.mark.parametrize("ident", ["../lag", "../../../../usr/lib/x86_64-linux-gnu/libc", "/tmp/lag", "sub/lag",
                                   "a\\lag", "C:lag", "C:\\lag", "lag.so", "", "9lag"])
def test_unsafe_model_identifier_is_refused_before_loading(tmp_path, ident):
    md = BASE_MD.replace('modelIdentifier="lag"', f'modelIdentifier="{ident}"')
    p = _fmu_with(tmp_path, "Evil.fmu", md)
    from cosim.slaves.fmi2 import FMUSlave

    with pytest.raises(FMUError, match=r"slave 'e'.*modelIdentifier .* is not a C identifier") as exc:
        FMUSlave("e", p)  # the library is opened only in setup(): refusing here opens nothing
    assert one_line(exc.value)


def test_model_identifier_with_nul_is_refused(tmp_path):
    md = BASE_MD.replace('modelIdentifier="lag"', 'modelIdentifier="lag&#0;x"')
    from cosim.slaves.fmi2 import FMUSlave

    with pytest.raises(FMUError, match=r"slave 'e'") as exc:
        FMUSlave("e", _fmu_with(tmp_path, "Nul.fmu", md))
    assert one_line(exc.value)


def _symlink(name: str, target: str) -> tuple[zipfile.ZipInfo, bytes]:
    info = zipfile.ZipInfo(name)
    info.create_system = 3
    info.external_attr = (0o120777 << 16)
    return info, target.encode()


@pytest.mark.parametrize("entry, why", [
    ("../escaped.txt", "contains '..'"),
    ("resources/../../escaped.txt", "contains '..'"),
    ("/tmp/h11_escaped_abs.txt", "is an absolute path"),
    ("C:/escaped.txt", "starts with a drive letter"),
    ("resources\\..\\..\\escaped.txt", "contains a backslash"),
    ("link", "is a symbolic link"),
])
def test_unsafe_entries_are_refused_and_nothing_is_written(tmp_path, private_tmp, lag_binary, entry, why):
    from cosim.slaves.fmi2 import FMUSlave

    if entry == "link":
        infos = [_symlink("resources/link", "/etc/passwd")]
    else:
        infos = [(zipfile.ZipInfo(entry), b"escaped")]
    p = _fmu_with(tmp_path, "Evil.fmu", infos=infos, binary=lag_binary)
    s = FMUSlave("e", p)
    with pytest.raises(FMUError, match=rf"slave 'e': Evil.fmu: archive entry .* {why}; refusing to extract") as exc:
        s.setup(0.0, 1.0)
    assert one_line(exc.value)
    assert list(private_tmp.iterdir()) == []  # no folder left behind
    assert not (tmp_path / "escaped.txt").exists() and not Path("/tmp/h11_escaped_abs.txt").exists()


def test_zip_bomb_is_refused_by_ratio(tmp_path, private_tmp, lag_binary):
    from cosim.slaves.fmi2 import FMUSlave

    p = _fmu_with(tmp_path, "Bomb.fmu", extra={"resources/zeros.bin": bytes(64 * 1024**2)}, binary=lag_binary)
    assert p.stat().st_size < 1024**2  # 64 MiB of zeros deflate to about 64 kB
    with pytest.raises(FMUError, match=r"Bomb.fmu unpacks to \d+ bytes from \d+ \(ratio \d+ > 200") as exc:
        FMUSlave("b", p).setup(0.0, 1.0)
    assert one_line(exc.value)
    assert list(private_tmp.iterdir()) == []


def test_total_size_limit_is_configurable(tmp_path, private_tmp, lag_binary, monkeypatch):
    from cosim.slaves.fmi2 import FMUSlave

    p = _fmu_with(tmp_path, "Big.fmu", extra={"resources/noise.bin": os.urandom(3 * 1024**2)}, binary=lag_binary)
    monkeypatch.setenv("COSIM_FMU_MAX_EXTRACT", "2M")
    with pytest.raises(FMUError, match=r"Big.fmu unpacks to \d+ bytes, more than the limit of 2097152 "
                                       r"\(COSIM_FMU_MAX_EXTRACT\)"):
        FMUSlave("b", p).setup(0.0, 1.0)
    assert list(private_tmp.iterdir()) == []
    monkeypatch.setenv("COSIM_FMU_MAX_EXTRACT", "lots")
    with pytest.raises(FMUError, match=r"COSIM_FMU_MAX_EXTRACT='lots': expected a size in bytes"):
        FMUSlave("b", p).setup(0.0, 1.0)
    monkeypatch.setenv("COSIM_FMU_MAX_EXTRACT", "8M")
    monkeypatch.setenv("COSIM_FMU_MAX_RATIO", "0")
    with pytest.raises(FMUError, match=r"COSIM_FMU_MAX_RATIO='0': expected a number >= 1"):
        FMUSlave("b", p).setup(0.0, 1.0)


def test_headers_that_lie_about_sizes_are_caught(tmp_path, private_tmp):
    """An entry whose local data is longer than its declared size: zipfile stops at the declared
    size and the CRC check fails, a one-line error, folder removed."""
    from cosim.slaves.archive import safe_extract

    p = tmp_path / "Lie.fmu"
    with zipfile.ZipFile(p, "w", zipfile.ZIP_STORED) as z:
        z.writestr("modelDescription.xml", BASE_MD)
        z.writestr("resources/a.bin", b"A" * 1000)
    raw = bytearray(p.read_bytes())
    i = raw.find(b"A" * 1000)
    raw[i:i + 10] = b"B" * 10  # CRC no longer matches
    p.write_bytes(bytes(raw))
    with pytest.raises(FMUError, match=r"slave 'l': cannot extract Lie.fmu into .*") as exc:
        safe_extract(p, "slave 'l'")
    assert one_line(exc.value)
    assert list(private_tmp.iterdir()) == []


def test_extraction_into_a_full_temp_folder(tmp_path, lag_binary):
    """A write that fails (RLIMIT_FSIZE stands in for a full disk: the write raises OSError):
    one line, exit 2, no folder left behind. In a child process, bounded in time."""
    fmu = _fmu_with(tmp_path, "Fat.fmu", extra={"resources/noise.bin": os.urandom(2 * 1024**2)},
                    binary=lag_binary)
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    code = f"""
import resource, signal, sys
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
resource.setrlimit(resource.RLIMIT_FSIZE, (256 * 1024, 256 * 1024))
from cosim.errors import FMUError
from cosim.slaves.fmi2 import FMUSlave
try:
    FMUSlave("f", {str(fmu)!r}).setup(0.0, 1.0)
except FMUError as exc:
    print(exc, file=sys.stderr)
    sys.exit(2)
sys.exit(0)
"""
    env = dict(os.environ, PYTHONPATH=str(ROOT), TMPDIR=str(tmp))
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=TIMEOUT)
    assert r.returncode == 2, r.stderr
    assert "cannot extract Fat.fmu into" in r.stderr and "File too large" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert list(tmp.iterdir()) == []


def test_failed_load_restores_cwd_and_removes_its_folder(tmp_path, private_tmp):
    from cosim.slaves.fmi2 import FMUSlave

    p = _fmu_with(tmp_path, "Broken.fmu", binary=b"\x7fELF this is not a shared library")
    cwd = os.getcwd()
    with pytest.raises(FMUError, match=r"slave 'b': cannot load the binary of .*Broken.fmu") as exc:
        FMUSlave("b", p).setup(0.0, 1.0)
    assert one_line(exc.value)
    assert os.getcwd() == cwd
    assert list(private_tmp.iterdir()) == []


def test_not_a_file_and_missing_description(tmp_path):
    from cosim.slaves.fmi2 import FMUSlave

    d = tmp_path / "Dir.fmu"
    d.mkdir()
    with pytest.raises(FMUError, match=r"Dir.fmu is not a file"):
        FMUSlave("d", d)
    p = tmp_path / "Empty.fmu"
    with zipfile.ZipFile(p, "w") as z:
        z.writestr("other.txt", "x")
    with pytest.raises(FMUError, match=r"Empty.fmu has no modelDescription.xml"):
        FMUSlave("d", p)


# ============================================================================ model descriptions
_SV_U = 'name="u" valueReference="1"'


@pytest.mark.parametrize("old, new, match", [
    ('name="u"', 'name="k"', r"variable 'k' is declared twice \(#1 and #2\); names must be unique"),
    ('name="u"', 'name=""', r"variable #2 has an empty name"),
    ('<Integer start="0"/>', '<Quaternion start="0"/>',
     r"variable 'count' has the type element\(s\) 'Quaternion'; FMI 2.0 expects exactly one of"),
    ('<Real start="1" unit="1/s"/>', '<Real start="abc" unit="1/s"/>', r"variable 'k': start value 'abc' is not a Real"),
    ('<Integer start="0"/>', '<Integer start="1.5"/>', r"variable 'count': start value '1.5' is not an Integer"),
    ('<Integer start="0"/>', '<Integer start="4294967296"/>', r"variable 'count': start value .* 32-bit range"),
    (_SV_U, 'name="u" valueReference="4294967296"', r"variable 'u': valueReference '4294967296' is not an integer "
                                                    r"in 0..4294967295"),
    (_SV_U, 'name="u" valueReference="-1"', r"variable 'u': valueReference '-1' is not an integer"),
    (_SV_U, 'name="u" valueReference="1e99"', r"variable 'u': valueReference '1e99' is not an integer"),
    (_SV_U, 'name="u" valueReference="99999999999999999999999999"', r"variable 'u': valueReference"),
    (_SV_U, 'valueReference="1"', r"variable #2 has no name attribute"),
    # an alias pair (same Real valueReference) that declares two different start values
    ('name="y0" valueReference="9"', 'name="y0" valueReference="0"',
     r"variable 'y0' and 'k' share the Real valueReference 0 \(aliases\) but declare different start values"),
])
def test_invalid_model_descriptions(tmp_path, old, new, match):
    from cosim.slaves.fmi2 import FMUSlave

    md = BASE_MD.replace(old, new, 1)
    assert md != BASE_MD
    with pytest.raises(FMUError, match=r"slave 's': Bad.fmu: invalid modelDescription.xml: " + match) as exc:
        FMUSlave("s", _fmu_with(tmp_path, "Bad.fmu", md))
    assert one_line(exc.value)


def test_legal_aliases_and_shared_references_across_types(tmp_path):
    """FMI 2.0: a valueReference is unique per base type except for aliases (identical values);
    the same number on variables of different base types is legal too."""
    from cosim.slaves.fmi2 import FMUSlave

    md = (BASE_MD
          .replace('name="y0" valueReference="9"', 'name="y0" valueReference="2"')  # alias of the output y
          .replace('<Real start="0" unit="K"/></ScalarVariable>\n  </ModelVariables>',
                   '<Real unit="K"/></ScalarVariable>\n  </ModelVariables>')
          .replace('name="count" valueReference="6"', 'name="count" valueReference="0"'))  # Integer 0 beside Real 0
    s = FMUSlave("s", _fmu_with(tmp_path, "Alias.fmu", md))
    assert s.variables["y0"].vr == s.variables["y"].vr == 2
    assert s.variables["count"].vr == s.variables["k"].vr == 0


def test_unknown_element_names_in_parameters(tmp_path, c_fmu):
    from cosim.slaves.fmi2 import FMUSlave

    s = FMUSlave("s", c_fmu)
    s.setup(0.0, 1.0)
    try:
        for key, match in [("v[0]", r"no variable 'v\[0\]' \(elements of v are \[1\]..\[2\], 1-based\)"),
                           ("k[1]", r"no variable 'k\[1\]' \(k is a scalar: no element index\)"),
                           ("nothing", r"no variable 'nothing'")]:
            with pytest.raises(FMUError, match=match) as exc:
                s.set_parameters({key: 1.0})
            assert one_line(exc.value)
    finally:
        s.terminate()


# ============================================================================ FMU states
def _craft(body: bytes, key: str = "k", version: int = statecodec.FORMAT_VERSION) -> bytes:
    kb = key.encode()
    head = statecodec.MAGIC + struct.pack("<HH", version, len(kb)) + kb + body
    return head + hashlib.sha256(head).digest()


@dataclasses.dataclass
class _Rec:
    a: np.ndarray
    b: bool = False


_leaf = st.one_of(
    st.none(), st.booleans(), st.integers(), st.floats(allow_nan=True), st.text(), st.binary(),
    st.builds(lambda xs: np.array(xs, dtype=float), st.lists(st.floats(allow_nan=True), max_size=5)),
    st.builds(lambda xs: np.array(xs, dtype=np.int64), st.lists(st.integers(-2**63, 2**63 - 1), max_size=5)),
    st.builds(lambda xs: np.array(xs, dtype=bool), st.lists(st.booleans(), max_size=5)),
    st.builds(lambda xs: np.array(xs, dtype=object), st.lists(st.text(), min_size=1, max_size=3)),
    st.builds(np.float64, st.floats(allow_nan=False)), st.builds(np.int32, st.integers(-2**31, 2**31 - 1)),
)
_values = st.recursive(_leaf, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.builds(tuple, st.lists(inner, max_size=4)),
    st.dictionaries(st.text(max_size=5), inner, max_size=4)), max_leaves=20)


def _same(a, b) -> bool:
    if type(a) is not type(b):
        return False
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and a.shape == b.shape and (
            all(_same(x, y) for x, y in zip(a.ravel(), b.ravel())) if a.dtype == object
            else a.tobytes() == b.tobytes())
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, dict):
        return list(a) == list(b) and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (float, np.floating)):
        return np.asarray(a).tobytes() == np.asarray(b).tobytes()  # bit for bit (NaN, -0.0)
    if dataclasses.is_dataclass(a):
        return all(_same(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a))
    return a == b


@settings(max_examples=150, deadline=None)
@given(_values)
def test_codec_round_trip_is_exact(value):
    data = statecodec.encode(value, "model:1")
    assert _same(statecodec.decode(data, "model:1"), value)
    assert statecodec.encode(statecodec.decode(data, "model:1"), "model:1") == data


def test_codec_dataclasses_only_through_the_resolver():
    rec = _Rec(np.arange(3.0), True)
    data = statecodec.encode({"r": rec}, "m")
    got = statecodec.decode(data, "m", resolve=lambda name: _Rec if name.endswith(":_Rec") else None)
    assert _same(got["r"], rec)
    with pytest.raises(statecodec.StateFormatError, match=r"dataclass .*_Rec' is not one of this model's"):
        statecodec.decode(data, "m")
    with pytest.raises(statecodec.StateFormatError, match=r"dataclass .* is not one of this model's"):
        statecodec.decode(data, "m", resolve=lambda name: os.system)  # not a dataclass: refused, not called


def test_codec_refuses_what_is_not_its_own():
    good = statecodec.encode({"x": np.arange(4.0)}, "m")
    E = statecodec.StateFormatError
    cases = {
        "pickle": pickle.dumps({"x": 1}),
        "truncated": good[:-1],
        "short": good[:10],
        "empty": b"",
        "other key": statecodec.encode({"x": 1}, "another"),
        "version": _craft(b"N", key="m", version=99),
        "unknown tag": _craft(b"Z", key="m"),
        "trailing": _craft(b"NN", key="m"),
        # an array claiming 2^40 elements: refused before any allocation
        "huge array": _craft(b"a\x03<f8\x01" + struct.pack("<Q", 2**40), key="m"),
        "huge object array": _craft(b"o\x01" + struct.pack("<Q", 2**40), key="m"),
        "huge list": _craft(b"l" + struct.pack("<I", 2**31), key="m"),
        "object dtype": _craft(b"a\x03|O8\x01" + struct.pack("<Q", 1) + bytes(8), key="m"),
        "deep": _craft(b"l\x01\x00\x00\x00" * 100 + b"N", key="m"),
        "unhashable key": _craft(b"d\x01\x00\x00\x00" + b"l\x00\x00\x00\x00" + b"N", key="m"),
    }
    for what, data in cases.items():
        with pytest.raises(E):
            statecodec.decode(data, "m")
    for i in range(len(good)):  # every single flipped byte is caught
        bad = bytearray(good)
        bad[i] ^= 0x40
        with pytest.raises(E):
            statecodec.decode(bytes(bad), "m")


def test_codec_refuses_to_write_foreign_types():
    for bad in (object(), {1, 2}, np.array([np.datetime64("2020-01-01")]), lambda: 0):
        with pytest.raises(statecodec.StateFormatError, match="not part of the state format"):
            statecodec.encode(bad, "m")


_STATE_CASES = [
    ("CoupledMass", {}, {"x_other": 0.3}),
    ("Thermal", {"n_bays": 3}, {}),
    ("Structure", {"n_bays": 3, "n_modes": 2}, {"w[1]": 0.01, "T_mean[2]": 300.0}),
    ("Attitude", {"n_bays": 3, "n_modes": 2}, {"Tc[1]": 0.1}),
    ("SlidingModeController", {}, {"euler[1]": 0.01}),
    ("PDController", {}, {"euler[1]": 0.01}),
]


def _slave_after_steps(model, structural, inputs, steps=4, h=0.05):
    from cosim.slaves.cache import fmu_for
    from cosim.slaves.fmi2 import FMUSlave

    s = FMUSlave("s", fmu_for(model, structural))
    s.setup(0.0, 10.0)
    s.exit_initialization()
    for k, v in inputs.items():
        s.writer([k])(np.array([v]))
    for n in range(steps):
        s.do_step(n * h, h)
    return s


@pytest.mark.parametrize("model, structural, inputs", _STATE_CASES, ids=[c[0] for c in _STATE_CASES])
def test_every_component_state_round_trips_through_its_fmu_bit_for_bit(model, structural, inputs):
    """fmi2SerializeFMUstate -> fmi2DeSerializeFMUstate -> fmi2SetFMUstate: the serialised bytes
    come back identical, and stepping on from the restored state gives the very same outputs."""
    from cosim.slaves.cache import structural_key
    from cosim.registry import registry

    s = _slave_after_steps(model, structural, inputs)
    try:
        outs = [n for n, v in s.variables.items() if v.causality == "output" and v.type == "Real"]
        read = s.reader(outs)
        saved = s.get_state()
        assert saved[:8] == statecodec.MAGIC
        key = statecodec.read_key(saved)
        assert key.startswith(f"{registry.model(model).name}:")
        # the host's bytes decode to the component snapshot: every port of the model is in it
        snap = statecodec.decode(saved, key, resolve=lambda name: _any_dataclass(name))["component"]
        cls = registry.model(model).load()
        assert set(snap["values"]) == set(cls(**structural_key(cls, structural)).ports)
        s.do_step(0.2, 0.05)
        s.do_step(0.25, 0.05)
        first = read()
        s.set_state(saved)
        assert s.get_state() == saved  # bit for bit
        s.do_step(0.2, 0.05)
        s.do_step(0.25, 0.05)
        assert read().tobytes() == first.tobytes()
    finally:
        s.terminate()


def _any_dataclass(name: str):
    """Test-side resolver: the class of that name among loaded modules (FMU-private names included)."""
    mod, _, qual = name.partition(":")
    for mname, m in list(sys.modules.items()):
        if mname.endswith("." + mod.partition(".")[2]) and hasattr(m, qual):
            return getattr(m, qual)
    return None


def test_crafted_pickle_state_is_rejected_and_runs_nothing(tmp_path):
    marker = tmp_path / "pwned"

    class Evil:
        def __reduce__(self):
            return (open, (str(marker), "w"))

    payload = pickle.dumps({"component": Evil()})
    s = _slave_after_steps("CoupledMass", {}, {"x_other": 0.1}, steps=1)
    try:
        with pytest.raises(FMUError, match=r"slave 's': fmi2SetFMUstate failed: .*FMU state rejected: "
                                           r"fmi2DeSerializeFMUstate: not an FMU state of this format") as exc:
            s.set_state(payload)
        assert one_line(exc.value)
        assert not marker.exists()
        with pytest.raises(SlaveStepError, match=r"cannot step after an earlier error: .*FMU state rejected"):
            s.do_step(0.05, 0.05)  # the host is told again: it cannot go on believing it restored
    finally:
        s.terminate()


@pytest.mark.parametrize("damage", ["truncated", "flipped", "other model", "empty", "wrong ports"])
def test_damaged_or_foreign_states_are_rejected(damage):
    s = _slave_after_steps("CoupledMass", {}, {"x_other": 0.1}, steps=1)
    try:
        good = s.get_state()
        if damage == "truncated":
            bad, match = good[:len(good) // 2], "checksum mismatch"
        elif damage == "flipped":
            b = bytearray(good)
            b[len(b) // 2] ^= 0x01
            bad, match = bytes(b), "checksum mismatch"
        elif damage == "other model":
            bad, match = statecodec.encode({"component": {}}, "Attitude:0:0"), "belongs to another model"
        elif damage == "empty":
            bad, match = b"", "too short"
        else:  # the right key, a well-formed layout, but not this model's ports
            snap = statecodec.decode(good, statecodec.read_key(good))
            snap["component"]["values"]["extra"] = 1.0
            bad, match = statecodec.encode(snap, statecodec.read_key(good)), "not this model's ports"
        before = s.reader(["x"])()
        with pytest.raises(FMUError, match=match) as exc:
            s.set_state(bad)
        assert one_line(exc.value)
        assert s.reader(["x"])().tobytes() == before.tobytes()  # the current state is kept
    finally:
        s.terminate()


# ============================================================================ FMU cache
@pytest.fixture()
def cache(tmp_path, monkeypatch) -> Path:
    d = tmp_path / "cache"
    monkeypatch.setenv("COSIM_FMU_CACHE", str(d))
    return d


def test_empty_cache_variable_is_refused_and_builds_nothing_here(tmp_path, monkeypatch):
    from cosim.slaves.cache import fmu_for

    monkeypatch.setenv("COSIM_FMU_CACHE", "")
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ComponentError, match=r"COSIM_FMU_CACHE is set but empty") as exc:
        fmu_for("CoupledMass")
    assert one_line(exc.value)
    assert list(tmp_path.iterdir()) == []


def test_cache_that_is_a_file_or_cannot_be_created(tmp_path, monkeypatch):
    from cosim.slaves.cache import fmu_for

    f = tmp_path / "file"
    f.write_text("x")
    monkeypatch.setenv("COSIM_FMU_CACHE", str(f))
    with pytest.raises(ComponentError, match=r"FMU cache .*file is not a folder") as exc:
        fmu_for("CoupledMass")
    assert one_line(exc.value)
    monkeypatch.setenv("COSIM_FMU_CACHE", str(f / "below"))
    with pytest.raises(ComponentError, match=r"FMU cache .*file is not a folder|cannot create"):
        fmu_for("CoupledMass")
    monkeypatch.setenv("COSIM_FMU_CACHE", "/proc/cosim-cache-test")  # read-only even for root
    with pytest.raises(ComponentError, match=r"FMU cache /proc/cosim-cache-test: cannot create") as exc:
        fmu_for("CoupledMass")
    assert one_line(exc.value)


def test_full_cache_disk_is_one_line_and_leaves_no_partial_entry(cache, monkeypatch):
    import fmus.adapter
    from cosim.slaves.cache import fmu_for

    def full(cls, out_dir, *a, fmu_name=None, **kw):
        (Path(out_dir) / fmu_name).write_bytes(b"PK partial")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(fmus.adapter, "build_fmu", full)
    with pytest.raises(ComponentError, match=r"FMU cache .*: cannot write CoupledMass_\w+\.fmu: the disk is full"):
        fmu_for("CoupledMass")
    assert [p.name for p in cache.rglob("*") if p.is_file() and p.name != ".lock"] == []


def test_built_fmu_without_binaries_is_not_cached(cache, monkeypatch):
    import fmus.adapter
    from cosim.slaves.cache import fmu_for

    class NoBinaries:
        @staticmethod
        def build_FMU(script, dest, **kw):
            with zipfile.ZipFile(dest, "w") as z:
                z.writestr("modelDescription.xml", "<fmiModelDescription/>")

    monkeypatch.setattr(fmus.adapter, "pythonfmu_builder", lambda: NoBinaries)
    with pytest.raises(ComponentError, match=r"CoupledMass: the FMU pythonfmu built has no "
                                             r"binaries/linux64/CoupledMass.so") as exc:
        fmu_for("CoupledMass")
    assert one_line(exc.value)
    assert [p for p in cache.rglob("*.fmu")] == []


@pytest.mark.parametrize("damage", ["truncate", "flip", "no hash"])
def test_broken_cache_entry_is_rebuilt_with_a_notice(cache, capsys, damage):
    from cosim.slaves.cache import fmu_for, verify_entry

    p = fmu_for("CoupledMass")
    digest = p.with_name(p.name + ".sha256")
    assert digest.read_text().split()[0] == hashlib.sha256(p.read_bytes()).hexdigest()
    assert [q.name for q in p.parent.iterdir() if q.name.startswith(".") and q.name != ".lock"] == []  # no temporary
    good = p.read_bytes()
    if damage == "truncate":
        p.write_bytes(good[:len(good) // 2])
    elif damage == "flip":
        b = bytearray(good)
        b[len(b) // 2] ^= 0xFF
        p.write_bytes(bytes(b))
    else:
        digest.unlink()
    capsys.readouterr()
    again = fmu_for("CoupledMass")
    err = capsys.readouterr().err
    assert again == p and f"cached FMU {p} is unusable" in err and "rebuilding it" in err
    assert len(err.strip().splitlines()) == 1
    assert verify_entry(p) is None and zipfile.ZipFile(p).testzip() is None


def test_build_after_loading_a_pythonfmu_fmu_has_binaries(tmp_path, monkeypatch):
    """The FMU's private pythonfmu copy (no binaries) is on sys.path and imported first:
    a later build still uses the installed pythonfmu. In a child process (fmpy loads the FMU)."""
    from cosim.slaves.cache import fmu_for

    monkeypatch.setenv("COSIM_FMU_CACHE", str(tmp_path / "a"))
    first = fmu_for("CoupledMass")  # built here; the child only loads it
    code = f"""
import os, sys
first = {str(first)!r}
from cosim.slaves.cache import fmu_for
assert "pythonfmu" not in sys.modules
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
md = read_model_description(first)
f = FMU2Slave(guid=md.guid, unzipDirectory=extract(first), modelIdentifier="CoupledMass", instanceName="i")
f.instantiate()
import pythonfmu
assert "resources" in pythonfmu.__file__, pythonfmu.__file__  # the FMU's private copy came first
os.environ["COSIM_FMU_CACHE"] = {str(tmp_path / 'b')!r}
second = fmu_for("CoupledMass")
import zipfile
print(sorted(n for n in zipfile.ZipFile(second).namelist() if n.startswith("binaries/")))
sys.stdout.flush()
os._exit(0)
"""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=TIMEOUT)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "binaries/linux64/CoupledMass.so" in r.stdout


# ============================================================================ structural parameters
@pytest.mark.parametrize("model", ["Structure", "Thermal"])
@pytest.mark.parametrize("value, match", [
    ("16", r"n_bays = the text '16': expected an integer"),
    (16.0, r"n_bays = 16.0 \(float\): expected an integer"),
    ("abc", r"n_bays = the text 'abc': expected an integer"),
    (True, r"n_bays = True \(bool\): expected an integer"),
    (None, r"n_bays = None \(NoneType\): expected an integer"),
    (10**7, r"n_bays = 10000000: expected an integer >= 3 and <= 256"),
])
def test_structural_n_bays_is_strict(model, value, match):
    from cosim.registry import registry

    cls = registry.model(model).load()
    with pytest.raises(ParameterError, match=match) as exc:
        cls(n_bays=value)
    assert one_line(exc.value)


def test_structure_size_bounds():
    from components.structure.component import StructureModal

    for kw, match in [({"elements_per_beam": 10**6}, r"elements_per_beam = 1000000: expected an integer >= 1 and <= 32"),
                      ({"n_bays": 200, "elements_per_beam": 8}, r"too large a model .* about 0.7 GB"),
                      ({"n_modes": 10**9}, r"n_modes = 1000000000: expected at most 180"),
                      ({"n_modes": 0}, r"n_modes = 0: expected at most 180 .* and at least 1")]:
        with pytest.raises(ParameterError, match=match) as exc:
            StructureModal(**kw)  # refused before any port is sized by it
        assert one_line(exc.value)


@settings(max_examples=50, deadline=None)
@given(st.integers(3, 256))
def test_equal_structural_values_share_one_cache_key(n):
    from components.structure.component import StructureModal
    from cosim.slaves.cache import structural_key

    keys = {json.dumps(structural_key(StructureModal, s), sort_keys=True)
            for s in ({"n_bays": n}, {"n_bays": np.int64(n)}, {"n_bays": np.int32(n), "n_modes": 3})}
    assert len(keys) == 1
    if n == 16:
        assert json.dumps(structural_key(StructureModal, {}), sort_keys=True) in keys


def test_structural_element_names_are_refused():
    from components.structure.component import StructureModal
    from cosim.slaves.cache import structural_key

    with pytest.raises(ComponentError, match=r"'n_bays\[1\]' is not a structural parameter.*set whole"):
        structural_key(StructureModal, {"n_bays[1]": 16})


@pytest.mark.parametrize("key, match", [
    ("hub_inertia[0]", r"b.hub_inertia\[0\]: element \[0\] out of range; hub_inertia has elements \[1\]..\[9\]"),
    ("hub_inertia[10]", r"b.hub_inertia\[10\]: element \[10\] out of range"),
    ("hub_mass[1]", r"b.hub_mass\[1\]: hub_mass is a scalar"),
])
def test_parameter_elements_are_one_based_and_checked(key, match):
    from components.structure.component import StructureModal
    from cosim.slaves.inprocess import InProcessSlave

    c = StructureModal(n_bays=3, n_modes=2)
    before = c.get("hub_inertia").copy()
    with pytest.raises(PortError, match=match) as exc:
        InProcessSlave("b", c).set_parameters({key: 5.0})
    assert one_line(exc.value)
    assert np.array_equal(c.get("hub_inertia"), before)  # element 9 (index -1) untouched
    InProcessSlave("b", c).set_parameters({"hub_inertia[9]": before[8] * 2})
    assert c.get("hub_inertia")[8] == before[8] * 2 and np.array_equal(c.get("hub_inertia")[:8], before[:8])


@pytest.mark.parametrize("master, params, match", [
    ("inprocess", 'n_bays = "16"', r"n_bays = the text '16': expected an integer"),
    ("fmu", "n_bays = 16.0", r"n_bays = 16.0 \(float\): expected an integer"),
    ("inprocess", '"hub_inertia[0]" = 1.0', r"hub_inertia\[0\]: element \[0\] out of range"),
    ("fmu", '"hub_inertia[0]" = 1.0', r"no variable 'hub_inertia\[0\]' \(elements of hub_inertia are \[1\]..\[9\]"),
    ("inprocess", '"hub_mass[1]" = 1.0', r"hub_mass\[1\]: hub_mass is a scalar"),
    ("fmu", '"hub_mass[1]" = 1.0', r"no variable 'hub_mass\[1\]' \(hub_mass is a scalar"),
    ("fmu", "n_bays = 100000", r"n_bays = 100000: expected an integer >= 3 and <= 256"),
])
def test_structural_and_element_parameters_through_the_cli(tmp_path, master, params, match):
    import re

    p = tmp_path / "s.toml"
    extra = "" if "n_bays" in params else "n_bays = 3, n_modes = 2, "
    p.write_text(f'[system]\nstop_time = 0.1\nmacro_step = 0.05\n[components.s]\nmodel = "Structure"\n'
                 f'parameters = {{ {extra}{params} }}\n')
    r = subprocess.run([sys.executable, "-m", "cosim", "run", str(p), "--master", master, "--quiet"],
                       env=dict(os.environ, PYTHONPATH=str(ROOT)), capture_output=True, text=True,
                       timeout=TIMEOUT, cwd=tmp_path)
    assert r.returncode == 2, r.stderr[-1500:]
    assert len(r.stderr.strip().splitlines()) == 1 and re.search(match, r.stderr), r.stderr


@pytest.mark.parametrize("argv, match", [
    (["--height", "1e-300"], r"--height = 1e-300: expected a length in \[0.05, 10000\] m"),
    (["--bay-width", "1e300"], r"--bay-width = 1e\+300: expected a length in"),
    (["--height", "0.05", "--bay-width", "9000"], r"--height / --bay-width = .*: expected a ratio in"),
    (["--bays", "100000"], r"--bays = 100000: expected an integer >= 3 and <= 256"),
    (["--bays", "200", "--elements-per-beam", "8"], r"too large a model"),
    (["--spacecraft", "--height", "1e-300"], r"--height = 1e-300"),
])
def test_modal_cli_degenerate_geometry(argv, match):
    import re

    r = subprocess.run([sys.executable, "-m", "cosim", "modal", *argv, "--json"],
                       env=dict(os.environ, PYTHONPATH=str(ROOT)), capture_output=True, text=True, timeout=TIMEOUT)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr[-1500:]
    assert len(r.stderr.strip().splitlines()) == 1 and re.search(match, r.stderr), r.stderr


@pytest.mark.parametrize("kw", [{"height": 1e-300}, {"bay_width": 1e300}, {"r_outer": 1e-200, "r_inner": 1e-201}])
def test_structure_component_degenerate_geometry(kw):
    from components.structure.component import StructureModal

    with np.errstate(all="ignore"), pytest.raises(ParameterError, match=r"modal analysis failed .*degenerate") as e:
        StructureModal(n_bays=3, n_modes=2, **kw).initialize(0.0)
    assert one_line(e.value)


def test_errors_are_cosim_errors():
    assert issubclass(FMUError, CosimError) and issubclass(statecodec.StateFormatError, ValueError)


# ============================================================================ through the CLI
def _cli(args: list[str], cwd: Path, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cosim", *args], env=dict(os.environ, PYTHONPATH=str(ROOT), **env),
                          capture_output=True, text=True, timeout=TIMEOUT, cwd=cwd)


@pytest.mark.parametrize("case", ["identifier", "entry", "description"])
def test_hostile_fmus_in_a_system_exit_2_with_one_line(tmp_path, lag_binary, case):
    if case == "identifier":
        fmu = _fmu_with(tmp_path, "Evil.fmu", BASE_MD.replace('modelIdentifier="lag"', 'modelIdentifier="../lag"'),
                        binary=lag_binary)
        match = "modelIdentifier '../lag' is not a C identifier"
    elif case == "entry":
        fmu = _fmu_with(tmp_path, "Evil.fmu", infos=[(zipfile.ZipInfo("../escaped.txt"), b"x")], binary=lag_binary)
        match = "archive entry '../escaped.txt' contains '..'"
    else:
        fmu = _fmu_with(tmp_path, "Evil.fmu", BASE_MD.replace('name="u" valueReference="1"',
                                                              'name="u" valueReference="4294967296"'), binary=lag_binary)
        match = "valueReference '4294967296' is not an integer"
    toml = tmp_path / "s.toml"
    toml.write_text(f'[system]\nstop_time = 0.1\nmacro_step = 0.05\n[components.e]\nfmu = "{fmu}"\n')
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    r = _cli(["run", str(toml), "--quiet", "--csv", str(tmp_path / "out.csv")], tmp_path, TMPDIR=str(tmp))
    assert r.returncode == 2, r.stderr[-1500:]
    assert len(r.stderr.strip().splitlines()) == 1 and match in r.stderr and "Evil.fmu" in r.stderr, r.stderr
    assert list(tmp.iterdir()) == [] and not (tmp_path / "escaped.txt").exists()


def test_empty_cache_variable_through_the_cli(tmp_path):
    r = _cli(["run", str(ROOT / "examples" / "oscillator.toml"), "--master", "fmu", "--quiet",
              "--stop-time", "0.01"], tmp_path, COSIM_FMU_CACHE="")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr[-1500:]
    assert "COSIM_FMU_CACHE is set but empty" in r.stderr
    assert list(tmp_path.iterdir()) == []  # nothing built into the current folder


def test_concurrent_builders_leave_one_verified_entry(tmp_path):
    """Three processes ask for the same missing entry at once: one builds, all get an intact FMU."""
    code = "from cosim.slaves.cache import fmu_for, verify_entry; p = fmu_for('CoupledMass'); " \
           "assert verify_entry(p) is None; print(p)"
    env = dict(os.environ, PYTHONPATH=str(ROOT), COSIM_FMU_CACHE=str(tmp_path / "c"))
    procs = [subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True) for _ in range(3)]
    outs = []
    for pr in procs:
        out, err = pr.communicate(timeout=TIMEOUT)
        assert pr.returncode == 0, err[-1500:]
        assert "unusable" not in err
        outs.append(out.strip())
    assert len(set(outs)) == 1
    entry = Path(outs[0])
    # the archive, its recorded SHA-256 and the record of its full check: no temporary left
    assert sorted(q.name for q in entry.parent.iterdir()) == [".lock", entry.name, entry.name + ".sha256",
                                                              entry.name + ".verified"]


def test_entity_expansion_bomb_in_the_model_description(tmp_path):
    """A 'billion laughs' modelDescription.xml: refused by the XML parser's amplification limit."""
    from cosim.slaves.fmi2 import FMUSlave

    ents = '<!DOCTYPE m [<!ENTITY l0 "lollollollollollollollollollol">' + "".join(
        f'<!ENTITY l{i} "{("&l%d;" % (i - 1)) * 10}">' for i in range(1, 10)) + "]>"
    md = BASE_MD.replace('encoding="UTF-8"?>', 'encoding="UTF-8"?>' + ents, 1).replace(
        'description="First-order lag written in C (test FMU)"', 'description="&l9;"')
    with pytest.raises(FMUError, match=r"slave 's': Lol.fmu: invalid modelDescription.xml: not well-formed XML") as e:
        FMUSlave("s", _fmu_with(tmp_path, "Lol.fmu", md))
    assert one_line(e.value)
