"""Zip archives from anywhere, read safely: the rules FMUs and SSP archives share.

An ``.fmu``, an ``.ssp`` and an FMU inside an ``.ssp`` are read the same way: their directory
passes :meth:`ZipGuard.check` before anything is unpacked, and their members are read only
through the guard's bounded reads (:meth:`ZipGuard.read`, :meth:`ZipGuard.copy`) or its bounded
extraction into a folder (:meth:`ZipGuard.extract`). The rules are the same for every archive;
what differs between the callers is given to the guard: the error class it raises, the prefix
naming the archive, the limits, and the words of each refusal (one line each).

A check is made only where the guard has a message for it (the key of ``messages``), so a
caller picks its rules by wording them. The checks, by key:

Entry names and modes (:data:`RULES`, checked in this order, the first broken one is refused)
    ``nul`` (a NUL character), ``backslash``, ``absolute`` (a leading ``/``), ``drive``
    (``C:``), ``dotdot`` (a ``..`` part), ``symlink`` (a symbolic link), ``special`` (a mode
    that is neither a regular file nor a folder), ``encrypted``.
The directory
    ``entries`` (more than ``max_entries`` entries), ``duplicate`` (a file name twice), ``total``
    (more than ``max_total`` bytes unpacked), ``ratio`` (a zip bomb: more than ``ratio_floor``
    bytes that unpack to more than ``max_ratio`` times their packed size).
Reading and extracting
    ``too_big`` (a member over the limit of a read), ``declared`` (a member yields more bytes
    than it declares), ``leaves`` (an extracted path resolves outside the folder), ``written``
    (an extraction writes more than ``max_total`` bytes: the sizes in the directory lied).

Messages are :meth:`str.format` templates; every one gets ``prefix`` and ``archive`` (the
guard's), the others what their check knows: ``name`` (the entry), ``count``, ``limit``,
``total`` and ``packed`` (unpacked and packed bytes), ``ratio``, ``size`` (a member's declared
size). Errors of the zip file itself (a damaged member, a failed write) propagate as they are,
for the caller to word.
"""

from __future__ import annotations

import io
import os
import re
import stat
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO, Callable, Collection, Iterator, Mapping, NoReturn, Sequence

__all__ = ["RULES", "KINDS", "RATIO_FLOOR", "CHUNK", "entry_fault", "ZipGuard"]

#: The rules on one entry's name and mode, in the order they are checked.
RULES = ("nul", "backslash", "absolute", "drive", "dotdot", "symlink", "special", "encrypted")
#: Every check a guard can make (the keys its ``messages`` may have).
KINDS = RULES + ("entries", "duplicate", "total", "ratio", "too_big", "declared", "leaves", "written")
#: Ratios are checked only above this unpacked size (small text files compress very well).
RATIO_FLOOR = 1 << 20
#: Bytes read from a member at a time.
CHUNK = 1 << 20
_LIMIT_OF = {"entries": "max_entries", "total": "max_total", "ratio": "max_ratio", "written": "max_total"}


def _broken(info: zipfile.ZipInfo) -> Iterator[tuple[str, bool]]:
    """``(rule, broken)`` for each of :data:`RULES`, in order (lazily: the first broken one ends a check)."""
    name = info.filename
    mode = info.external_attr >> 16
    yield "nul", "\x00" in name
    yield "backslash", "\\" in name
    yield "absolute", name.startswith("/")
    yield "drive", re.match(r"[A-Za-z]:", name) is not None
    yield "dotdot", any(part == ".." for part in name.split("/"))
    yield "symlink", stat.S_ISLNK(mode)
    yield "special", bool(mode and not (stat.S_ISREG(mode) or stat.S_ISDIR(mode)) and stat.S_IFMT(mode))
    yield "encrypted", bool(info.flag_bits & 0x1)


