"""Safe handling of FMU archives: extraction limits and model-description checks.

An FMU is a zip archive from anywhere; :class:`cosim.slaves.fmi2.FMUSlave` opens it
only through these functions:

* :func:`safe_extract` unpacks it into a fresh temporary folder, refusing
  entries that could land outside it (absolute paths, drive letters,
  backslashes, ``..``, NUL characters, symbolic links) and archives that would
  unpack to more than :func:`extract_limits` allow (a zip bomb). On any failure
  the folder is removed and a one-line :class:`~cosim.errors.FMUError` says why.
  The rules and the bounded extraction are those of :mod:`cosim.util.zipsafe`
  (which SSP archives use too); here are the FMU's limits and wording.
* :func:`validate_variables` checks the ``<ModelVariables>`` the way FMI 2.0
  defines them (unique non-empty names; value references that fit the
  ``xs:unsignedInt`` of the schema and are unique per base type except for
  aliases; known types; start values that parse as their type).

Limits (environment variables, read at each extraction):

``COSIM_FMU_MAX_EXTRACT``
    Largest total unpacked size, bytes (suffixes ``K``, ``M``, ``G`` allowed);
    default ``2G`` (2 GiB).
``COSIM_FMU_MAX_RATIO``
    Largest ratio of unpacked size to archive size for archives unpacking to
    more than 1 MiB; default 200 (our FMUs: about 4; a zip bomb: thousands).
"""

from __future__ import annotations

import math
import os
import re
import shutil
import tempfile
import zipfile
from pathlib import Path
from typing import Any, Iterable

from cosim.errors import FMUError, one_line
from cosim.util.zipsafe import ZipGuard, entry_fault

__all__ = ["DEFAULT_MAX_EXTRACT", "DEFAULT_MAX_RATIO", "MAX_MODEL_DESCRIPTION", "C_IDENTIFIER",
           "extract_limits", "safe_extract", "unsafe_entry", "validate_variables", "scan_model_description"]

DEFAULT_MAX_EXTRACT = 2 * 1024**3
DEFAULT_MAX_RATIO = 200.0
#: Largest modelDescription.xml read (bytes): 64 MiB holds about 200 000 variables.
MAX_MODEL_DESCRIPTION = 64 * 1024**2
#: FMI 2.0: the modelIdentifier is a C identifier (it names the shared library and prefixes functions).
C_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_UINT32 = 2**32
_INT32 = 2**31
_BASE_TYPE = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean",
              "String": "String"}


def _size(text: str, var: str) -> int:
    m = re.fullmatch(r"\s*([0-9]+(?:\.[0-9]*)?)\s*([kKmMgGtT]?)i?[bB]?\s*", text)
    if m is None:
        raise FMUError(f"{var}={text!r}: expected a size in bytes, e.g. 2G, 500M or 1048576")
    scale = {"": 1, "k": 1024, "m": 1024**2, "g": 1024**3, "t": 1024**4}[m.group(2).lower()]
    return int(float(m.group(1)) * scale)


def extract_limits() -> tuple[int, float]:
    """The extraction limits, from ``COSIM_FMU_MAX_EXTRACT`` / ``COSIM_FMU_MAX_RATIO``.

    Returns
    -------
    tuple
        ``(max total bytes, max ratio)``; the defaults where a variable is unset.

    Raises
    ------
    FMUError
        A variable that is not a size, or a ratio below 1.
    """
    total = os.environ.get("COSIM_FMU_MAX_EXTRACT", "").strip()
    ratio = os.environ.get("COSIM_FMU_MAX_RATIO", "").strip()
    max_total = _size(total, "COSIM_FMU_MAX_EXTRACT") if total else DEFAULT_MAX_EXTRACT
    try:
        max_ratio = float(ratio) if ratio else DEFAULT_MAX_RATIO
    except ValueError:
        max_ratio = float("nan")
    if not (max_ratio >= 1 and math.isfinite(max_ratio)):
        raise FMUError(f"COSIM_FMU_MAX_RATIO={ratio!r}: expected a number >= 1")
    return max_total, max_ratio


#: Why :func:`safe_extract` refuses an entry, by rule of :mod:`cosim.util.zipsafe` (the rules an FMU is held to).
_UNSAFE = {
    "nul": "contains a NUL character",
    "backslash": "contains a backslash",
    "absolute": "is an absolute path",
    "drive": "starts with a drive letter",
    "dotdot": "contains '..'",
    "symlink": "is a symbolic link",
    "special": "is not a regular file or folder",
}
_MESSAGES = {rule: f"{{prefix}}: {{archive}}: archive entry {{name!r}} {why}; refusing to extract"
             for rule, why in _UNSAFE.items()}
