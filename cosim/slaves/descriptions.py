"""Model descriptions read once per FMU file: fmpy's parse kept on disk, keyed by the file's identity.

Parsing ``modelDescription.xml`` (and scanning it, FMI 2.0) costs tens of
milliseconds for an FMU with a few hundred variables, on every start of a run.
:func:`cosim.slaves.archive.read_description` keeps what it read, after its
checks passed, as a pickle in ``<FMU cache>/descriptions`` (``$COSIM_FMU_CACHE``, default
``~/.cache/hooptruss-cosim``, as :func:`cosim.slaves.cache.cache_dir`), under a key made of the FMU's resolved
path, size, modification time (ns) and inode, whether the raw XML was scanned,
and the fmpy and Python versions. Any change to the file changes the key, so a
description is never stale; only descriptions that passed every check are kept.
Failing to read or write the store (no such folder, not writable, a damaged
entry) only means parsing again. ``COSIM_DESCRIPTION_CACHE=off`` turns it off.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import sys
import tempfile
from pathlib import Path
from typing import Any

__all__ = ["load", "store"]


def _entry(path: Path, scan: bool) -> Path | None:
    """The store's file for ``path`` as it is now, or None (store off or unusable, file not found)."""
    if os.environ.get("COSIM_DESCRIPTION_CACHE", "").strip().lower() in ("off", "0", "no"):
        return None
    folder = os.environ.get("COSIM_FMU_CACHE")  # the folder of cosim.slaves.cache.cache_dir
    if folder is not None and not folder.strip():
        return None
    try:
        import fmpy

        real = os.path.realpath(path)
        st = os.stat(real)
        root = (Path(folder).expanduser() if folder else Path.home() / ".cache" / "hooptruss-cosim") / "descriptions"
    except Exception:  # no file, no home: read as usual
        return None
    key = "\0".join([real, str(st.st_size), str(st.st_mtime_ns), str(st.st_ino), str(bool(scan)),
                     str(getattr(fmpy, "__version__", "")), sys.version])
    return root / (hashlib.sha256(key.encode("utf-8", "surrogateescape")).hexdigest()[:32] + ".pickle")


def load(path: Path, scan: bool) -> Any | None:
    """The description stored for the FMU file at ``path`` as it is now, or None."""
    entry = _entry(path, scan)
    if entry is None:
        return None
    try:
        with open(entry, "rb") as f:
            return pickle.load(f)
    except Exception:  # absent or damaged: parse again (and store anew)
        return None


def store(path: Path, scan: bool, md: Any) -> None:
    """Keep ``md``, the checked description of the FMU file at ``path``; failures are ignored."""
    entry = _entry(path, scan)
    if entry is None:
        return
    try:
        entry.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=entry.parent, prefix=".desc_")
        try:
            with os.fdopen(fd, "wb") as f:
                pickle.dump(md, f, protocol=pickle.HIGHEST_PROTOCOL)
            os.replace(tmp, entry)
        except BaseException:
            os.unlink(tmp)
            raise
    except Exception:
        pass
