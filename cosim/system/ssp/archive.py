"""Opening an ``.ssp`` archive safely: its entries checked, its SSD and SSV files read with a
bound, its FMUs checked as archives themselves and extracted into the content-addressed cache.

The rules are those of :mod:`cosim.util.zipsafe` (shared with FMU extraction), with the limits
below and this module's wording: no ``..``, absolute, backslash, symbolic-link or encrypted
entries, no entry twice, at most :data:`MAX_ENTRIES` entries and :data:`MAX_TOTAL_BYTES`
unpacked, no entry over 1 MiB that expands more than :data:`MAX_RATIO` times, no SSD, SSV, SSM
or SSB over :data:`MAX_XML_BYTES`.

FMUs taken out of an archive are stored by content hash under ``$COSIM_FMU_CACHE/ssp/``
(written to a temporary name, then renamed: a failure leaves nothing behind), so nothing is
extracted twice and no temporary folder outlives a run.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import posixpath
import re
import threading
import zipfile
from pathlib import Path
from typing import Any, Callable, Iterator, NoReturn
from urllib.parse import unquote, urlsplit

from cosim.system.ssp.schema import SSD_NAME, SSPError, parse_xml
from cosim.util.zipsafe import ZipGuard

__all__ = ["MAX_ENTRIES", "MAX_TOTAL_BYTES", "MAX_RATIO", "MAX_XML_BYTES", "SSPArchive", "open_archive",
           "check_entries", "read_entry", "extract_fmu", "ssd_text", "archive_path"]

#: Bounds on an archive: entries, total uncompressed bytes, compression ratio of an entry over
#: 1 MiB, size of one SSD, SSV, SSM or SSB file.
MAX_ENTRIES = 10_000
MAX_TOTAL_BYTES = 2 << 30
MAX_RATIO = 200
MAX_XML_BYTES = 64 << 20

_PATH = "{prefix}: entry {name!r} has an absolute or backslash path; refused"
#: The refusals, worded for an SSP archive (and an FMU inside one).
_MESSAGES = {
    "entries": "{prefix}: {count} entries, more than the {limit} allowed",
    "backslash": _PATH,
    "absolute": _PATH,
    "drive": _PATH,
    "dotdot": "{prefix}: entry {name!r} leaves the archive ('..'); refused",
    "symlink": "{prefix}: entry {name!r} is a symbolic link; refused",
    "encrypted": "{prefix}: entry {name!r} is encrypted; refused",
    "total": "{prefix}: more than {limit} bytes uncompressed; refused",
    "ratio": "{prefix}: entry {name!r} expands {ratio:.0f}x (more than {limit}x); refused",
    "duplicate": "{prefix}: entry {name!r} appears twice",
    "too_big": "{prefix}: entry {name!r} has {size} bytes, more than the {limit} allowed for an SSD, SSV, SSM or SSB file",
    "declared": "{prefix}: entry {name!r} holds more than the {size} bytes it declares; refused",
}


def _guard(label: str) -> ZipGuard:
    return ZipGuard(SSPError, _MESSAGES, prefix=label, max_entries=MAX_ENTRIES, max_total=MAX_TOTAL_BYTES,
                    max_ratio=MAX_RATIO, per_entry=True)


def check_entries(zf: zipfile.ZipFile, label: str) -> dict[str, zipfile.ZipInfo]:
    """Check the entries of an archive (an ``.ssp``, or an FMU inside one).

    Parameters
    ----------
    zf : zipfile.ZipFile
        The open archive.
    label : str
        Names it in the messages.

    Returns
    -------
    dict
        The file entries by name.

    Raises
    ------
    SSPError
        The first entry or limit refused.
    """
    return _guard(label).check(zf.infolist())


@contextlib.contextmanager
def _reading(info: zipfile.ZipInfo, label: str) -> Iterator[None]:
    """Errors of the zip file while an entry is read, as one line naming it."""
    try:
        yield
    except SSPError:
        raise
    except (zipfile.BadZipFile, OSError, EOFError, ValueError, RuntimeError) as exc:
        raise SSPError(f"{label}: entry {info.filename!r} cannot be read: {exc}") from None
    except Exception as exc:  # zlib.error and friends
        raise SSPError(f"{label}: entry {info.filename!r} cannot be read: {type(exc).__name__}: {exc}") from None


def read_entry(zf: zipfile.ZipFile, info: zipfile.ZipInfo, label: str) -> bytes:
    """An SSD, SSV, SSM or SSB entry's bytes (at most :data:`MAX_XML_BYTES`).

    Parameters
    ----------
    zf : zipfile.ZipFile
        The open archive.
    info : zipfile.ZipInfo
        The entry (from :func:`check_entries`).
    label : str
        Names the archive in the messages.

    Returns
    -------
    bytes
        The entry's content, never more bytes than it declares.
    """
    guard = _guard(label)
    guard.check_size(info, MAX_XML_BYTES)
    with _reading(info, label):
        return guard.read(zf, info, MAX_XML_BYTES)


def extract_fmu(zf: zipfile.ZipFile, info: zipfile.ZipInfo, label: str,
                check: Callable[[Path], Any]) -> tuple[Path, Any]:
    """An FMU entry as a file in the content-addressed SSP cache.

    Written to a temporary name, checked, then renamed: nothing is left behind on failure,
    nor when ``check`` refuses the FMU.

    Parameters
    ----------
    zf : zipfile.ZipFile
        The open archive.
    info : zipfile.ZipInfo
        The FMU's entry.
    label : str
        Names the archive in the messages.
    check : callable
        Run on the extracted file before it takes its place; raises to refuse it.

    Returns
    -------
    tuple
        ``(path in the cache, what check returned)``.
    """
    from cosim.slaves.cache import cache_dir

    folder = cache_dir() / "ssp"
    base = re.sub(r"[^\w.+-]", "_", posixpath.basename(info.filename)) or "component.fmu"
    tmp = folder / f".{base}.{os.getpid()}.{threading.get_ident()}.part"
    sha = hashlib.sha256()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with open(tmp, "wb") as f:
            def sink(chunk: bytes) -> None:
                sha.update(chunk)
                f.write(chunk)
            with _reading(info, label):
                _guard(label).copy(zf, info, sink)
        result = check(tmp)
        final = folder / sha.hexdigest()[:16] / base
        final.parent.mkdir(exist_ok=True)
        if not final.exists() or hashlib.sha256(final.read_bytes()).hexdigest() != sha.hexdigest():
            os.replace(tmp, final)  # new, or a damaged copy replaced
        return final, result
    except OSError as exc:
        raise SSPError(f"{label}: cannot extract {info.filename!r} into {folder}: {exc.strerror or exc}") from None
    finally:
        if tmp.exists():
            tmp.unlink()


def open_archive(path: Path) -> tuple[zipfile.ZipFile, dict[str, zipfile.ZipInfo]]:
    """Open an ``.ssp`` file and check its entries.

    Parameters
    ----------
    path : Path
        The archive.

    Returns
    -------
    tuple
        ``(open zip file, file entries by name)``; the caller closes the file.

    Raises
    ------
    SSPError
        Not found, not a zip file, an entry refused, or no ``SystemStructure.ssd`` at the top.
    """
    label = path.name
    if not path.exists():
        raise SSPError(f"SSP file not found: {path}")
    if path.is_dir():
        raise SSPError(f"{path} is a directory; expected an .ssp archive")
    try:
        zf = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError) as exc:
        raise SSPError(f"{label}: not an SSP archive (not a zip file: {exc})") from None
    try:
        entries = check_entries(zf, label)
        if SSD_NAME not in entries:
            raise SSPError(f"{label}: no {SSD_NAME} at the top of the archive")
    except BaseException:
        zf.close()
        raise
    return zf, entries


def ssd_text(path: str | Path) -> str:
    """The text of an archive's ``SystemStructure.ssd`` (checked as :func:`~cosim.system.ssp.read_ssp` does).

    Parameters
    ----------
    path : path
        The ``.ssp`` file.

    Returns
    -------
    str
        The SSD, decoded as UTF-8 (undecodable bytes replaced).
    """
    path = Path(path)
    zf, entries = open_archive(path)
    with zf:
        return read_entry(zf, entries[SSD_NAME], path.name).decode("utf-8", errors="replace")


def archive_path(uri: str) -> str:
    """The archive entry a relative URI of an SSD names.

    Parameters
    ----------
    uri : str
        An RFC 3986 reference (percent-escapes are decoded, the path normalised).

    Returns
    -------
    str
        The entry's name.

    Raises
    ------
    ValueError
        Saying why the URI names no entry (a scheme, a fragment, a path leaving the archive).
    """
    if not uri:
        raise ValueError("empty URI")
    parts = urlsplit(uri)
    if parts.scheme or parts.netloc:
        raise ValueError(f"{uri!r} is not a relative reference inside the archive; refused")
    if parts.fragment or parts.query:
        raise ValueError(f"{uri!r}: fragments (#...) and queries are not supported")
    rel = unquote(parts.path)
    norm = posixpath.normpath(rel) if rel else "."
    if "\\" in rel or "\x00" in rel:
        raise ValueError(f"{uri!r}: backslashes and NUL are not allowed in a URI path")
    if rel.startswith("/") or norm == "." or norm == ".." or norm.startswith("../"):
        raise ValueError(f"{uri!r} leaves the archive; refused")
    return norm


class SSPArchive:
    """An open, checked ``.ssp`` archive, as the reader uses it (a context manager).

    Parameters
    ----------
    path : Path
        The archive.

    Attributes
    ----------
    path, label : Path, str
        The file, and its name (which starts every message).
    zf : zipfile.ZipFile
        The open archive.
    entries : dict
        Its file entries by name.
    extracted : dict
        The FMUs taken out so far, by entry: ``(path in the cache, fmpy model description)``.
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self.label = path.name
        self.zf, self.entries = open_archive(path)
        self.extracted: dict[str, tuple[Path, Any]] = {}

    def __enter__(self) -> SSPArchive:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.zf.close()

    def fail(self, msg: str) -> NoReturn:
        """Refuse the archive: raise an :class:`SSPError` with ``msg`` after its name.

        Parameters
        ----------
        msg : str
            What is wrong, where (``"SystemStructure.ssd line 3: ..."``).
        """
        raise SSPError(f"{self.label}: {msg}")

    def resolve(self, uri: str | None, where: str) -> str:
        """The entry a URI of the SSD names (:func:`archive_path`), or a refusal saying where.

        Parameters
        ----------
        uri : str or None
            The attribute's value.
        where : str
            The element and attribute, for the message.

        Returns
        -------
        str
            The entry's name (it may still be missing from the archive).
        """
        try:
            return archive_path(uri or "")
        except ValueError as exc:
            self.fail(f"{where}: {exc}")

    def read(self, name: str) -> bytes:
        """An SSD, SSV, SSM or SSB entry's bytes (:func:`read_entry`).

        Parameters
        ----------
        name : str
            The entry (a key of :attr:`entries`).

        Returns
        -------
        bytes
            Its content.
        """
        return read_entry(self.zf, self.entries[name], self.label)

    def fmu(self, name: str, where: str) -> tuple[Path, Any]:
        """The FMU at entry ``name``, extracted once into the cache, checked, and its model description.

        Parameters
        ----------
        name : str
            The entry (a key of :attr:`entries`).
        where : str
            The component, for the messages.

        Returns
        -------
        tuple
            ``(path in the cache, fmpy model description)``; components sharing an FMU share this.
        """
        from fmpy import read_model_description

        def check(path: Path) -> Any:
            self.check_fmu(path, name, where)
            try:
                return read_model_description(str(path), validate=False)
            except Exception as exc:
                self.fail(f"{where}: {name} is not a readable FMU: {exc}")

        if name not in self.extracted:  # several components may share one FMU
            self.extracted[name] = extract_fmu(self.zf, self.entries[name], self.label, check)
        return self.extracted[name]

    def check_fmu(self, fmu: Path, name: str, where: str) -> None:
        """Check an extracted FMU: a zip like the archive, under the same entry checks, its model
        description parsed without DTDs before fmpy reads it.

        Parameters
        ----------
        fmu : Path
            The extracted file.
        name : str
            Its entry in the archive.
        where : str
            The component, for the messages.
        """
        try:
            inner = zipfile.ZipFile(fmu)
        except (zipfile.BadZipFile, OSError) as exc:
            self.fail(f"{where}: {name} is not a readable FMU: {exc}")
        with inner:
            entries = check_entries(inner, f"{self.label}: {name}")
            if "modelDescription.xml" not in entries:
                self.fail(f"{where}: {name} is not a readable FMU: no modelDescription.xml")
            parse_xml(read_entry(inner, entries["modelDescription.xml"], f"{self.label}: {name}"),
                      f"{self.label}: {name}: modelDescription.xml")