def entry_fault(info: zipfile.ZipInfo, rules: Collection[str] = RULES) -> str | None:
    """The first of ``rules`` an archive entry breaks, or None if it breaks none.

    Parameters
    ----------
    info : zipfile.ZipInfo
        The entry, as the archive's directory lists it.
    rules : collection of str
        The rules to check (names from :data:`RULES`); they are checked in the order of
        :data:`RULES`, whatever the order here.

    Returns
    -------
    str or None
        The name of the rule broken.
    """
    for rule, broken in _broken(info):
        if broken and rule in rules:
            return rule
    return None


@dataclass(frozen=True, eq=False)
class ZipGuard:
    """The rules and limits one archive is read under, and how each refusal is worded.

    Parameters
    ----------
    error : callable
        Makes the exception raised for a refusal from its one-line message (an error class).
    messages : mapping of str to str
        The checks made (keys from :data:`KINDS`) and their messages (``str.format`` templates).
    prefix, archive : str
        Given to every message: what names the archive (a slave, an SSP file) and the archive's
        file name, where the message wants it.
    max_entries : int, optional
        Most entries in the directory (check ``entries``).
    max_total : int, optional
        Most bytes unpacked in all (checks ``total`` and ``written``).
    max_ratio : float, optional
        Largest ratio of unpacked to packed size above ``ratio_floor`` (check ``ratio``).
    per_entry : bool
        Sizes are checked entry by entry, in the directory's order: the running total, and each
        entry's ratio to its compressed size. Otherwise for the whole archive, once every name
        has passed: the total, and its ratio to the size of the archive file.
    ratio_floor : int
        Unpacked sizes up to this are not checked for their ratio.
    """

    error: Callable[[str], BaseException]
    messages: Mapping[str, str]
    prefix: str = ""
    archive: str = ""
    max_entries: int | None = None
    max_total: int | None = None
    max_ratio: float | None = None
    per_entry: bool = False
    ratio_floor: int = RATIO_FLOOR

    def __post_init__(self) -> None:
        unknown = sorted(set(self.messages) - set(KINDS))
        if unknown:
            raise ValueError(f"ZipGuard: unknown checks {unknown}; the checks are {', '.join(KINDS)}")
        for kind, limit in _LIMIT_OF.items():
            if kind in self.messages and getattr(self, limit) is None:
                raise ValueError(f"ZipGuard: check {kind!r} needs {limit}")
        for kind in ("entries", "total", "ratio"):
            if getattr(self, _LIMIT_OF[kind]) is not None and kind not in self.messages:
                raise ValueError(f"ZipGuard: {_LIMIT_OF[kind]} is given but check {kind!r} has no message")

    def refuse(self, kind: str, **facts: Any) -> NoReturn:
        """Raise the guard's error with the message of ``kind``.

        Parameters
        ----------
        kind : str
            The check that failed (a key of ``messages``).
        **facts
            The values its message names (``prefix`` and ``archive`` are added).

        Raises
        ------
        Exception
            Always: ``error(message)``.
        """
        raise self.error(self.messages[kind].format(prefix=self.prefix, archive=self.archive, **facts))

    def check(self, infos: Sequence[zipfile.ZipInfo], packed: int = 0) -> dict[str, zipfile.ZipInfo]:
        """Check an archive's directory; refuse it at the first entry or limit that fails.

        Parameters
        ----------
        infos : sequence of zipfile.ZipInfo
            The directory (``ZipFile.infolist()``), in its order.
        packed : int
            Size of the archive file, for the whole-archive ratio (without ``per_entry``).

        Returns
        -------
        dict
            The file entries (folders left out) by name.
        """
        if "entries" in self.messages and len(infos) > self.max_entries:
            self.refuse("entries", count=len(infos), limit=self.max_entries)
        rules = [r for r in RULES if r in self.messages]
        files: dict[str, zipfile.ZipInfo] = {}
        total = 0
        for info in infos:
            name = info.filename
            fault = entry_fault(info, rules)
            if fault:
                self.refuse(fault, name=name)
            total += info.file_size
            if self.per_entry:
                self._check_total(total)
                self._check_ratio(info.file_size, info.compress_size, name)
            if "duplicate" in self.messages and name in files:
                self.refuse("duplicate", name=name)
            if not name.endswith("/"):
                files[name] = info
        if not self.per_entry:
            self._check_total(total)
            self._check_ratio(total, packed, "")
        return files

    def _check_total(self, total: int) -> None:
        if "total" in self.messages and total > self.max_total:
            self.refuse("total", total=total, limit=self.max_total)

    def _check_ratio(self, unpacked: int, packed: int, name: str) -> None:
        if "ratio" in self.messages and unpacked > self.ratio_floor and unpacked > self.max_ratio * max(packed, 1):
            self.refuse("ratio", name=name, total=unpacked, packed=packed, ratio=unpacked / max(packed, 1),
                        limit=self.max_ratio)

    def check_size(self, info: zipfile.ZipInfo, limit: int) -> None:
        """Refuse a member that declares more than ``limit`` bytes (check ``too_big``).

        Parameters
        ----------
        info : zipfile.ZipInfo
            The member.
        limit : int
            Most bytes it may have.
        """
        if info.file_size > limit:
            self.refuse("too_big", name=info.filename, size=info.file_size, limit=limit)

    def read(self, zf: zipfile.ZipFile, info: zipfile.ZipInfo, limit: int) -> bytes:
        """A member's bytes, read only if it declares at most ``limit`` of them.

        Parameters
        ----------
        zf : zipfile.ZipFile
            The open archive.
        info : zipfile.ZipInfo
            The member (from :meth:`check`).
        limit : int
            Most bytes read.

        Returns
        -------
        bytes
            Its content.
        """
        self.check_size(info, limit)
        buf = io.BytesIO()
        self.copy(zf, info, buf.write)
        return buf.getvalue()

    def copy(self, zf: zipfile.ZipFile, info: zipfile.ZipInfo, sink: Callable[[bytes], Any]) -> int:
        """Pass a member's bytes to ``sink`` in chunks of :data:`CHUNK`.

        Parameters
        ----------
        zf : zipfile.ZipFile
            The open archive.
        info : zipfile.ZipInfo
            The member.
        sink : callable
            Called with each chunk (``file.write``, a hash's ``update``, ...).

        Returns
        -------
        int
            The number of bytes passed.
        """
        with zf.open(info) as src:
            return self._pump(src, info, sink, 0)

    def _pump(self, src: BinaryIO, info: zipfile.ZipInfo, sink: Callable[[bytes], Any], spent: int) -> int:
        """Copy ``src`` into ``sink``; ``spent``: bytes an extraction wrote before (returned with these)."""
        n = 0
        while True:
            chunk = src.read(CHUNK)
            if not chunk:
                break
            n += len(chunk)
            if "declared" in self.messages and n > info.file_size:
                self.refuse("declared", name=info.filename, size=info.file_size)
            if "written" in self.messages and spent + n > self.max_total:
                self.refuse("written", limit=self.max_total)
            sink(chunk)
        return spent + n

    def extract(self, zf: zipfile.ZipFile, infos: Sequence[zipfile.ZipInfo], folder: str | Path) -> None:
        """Unpack ``infos`` into ``folder`` (it exists), bounded as the checks say.

        Every path is checked to resolve inside the folder (check ``leaves``, which needs a
        message). Files keep their executable bit (as mode 755). On a refusal or error, what was
        written stays: the caller removes the folder.

        Parameters
        ----------
        zf : zipfile.ZipFile
            The open archive.
        infos : sequence of zipfile.ZipInfo
            Its entries, after :meth:`check`.
        folder : path
            Where they go.
        """
        if "leaves" not in self.messages:
            raise ValueError("ZipGuard.extract: check 'leaves' has no message")
        root = Path(folder).resolve()
        written = 0
        for info in infos:
            target = (root / info.filename).resolve()
            if root != target and root not in target.parents:  # belt and braces after the name rules
                self.refuse("leaves", name=info.filename)
            if info.is_dir():
                target.mkdir(parents=True, exist_ok=True)
                continue
            target.parent.mkdir(parents=True, exist_ok=True)
            with zf.open(info) as src, open(target, "wb") as dst:
                written = self._pump(src, info, dst.write, written)
            if (info.external_attr >> 16) & 0o111:
                os.chmod(target, 0o755)
