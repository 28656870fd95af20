"""FMUs of registered models, built on demand and cached by content.

``--master fmu`` needs an FMU per registered model. A prebuilt file in a
given folder (``cosim build --out DIR``, given as ``fmu_dir``) must exist and
match; otherwise the FMU is built once into ``$COSIM_FMU_CACHE`` (default
``~/.cache/hooptruss-cosim``) under a key made of the content hash of exactly
the code the FMU carries (:func:`fmus.adapter.code_hash`) and the structural
parameters, so it is never stale, and editing a module the component does not
import rebuilds nothing.

Each build is announced on the ``cosim.slaves.cache`` logger (level INFO, one
line before the build starts): silent unless a handler is installed, as
``cosim run`` and ``cosim sweep`` do on a terminal (:func:`cosim.cli.terminal.announce_builds`).
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import json
import logging
import os
import shutil
import sys
import threading
import zipfile
from pathlib import Path
from typing import Any, Mapping

from components.errors import ComponentError

__all__ = ["fmu_for", "cache_dir", "structural_key", "verify_entry", "unpacked_entry"]

_LOCK = threading.Lock()
#: One INFO line per FMU build ("building Thermal.fmu ..."); no handler: silent.
log = logging.getLogger(__name__)
#: Entries verified in this process (path -> sizes and times of archive and record): hash each once.
_VERIFIED: dict[str, tuple[int, int, int]] = {}


def cache_dir() -> Path:
    """Folder of the FMU cache (``$COSIM_FMU_CACHE``, default ``~/.cache/hooptruss-cosim``).

    Raises
    ------
    ComponentError
        ``COSIM_FMU_CACHE`` set but empty (it would build into the current folder).
    """
    value = os.environ.get("COSIM_FMU_CACHE")
    if value is None:
        return Path.home() / ".cache" / "hooptruss-cosim"
    if not value.strip():
        raise ComponentError("COSIM_FMU_CACHE is set but empty; unset it (default ~/.cache/hooptruss-cosim) "
                             "or name a folder for the FMU cache")
    return Path(value).expanduser()


def structural_key(cls: type, structural: Mapping[str, Any]) -> dict[str, Any]:
    """The structural parameters an FMU is built with, in canonical form (the cache key).

    Defaults are filled in and values canonicalised by the component
    (:meth:`components.base.Component.canonical_structural`), so ``{}``,
    ``{"n_bays": 16}`` and ``{"n_bays": numpy.int64(16)}`` share one entry.
    """
    return cls.canonical_structural(structural)


def _digest(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _file_stamp(path: Path) -> list[int]:
    """What changes whenever ``path`` is written, moved or replaced: its size, modification and
    change times and inode (the change time cannot be set back by anyone)."""
    st = path.stat()
    return [st.st_size, st.st_mtime_ns, st.st_ctime_ns, st.st_ino]


def verify_entry(path: Path) -> str | None:
    """Why the cached FMU ``path`` cannot be used (None: it is intact).

    An entry is intact when ``<path>.sha256`` (written with it) holds the
    SHA-256 of the archive, and the archive is a readable zip with a
    ``modelDescription.xml`` and a ``binaries/`` folder. A full check is
    remembered in ``<path>.verified`` with the stamps of archive and record
    (:func:`_file_stamp`): while neither file is touched, later processes
    take the entry without reading it again.
    """
    try:
        record = path.with_name(path.name + ".sha256")
        stamp = (*_file_stamp(path), *_file_stamp(record))
        if _VERIFIED.get(str(path)) == stamp or _verified_before(path, stamp):
            _VERIFIED[str(path)] = stamp
            return None
        recorded = record.read_text().split()
        if not recorded or recorded[0] != _digest(path):
            return "its SHA-256 differs from the one recorded when it was built (truncated or damaged)"
        with zipfile.ZipFile(path) as z:
            names = z.namelist()
            if "modelDescription.xml" not in names or not any(n.startswith("binaries/") for n in names):
                return "it has no modelDescription.xml or no binaries/"
            if z.testzip() is not None:
                return "a member fails its CRC check"
    except FileNotFoundError:
        return "its recorded SHA-256 is missing"
    except (OSError, zipfile.BadZipFile, UnicodeDecodeError, EOFError) as exc:
        return f"it cannot be read ({type(exc).__name__}: {exc})"
    _VERIFIED[str(path)] = stamp
    try:
        _write_atomically(path.with_name(path.name + ".verified"), json.dumps(list(stamp)).encode())
    except OSError:
        pass  # a read-only cache is checked in full every time
    return None


def _verified_before(path: Path, stamp: tuple[int, ...]) -> bool:
    """Whether ``<path>.verified`` records a full check of the entry as it is now."""
    try:
        return tuple(json.loads(path.with_name(path.name + ".verified").read_text())) == stamp
    except (OSError, ValueError, TypeError, UnicodeDecodeError):
        return False


def unpacked_entry(path: str | Path, who: str) -> str | None:
    """A lasting extracted copy of the intact cache entry ``path``; None if ``path`` is not one.

    Extracting an FMU is a tenth of a second of every start with FMUs. An entry of the
    cache is our own build and never changes, so it is extracted once, with the checks of
    :func:`cosim.slaves.archive.safe_extract`, into ``<entry>.<digest>.unpacked`` beside
    it (named by the archive's SHA-256: a rebuilt entry gets a new folder), renamed into
    place only when complete, and used as it is by every later run. Any other FMU file is
    extracted into a temporary folder each time, as FMI hosts do.

    Never raises: when the copy cannot be made (a read-only cache, a full disk) the answer is
    None and the caller extracts into a temporary folder, whose errors name ``who``.
    """
    from cosim.slaves.archive import safe_extract

    path = Path(path)
    try:
        if path.suffix != ".fmu" or path.parent.parent.resolve() != cache_dir().resolve() \
                or verify_entry(path) is not None:
            return None
        digest = path.with_name(path.name + ".sha256").read_text().split()[0]
    except (OSError, IndexError, ComponentError):
        return None
    target = path.with_name(f"{path.stem}.{digest[:16]}.unpacked")
    if (target / _UNPACKED_MARK).is_file():
        return str(target)
    if target.is_symlink() or (target.exists() and not target.is_dir()):
        return None  # something else in the copy's place (a file, a FIFO): left alone, extracted per run
    try:
        tmp = safe_extract(path, who, where=path.parent)
    except Exception:
        return None  # a cache folder that cannot take it: the caller extracts into a temporary one
    try:
        (Path(tmp) / _UNPACKED_MARK).write_text(digest + "\n")
        if target.exists() and not (target / _UNPACKED_MARK).is_file():
            shutil.rmtree(target, ignore_errors=True)  # not one we made: copies are renamed in whole
        os.rename(tmp, target)
    except OSError:  # another process put it there first (or the folder cannot take it)
        shutil.rmtree(tmp, ignore_errors=True)
        return str(target) if (target / _UNPACKED_MARK).is_file() else None
    for old in path.parent.glob(f"{path.stem}.*.unpacked"):  # copies of a rebuilt entry's older archive
        if old != target:
            shutil.rmtree(old, ignore_errors=True)
    return str(target)


#: The file an entry's lasting extracted copy holds last: its archive's SHA-256 (the copy is complete).
_UNPACKED_MARK = ".cosim-unpacked"


def _usable_folder(folder: Path) -> None:
    """Create ``folder`` or raise a one-line ComponentError saying why the cache cannot be used."""
    root = cache_dir()
    for p in (root, folder):
        if p.exists() and not p.is_dir():
            raise ComponentError(f"FMU cache {root}: {p} is not a folder (set COSIM_FMU_CACHE to a folder)")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise ComponentError(f"FMU cache {root}: a file is in the way of {folder} (COSIM_FMU_CACHE)") from None
    except OSError as exc:
        raise ComponentError(f"FMU cache {root}: cannot create {folder}: {exc.strerror or exc} "
                             "(set COSIM_FMU_CACHE to a writable folder)") from None
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ComponentError(f"FMU cache {root}: {folder} is not writable (set COSIM_FMU_CACHE to a writable folder)")


def _write_atomically(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def _build(cls: type, folder: Path, path: Path, model: str, structural: Mapping[str, Any],
           fmi: int = 2, arrays: bool = False) -> None:
    """Build into a temporary name beside ``path``, record its SHA-256, then rename into place."""
    from fmus.adapter import build_fmu

    tmp_name = f".{path.stem}.{os.getpid()}.{threading.get_ident()}.fmu"
    tmp = folder / tmp_name
    changed = {k: v for k, v in structural.items() if cls.canonical_structural({}).get(k) != v}
    where = str(cache_dir())
    home = str(Path.home())
    if where.startswith(home + os.sep):
        where = "~" + where[len(home):]
    log.info("building %s.fmu%s into the FMU cache %s (once for this code) ...", model,
             f" ({', '.join(f'{k}={v}' for k, v in changed.items())})" if changed else "", where)
    try:
        build_fmu(cls, folder, structural, fmu_name=tmp_name, model_name=model, fmi=fmi, arrays=arrays)
        _write_atomically(path.with_name(path.name + ".sha256"), f"{_digest(tmp)}  {path.name}\n".encode())
        os.replace(tmp, path)
    except OSError as exc:
        why = "the disk is full" if exc.errno in (errno.ENOSPC, errno.EDQUOT) else (exc.strerror or str(exc))
        raise ComponentError(f"FMU cache {cache_dir()}: cannot write {path.name}: {why}") from None
    finally:
        if tmp.exists():
            tmp.unlink()


def fmu_for(model: str, structural: Mapping[str, Any] | None = None, fmu_dir: Path | None = None,
            cls: type | None = None, fmi: int = 2, arrays: bool = False) -> Path:
    """Path of an up-to-date FMU of ``model`` with these structural parameters.

    Parameters
    ----------
    model : str
        A registered model name (the FMU's name).
    structural : mapping, optional
        Structural parameter values.
    fmu_dir : path, optional
        A folder of prebuilt ``<model>.fmu`` files (default structural
        parameters only) to use instead of the cache.
    cls : type, optional
        The component class (default: the registry's for ``model``).
    fmi : {2, 3}
        FMI version of the FMU (3: built with pythonfmu3; cached under its own key).
    arrays : bool
        FMI 3 only: vector ports as FMI 3 arrays instead of scalars ``x[1]`` .. ``x[n]``. Part of
        the entry's identity (its code hash and file name): an FMU of one form is never served
        for the other.

    Raises
    ------
    ComponentError
        Bad structural values, or an unusable cache location (one line each). A
        cached FMU that fails verification is rebuilt, with a notice on stderr.
    """
    import fmus.adapter as adapter
    from fmus.adapter import code_hash

    from cosim.registry import registry

    if cls is None:
        entry = registry.model(model)
        model, cls = entry.name, entry.load()

    structural = dict(structural or {})
    if fmu_dir is not None:
        fmu_dir = Path(fmu_dir)
        candidate = fmu_dir / f"{model}.fmu"
        if not fmu_dir.is_dir():
            raise ComponentError(f"--fmu-dir {fmu_dir}: no such folder")
        if not candidate.exists():
            raise ComponentError(f"--fmu-dir {fmu_dir}: no {candidate.name} (write it with `cosim build --out {fmu_dir}`)")
        defaults = structural_key(cls, {})
        changed = {k: v for k, v in structural_key(cls, structural).items() if defaults.get(k) != v}
        if changed:
            raise ComponentError(
                f"--fmu-dir {fmu_dir}: {candidate.name} is built with the default structural parameters "
                f"{defaults}, the system asks for {changed}; drop --fmu-dir to build a matching FMU")
        return candidate
    adapter.CLOSURE_STORE = cache_dir() / "closures.json"  # the module closures found serve the next runs
    canonical = structural_key(cls, structural)
    key = json.dumps(canonical, sort_keys=True)
    tag = hashlib.sha256(key.encode()).hexdigest()[:8]
    folder = cache_dir() / code_hash(cls, fmi=fmi, arrays=arrays)
    path = folder / (f"{model}_{tag}.fmu" if fmi == 2 else f"{model}_{tag}_fmi{fmi}{'arrays' if arrays else ''}.fmu")
    with _LOCK:
        if path.exists() and verify_entry(path) is None:
            return path
        _usable_folder(folder)
        with _folder_lock(folder):  # one builder per entry across processes (study workers)
            if path.exists():
                why = verify_entry(path)  # again: another process may have just rebuilt it
                if why is None:
                    return path
                print(f"cosim: cached FMU {path} is unusable: {why}; rebuilding it", file=sys.stderr)
            _build(cls, folder, path, model, canonical, fmi, arrays)
            why = verify_entry(path)
            if why is not None:
                raise ComponentError(f"FMU cache: the FMU just built at {path} is unusable: {why}")
    return path


@contextlib.contextmanager
def _folder_lock(folder: Path):
    """An exclusive lock on ``folder/.lock`` (POSIX ``flock``; no lock where it is unavailable)."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - Windows: one process per cache, or rebuild on mismatch
        yield
        return
    try:
        fd = os.open(folder / ".lock", os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        raise ComponentError(f"FMU cache {cache_dir()}: cannot lock {folder}: {exc.strerror or exc}") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)
