"""cosim.util.zipsafe: the zip rules FMU and SSP archives share, with the caller's limits and wording."""

from __future__ import annotations

import io
import zipfile

import pytest

from cosim.util.zipsafe import RULES, ZipGuard, entry_fault


class Refused(Exception):
    pass


#: Messages of the checks that need no limit.
WORDS = {kind: kind + " {name!r}" for kind in RULES} | {
    "duplicate": "twice {name!r}", "too_big": "big {name!r} {size} > {limit}", "declared": "declared {name!r} {size}",
    "leaves": "leaves {name!r}"}
TOTAL = {"total": "{prefix}: total {total} > {limit}"}
RATIO = {"ratio": "ratio {name!r} {ratio:.0f} > {limit}"}


def _info(name: str, mode: int = 0o100644, flags: int = 0) -> zipfile.ZipInfo:
    info = zipfile.ZipInfo(name)
    info.external_attr = mode << 16
    info.flag_bits |= flags
    return info


def _zip(entries: list[tuple[str, bytes]], compress: int = zipfile.ZIP_DEFLATED) -> zipfile.ZipFile:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compress) as z:
        for name, data in entries:
            z.writestr(name, data)
    return zipfile.ZipFile(io.BytesIO(buf.getvalue()))


@pytest.mark.parametrize("info, rule", [
    (_info("a\\b"), "backslash"), (_info("/etc/x"), "absolute"), (_info("C:x"), "drive"),
    (_info("a/../../x"), "dotdot"), (_info("l", 0o120777), "symlink"), (_info("p", 0o010644), "special"),
    (_info("s", flags=0x1), "encrypted"), (_info("ok/x.bin"), None), (_info("ok/"), None)])
def test_each_rule(info, rule):
    assert entry_fault(info) == rule
    if rule is not None:
        assert entry_fault(info, [rule]) == rule and entry_fault(info, []) is None  # only the rules given


def test_first_rule_in_order_whatever_the_order_given():
    info = _info("C:\\..\\x")  # backslash, drive and '..' at once
    assert entry_fault(info, ["dotdot", "drive", "backslash"]) == "backslash"
    assert entry_fault(info, ["dotdot", "drive"]) == "drive"


@pytest.mark.filterwarnings("ignore:Duplicate name")
def test_only_the_worded_checks_are_made():
    z = _zip([("../x", b"3"), ("a", b"1"), ("a", b"2")])
    assert set(ZipGuard(Refused, {}).check(z.infolist())) == {"a", "../x"}
    with pytest.raises(Refused, match=r"^twice 'a'$"):
        ZipGuard(Refused, {"duplicate": WORDS["duplicate"]}).check(z.infolist())
    with pytest.raises(Refused, match=r"^dotdot '\.\./x'$"):
        ZipGuard(Refused, WORDS).check(z.infolist())


def test_a_limit_needs_its_message_and_a_message_its_limit():
    with pytest.raises(ValueError, match="max_total"):
        ZipGuard(Refused, {}, max_total=10)
    with pytest.raises(ValueError, match="needs max_ratio"):
        ZipGuard(Refused, {"ratio": "r"})
    with pytest.raises(ValueError, match="needs max_total"):
        ZipGuard(Refused, {"written": "w"})
    with pytest.raises(ValueError, match="unknown checks"):
        ZipGuard(Refused, {"dotdots": "d"})


def test_sizes_per_entry_or_for_the_whole_archive():
    zeros = [("z1", bytes(3 << 20)), ("z2", bytes(3 << 20)), ("../x", b"")]
    z = _zip(zeros)
    per_entry = ZipGuard(Refused, WORDS | TOTAL, prefix="P", max_total=4 << 20, per_entry=True)
    with pytest.raises(Refused, match=r"^P: total 6291456 > 4194304$"):  # before the bad name after it
        per_entry.check(z.infolist())
    whole = ZipGuard(Refused, WORDS | TOTAL, prefix="P", max_total=4 << 20)
    with pytest.raises(Refused, match=r"^dotdot"):  # every name first
        whole.check(z.infolist())
    z = _zip(zeros[:2])
    with pytest.raises(Refused, match=r"^P: total 6291456 > 4194304$"):
        whole.check(z.infolist())
    with pytest.raises(Refused, match=r"^ratio 'z1' \d+ > 200$"):
        ZipGuard(Refused, WORDS | RATIO, max_ratio=200, per_entry=True).check(z.infolist())
    with pytest.raises(Refused, match=r"^ratio '' \d+ > 200$"):
        ZipGuard(Refused, WORDS | RATIO, max_ratio=200).check(z.infolist(), packed=20_000)
    ZipGuard(Refused, WORDS | RATIO, max_ratio=200).check(z.infolist(), packed=1 << 20)  # 6x: fine


def test_bounded_read_copy_and_extraction(tmp_path):
    z = _zip([("d/", b""), ("d/a.txt", b"hello"), ("b.bin", bytes(100))])
    written = {"written": "written > {limit}"}
    guard = ZipGuard(Refused, WORDS | TOTAL | written, max_total=104)
    assert guard.read(z, z.getinfo("d/a.txt"), 5) == b"hello"
    with pytest.raises(Refused, match=r"^big 'd/a.txt' 5 > 4$"):
        guard.read(z, z.getinfo("d/a.txt"), 4)
    chunks: list[bytes] = []
    assert guard.copy(z, z.getinfo("b.bin"), chunks.append) == 100 and b"".join(chunks) == bytes(100)
    with pytest.raises(Refused, match=r"^written > 104$"):  # 5 + 100 bytes written
        guard.extract(z, z.infolist(), tmp_path / "out")
    (tmp_path / "ok").mkdir()
    ZipGuard(Refused, WORDS | TOTAL | written, max_total=105).extract(z, z.infolist(), tmp_path / "ok")
    assert (tmp_path / "ok" / "d" / "a.txt").read_bytes() == b"hello"
    with pytest.raises(ValueError, match="'leaves' has no message"):
        ZipGuard(Refused, {}).extract(z, z.infolist(), tmp_path / "ok")