_MESSAGES.update({
    "total": "{prefix}: {archive} unpacks to {total} bytes, more than the limit of {limit} (COSIM_FMU_MAX_EXTRACT)",
    "ratio": "{prefix}: {archive} unpacks to {total} bytes from {packed} "
             "(ratio {ratio:.0f} > {limit:g}, COSIM_FMU_MAX_RATIO): a zip bomb?",
    "leaves": "{prefix}: {archive}: archive entry {name!r} leaves the folder",
    "written": "{prefix}: {archive} unpacks to more than the limit of {limit} bytes (COSIM_FMU_MAX_EXTRACT)",
})
#: :func:`read_description`'s refusal of a model description too big to read.
_TOO_BIG = {"too_big": "{prefix}: {archive}: modelDescription.xml is {size} bytes, more than the {limit} "
                       "this master reads"}


def unsafe_entry(info: zipfile.ZipInfo) -> str | None:
    """Why an archive entry may not be extracted from an FMU, or None if it is safe.

    Parameters
    ----------
    info : zipfile.ZipInfo
        The entry.

    Returns
    -------
    str or None
        The reason, as :func:`safe_extract` words it (``"contains '..'"``).
    """
    rule = entry_fault(info, _UNSAFE)
    return None if rule is None else _UNSAFE[rule]


def safe_extract(path: str | Path, who: str, where: str | Path | None = None) -> str:
    """Extract an FMU into a new temporary folder and return the folder's path.

    Parameters
    ----------
    path : path
        The ``.fmu`` archive.
    who : str
        Names the slave in error messages (``"slave 'x'"``).
    where : path, optional
        The folder to make the temporary folder in (default: the system's).

    Returns
    -------
    str
        The folder.

    Raises
    ------
    FMUError
        One line naming the FMU and the entry or limit; the folder is removed.
    """
    path = Path(path)
    max_total, max_ratio = extract_limits()
    try:
        archive_size = path.stat().st_size
        z = zipfile.ZipFile(path)
    except (OSError, zipfile.BadZipFile) as exc:
        raise FMUError(f"{who}: cannot open {path}: {one_line(exc, limit=300)}") from None
    guard = ZipGuard(FMUError, _MESSAGES, prefix=who, archive=path.name, max_total=max_total, max_ratio=max_ratio)
    with z:
        infos = z.infolist()
        guard.check(infos, packed=archive_size)
        try:
            folder = tempfile.mkdtemp(prefix=".cosim_fmu_" if where is not None else "cosim_fmu_", dir=where)
        except OSError as exc:
            raise FMUError(f"{who}: cannot create a temporary folder to extract {path.name} into: "
                           f"{one_line(exc, limit=300)}") from None
        try:
            guard.extract(z, infos, folder)
        except FMUError:
            shutil.rmtree(folder, ignore_errors=True)
            raise
        except (OSError, zipfile.BadZipFile, EOFError, RuntimeError, ValueError) as exc:
            shutil.rmtree(folder, ignore_errors=True)
            raise FMUError(f"{who}: cannot extract {path.name} into {folder}: {one_line(exc, limit=300)}") from None
    return folder


# ----------------------------------------------------------------------------- model description
def _start_problem(typ: str, start: str) -> str | None:
    text = start.strip()
    if typ == "Real":
        try:
            float(text)
        except ValueError:
            return "is not a Real"
    elif typ in ("Integer", "Enumeration"):
        if not re.fullmatch(r"[+-]?[0-9]+", text):
            return f"is not an {typ}"
        if not -_INT32 <= int(text) < _INT32:
            return f"is outside the 32-bit range of an {typ}"
    elif typ == "Boolean":
        if text not in ("true", "false", "1", "0"):
            return "is not a Boolean (true, false, 1 or 0)"
    return None


def scan_model_description(xml: bytes) -> list[str]:
    """Problems of the raw ``<ScalarVariable>`` elements that fmpy's reader would hide.

    fmpy 0.3 skips a variable without a ``name``, gives a variable with an
    unknown type element the *previous* variable's type, and fails on a
    non-numeric ``valueReference`` without naming the variable; this pass sees
    the XML as written.

    Parameters
    ----------
    xml : bytes
        The ``modelDescription.xml``.

    Returns
    -------
    list of str
        The problems, each naming the variable (or its position); empty: none.
    """
    import xml.etree.ElementTree as ET

    try:
        root = ET.fromstring(xml)
    except ET.ParseError as exc:
        return [f"not well-formed XML: {one_line(exc, limit=300)}"]
    problems: list[str] = []
    mv = root.find("ModelVariables")
    for pos, sv in enumerate(mv.findall("ScalarVariable") if mv is not None else [], start=1):
        name = sv.get("name")
        label = f"variable {name!r}" if name else f"variable #{pos}"
        if name is None:
            problems.append(f"variable #{pos} has no name attribute")
        vr = sv.get("valueReference")
        if vr is None:
            problems.append(f"{label} has no valueReference")
        elif not re.fullmatch(r"\s*[+-]?[0-9]+\s*", vr) or not 0 <= int(vr) < _UINT32:
            problems.append(f"{label}: valueReference {vr!r} is not an integer in 0..{_UINT32 - 1} "
                            "(xs:unsignedInt)")
        kinds = [c.tag for c in sv if c.tag != "Annotations"]
        if len(kinds) != 1 or kinds[0] not in _BASE_TYPE:
            got = ", ".join(repr(k) for k in kinds) or "none"
            problems.append(f"{label} has the type element(s) {got}; FMI 2.0 expects exactly one of "
                            "Real, Integer, Boolean, String, Enumeration")
    return problems


