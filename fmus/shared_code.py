"""Content digests that let FMUs of identical code share their modules in one process.

Each FMU carries private copies of the modules its component needs (``fmu_<package>_<build
id>``, see :mod:`fmus.adapter`). Four FMUs built from one checkout carry the same files
four times, and a host that loads them all in one process would import each file four
times and recompute, four times, whatever a module caches (the structure's modal model).

At build time this module gives every plain module (not a package ``__init__``) of the
private packages a *deep digest*: the SHA-256 of the module's path, and of its file as packed and every
file it can reach through relative imports, with the ``__init__`` of each package on the
way, each with its path in the package. Two modules with equal deep digests run the same
code against the same code, whatever build packed them. The FMU's slave
(``fmus/slave_common.py``) hands the module an earlier FMU of the process already imported
under that digest, instead of importing its own copy: the same sharing as two instances of
one FMU, which always had it, and as the in-process master.

``COSIM_FMU_SHARED_CODE=0`` in the host's environment turns the sharing off (every FMU
imports its own copies, as before); running each FMU in its own process (``--isolate``)
shares nothing either.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Callable, Mapping

__all__ = ["SCHEME", "deep_digests"]

#: Names the digest rules: a change of rules must never let old and new digests meet.
SCHEME = "hooptruss-cosim shared code 1"


def _dotted(top: str, root: Path, path: Path) -> str:
    rel = path.relative_to(root).with_suffix("").parts
    if rel[-1] == "__init__":
        rel = rel[:-1]
    return ".".join((top, *rel))


def deep_digests(packages: Mapping[str, tuple[Path, list[Path]]], private: Mapping[str, str],
                 texts: Mapping[Path, str],
                 imports_of: Callable[[Path, str, str], set[str]]) -> dict[str, dict[str, str]]:
    """The deep digest of every plain module the FMU packs, by private package.

    Parameters
    ----------
    packages : mapping
        ``package -> (root folder, files)``, as :func:`fmus.adapter.code_files` gives them.
    private : mapping
        ``package -> its private name in this FMU``.
    texts : mapping
        ``file -> its text as packed`` (absolute imports of the protocol rewritten: a text
        naming a build's private package never matches another build's).
    imports_of : callable
        ``imports_of(file, dotted name, package)``: the dotted names the file imports
        relatively (some may be names inside a module rather than modules).

    Returns
    -------
    dict
        ``private package -> {module name inside it -> hex digest}``, packages' ``__init__``
        left out (a package is always the FMU's own: its ``__path__`` is its folder).
    """
    files: dict[str, tuple[str, Path, Path]] = {}  # dotted -> (package, root, file)
    for top, (root, paths) in packages.items():
        for p in paths:
            files[_dotted(top, root, p)] = (top, root, p)
    edges: dict[str, set[str]] = {}
    for dotted, (top, _root, p) in files.items():
        parts = dotted.split(".")
        needs = {".".join(parts[:k]) for k in range(1, len(parts))}  # the packages on the way
        needs |= imports_of(p, dotted, top)
        edges[dotted] = {d for d in needs if d in files and d != dotted}
    out: dict[str, dict[str, str]] = {private[top]: {} for top in packages}
    for dotted, (top, root, p) in files.items():
        if p.name == "__init__.py":
            continue
        seen, todo = {dotted}, [dotted]
        while todo:
            for d in edges[todo.pop()]:
                if d not in seen:
                    seen.add(d)
                    todo.append(d)
        h = hashlib.sha256(f"{SCHEME}\0{top}/{p.relative_to(root).as_posix()}\0".encode())  # which one of them
        for d in sorted(seen):
            dtop, droot, dp = files[d]
            h.update(f"{dtop}/{dp.relative_to(droot).as_posix()}\0".encode())
            h.update(texts[dp].encode() + b"\0")
        out[private[top]][dotted[len(top) + 1:]] = h.hexdigest()
    return out