def validate_variables(variables: Iterable[Any]) -> list[str]:
    """Problems of an FMI 2.0 ``<ModelVariables>`` list (fmpy ``ModelVariable`` objects).

    FMI 2.0 (section 2.2.7): every variable has a unique, non-empty ``name``;
    ``valueReference`` is an ``xs:unsignedInt`` (0 .. 2^32 - 1) that is unique per
    base type (Real; Integer and Enumeration; Boolean; String) *except* for alias
    variables, which share a value reference because they have identical values
    (so they must not declare different start values). The type element is one of
    Real, Integer, Boolean, String, Enumeration, and a start value must parse as it.

    Parameters
    ----------
    variables : iterable
        The model description's ``modelVariables``.

    Returns
    -------
    list of str
        The problems, each naming the variable (or its position); empty: none.
    """
    problems: list[str] = []
    names: dict[str, int] = {}
    by_ref: dict[tuple[str, int], Any] = {}
    for pos, v in enumerate(variables, start=1):
        name = v.name
        label = f"variable {name!r}" if name else f"variable #{pos}"
        if not isinstance(name, str) or not name.strip():
            problems.append(f"variable #{pos} has an empty name")
        elif any(ord(c) < 32 for c in name):
            problems.append(f"{label} has control characters in its name")
        elif name in names:
            problems.append(f"{label} is declared twice (#{names[name]} and #{pos}); names must be unique")
        else:
            names[name] = pos
        typ = v.type
        if typ not in _BASE_TYPE:
            problems.append(f"{label} has the unknown type {typ!r}; FMI 2.0 types are "
                            "Real, Integer, Boolean, String, Enumeration")
            continue
        vr = v.valueReference
        if not isinstance(vr, int) or not 0 <= vr < _UINT32:
            problems.append(f"{label}: valueReference {vr} is outside 0..{_UINT32 - 1} (xs:unsignedInt)")
            continue
        if v.start is not None:
            why = _start_problem(typ, str(v.start))
            if why:
                problems.append(f"{label}: start value {v.start!r} {why}")
        key = (_BASE_TYPE[typ], vr)
        other = by_ref.get(key)
        if other is None:
            by_ref[key] = v
        elif other.start is not None and v.start is not None and str(other.start).strip() != str(v.start).strip():
            problems.append(f"{label} and {other.name!r} share the {_BASE_TYPE[typ]} valueReference {vr} "
                            f"(aliases) but declare different start values {other.start!r} and {v.start!r}")
    return problems


def read_description(path: Path, who: str, scan: bool = True) -> Any:
    """fmpy's model description of the FMU at ``path``, after the archive checks (kept per file:
    :mod:`cosim.slaves.descriptions`).

    The file must exist and be a zip archive whose ``modelDescription.xml`` is at
    most :data:`MAX_MODEL_DESCRIPTION` bytes; with ``scan`` (FMI 2.0) the raw XML
    also passes :func:`scan_model_description` (what fmpy would silently skip or
    mistype).

    Parameters
    ----------
    path : Path
        The ``.fmu`` file.
    who : str
        Names the slave in error messages (``"slave 'x'"``).
    scan : bool
        Check the raw XML too (FMI 2.0).

    Returns
    -------
    fmpy ModelDescription
        As ``fmpy.read_model_description`` reads it (not validated again).

    Raises
    ------
    FMUError
        One line starting with ``who``.
    """
    from fmpy import read_model_description

    from cosim.slaves import descriptions

    if not path.exists():
        raise FMUError(f"{who}: FMU file not found: {path}")
    if not path.is_file():
        raise FMUError(f"{who}: {path} is not a file (expected an .fmu archive)")
    known = descriptions.load(path, scan)  # this very file read and checked before
    if known is not None:
        return known
    if not zipfile.is_zipfile(path):
        raise FMUError(f"{who}: {path} is not an FMU (not a zip archive)")
    guard = ZipGuard(FMUError, _TOO_BIG, prefix=who, archive=str(path))
    try:
        with zipfile.ZipFile(path) as z:
            info = z.getinfo("modelDescription.xml")
            guard.check_size(info, MAX_MODEL_DESCRIPTION)
            xml = guard.read(z, info, MAX_MODEL_DESCRIPTION) if scan else b""
        raw = scan_model_description(xml) if scan else []
        if raw:
            more = f" (and {len(raw) - 5} more)" if len(raw) > 5 else ""
            raise FMUError(f"{who}: {path.name}: invalid modelDescription.xml: " + "; ".join(raw[:5]) + more)
        md = read_model_description(str(path), validate=False)
        descriptions.store(path, scan, md)
        return md
    except FMUError:
        raise
    except KeyError:
        raise FMUError(f"{who}: {path} has no modelDescription.xml") from None
    except Exception as exc:
        raise FMUError(f"{who}: cannot read modelDescription.xml of {path}: {one_line(exc, limit=300)}") from None
