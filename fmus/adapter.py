"""Build an FMI 2.0 co-simulation FMU from any component's port declarations.

One generic adapter (``slave_template.py``) serves every component class. For
each build we:

1. find the modules the component's module needs: the transitive closure of
   its imports inside its own top-level package (plus the ``__init__`` of every
   package on the way), read from the source with :mod:`ast`. Nothing else of
   the package goes into the FMU: analysis, reference and report modules that
   the component does not import stay out, and editing them changes no FMU.
   A component of another package (a user's) that imports the protocol
   (``from components.base import Component``) brings those modules too;
2. copy those modules into private packages named ``fmu_<package>_<build
   id>``, unique to this FMU file (a user's absolute imports of the protocol
   are rewritten to the private name), so an FMU carries the exact code it
   runs. Each plain module gets a deep digest (:mod:`fmus.shared_code`):
   FMUs loaded in one process share a module whose digest they have in
   common, as two instances of one FMU share all of theirs;
3. write the slave script ``cosim_<Model>_<build id>.py`` from the template
   (its own module name per FMU), with the unit definitions computed here,
   and private copies of the modules every template imports
   (:data:`SHARED`: the life cycle in ``slave_common.py``, the FMU state layout
   in ``statecodec.py``, the ``<ModelStructure>`` in ``model_structure.py``) as
   ``fmu_<module>_<build id>``;
4. let pythonfmu pack script, modules, package and its binary into ``<Model>.fmu``.

Components must import the rest of their package with relative imports for
step 2 to work (checked here), and must subclass
:class:`components.base.Component` (the port protocol). :func:`code_hash` is
the content hash of exactly what step 1 packs: the FMU cache keys on it.
"""

from __future__ import annotations

import ast
import hashlib
import importlib
import json
import os
import re
import shutil
import sys
import tempfile
import uuid
import zipfile
from pathlib import Path
from typing import Any, Mapping

from components.base import Component
from components.errors import ComponentError
from components.units import parse_unit

from . import native_build
from .shared_code import SCHEME as SHARED_CODE_SCHEME
from .shared_code import deep_digests as shared_code_digests

__all__ = ["build_fmu", "code_files", "code_hash", "resolve_class", "pythonfmu_builder", "PROTOCOL",
           "TEMPLATES", "SHARED"]

_HERE = Path(__file__).resolve().parent
#: The package of the component protocol (ports, units, errors) every component builds on.
PROTOCOL = "components"


def resolve_class(target: type | str) -> type:
    """A component class from itself or from ``"package.module:Class"``."""
    if isinstance(target, str):
        module, _, name = target.partition(":")
        try:
            cls = getattr(importlib.import_module(module), name)
        except (ImportError, AttributeError, ValueError) as exc:
            raise ComponentError(f"cannot import component class {target!r}: {exc}") from None
    else:
        cls = target
    if not (isinstance(cls, type) and issubclass(cls, Component)):
        raise ComponentError(f"{target!r} is not a components.base.Component subclass")
    return cls


def _package_root(module_name: str) -> tuple[str, Path]:
    top = module_name.split(".")[0]
    mod = importlib.import_module(top)
    if not getattr(mod, "__file__", None) or Path(mod.__file__).name != "__init__.py":
        raise ComponentError(f"component module {module_name!r} must live in a package (a folder with __init__.py)")
    return top, Path(mod.__file__).resolve().parent


def _module_file(root: Path, top: str, dotted: str) -> Path | None:
    rel = dotted.split(".")[1:]
    base = root.joinpath(*rel) if rel else root
    if (base / "__init__.py").exists():
        return base / "__init__.py"
    if base.with_suffix(".py").exists() and rel:
        return base.with_suffix(".py")
    return None


def _imports_of(path: Path, dotted: str, top: str) -> tuple[set[str], list[ast.AST]]:
    """Modules of package ``top`` that ``path`` (module ``dotted``) imports relatively, and its
    absolute import statements of ``top`` or of the component protocol (:data:`PROTOCOL`)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    is_pkg = path.name == "__init__.py"
    here = dotted.split(".") if is_pkg else dotted.split(".")[:-1]
    out: set[str] = set()
    absolute: list[ast.AST] = []
    watched = {top, PROTOCOL}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[: len(here) - node.level + 1] if node.level > 1 else list(here)
                mod = ".".join(base + ([node.module] if node.module else []))
                out.add(mod)
                for alias in node.names:  # "from . import x" may name a submodule
                    out.add(f"{mod}.{alias.name}")
            elif node.module and node.module.split(".")[0] in watched:
                absolute.append(node)
        elif isinstance(node, ast.Import):
            if any(a.name.split(".")[0] in watched for a in node.names):
                absolute.append(node)
    return out, absolute


def _absolute_names(node: ast.AST) -> list[str]:
    if isinstance(node, ast.ImportFrom):
        return [node.module or ""]
    return [a.name for a in node.names]  # type: ignore[attr-defined]


def _closure(top: str, root: Path, start: list[str]) -> tuple[set[Path], set[str]]:
    """Files of package ``top`` that modules ``start`` need, and the protocol modules they import."""
    todo = list(start)
    seen: set[str] = set()
    files: set[Path] = set()
    protocol: set[str] = set()
    while todo:
        dotted = todo.pop()
        if dotted in seen:
            continue
        seen.add(dotted)
        path = _module_file(root, top, dotted)
        if path is None:
            continue  # "from .x import name": name is not a module
        files.add(path)
        parts = dotted.split(".")
        for k in range(1, len(parts)):  # parent packages' __init__ run on import
            todo.append(".".join(parts[:k]))
        deps, absolute = _imports_of(path, dotted, top)
        for node in absolute:
            for name in _absolute_names(node):
                if name.split(".")[0] == top:
                    raise ComponentError(
                        f"{path.relative_to(root.parent)}: imports {name!r} absolutely; modules packed into "
                        f"an FMU must import their own package ({top}) with relative imports")
                if top != PROTOCOL:
                    if isinstance(node, ast.Import) and "." in name and not any(a.asname for a in node.names):
                        raise ComponentError(
                            f"{path.relative_to(root.parent)}: 'import {name}' cannot be packed into an FMU; "
                            f"write 'from {name} import ...'")
                    protocol.add(name)
                    for alias in getattr(node, "names", []) if isinstance(node, ast.ImportFrom) else []:
                        protocol.add(f"{name}.{alias.name}")
        todo.extend(deps)
    return files, protocol


#: A JSON file where :func:`code_files` keeps the closures it found, for the next processes
#: (the FMU cache sets it to ``closures.json`` in its folder); None: this process only.
CLOSURE_STORE: Path | None = None
#: The most components the store remembers.
CLOSURE_STORE_MAX = 256
_MEMO: dict[str, dict[str, Any]] = {}


def _stamp(paths: list[str]) -> list[list[Any]]:
    """What a closure depends on: each file's size and content digest, and the names in each
    folder holding one (a module added or removed beside them changes it). Reading the files
    is cheap; parsing them is what the store saves."""
    out: list[list[Any]] = []
    for p in sorted(paths):
        out.append([p, *_file_digest(Path(p))])
    for d in sorted({os.path.dirname(p) for p in paths}):
        names = sorted(n for n in os.listdir(d) if n.endswith(".py") or os.path.isdir(os.path.join(d, n)))
        out.append([d, -1, hashlib.blake2b("\0".join(names).encode(), digest_size=16).hexdigest()])
    return out


#: Files read in this process: path -> (their stat stamp, size, digest); see :func:`_file_digest`.
_DIGESTS: dict[str, tuple[tuple[int, ...], int, str]] = {}


def _file_digest(path: Path) -> tuple[int, str]:
    """Size and BLAKE2b digest of ``path``'s bytes, read once per process while its size,
    times and inode stay the same (four FMUs' closures share most of their files)."""
    st = path.stat()
    stamp = (st.st_size, st.st_mtime_ns, st.st_ctime_ns, st.st_ino)
    hit = _DIGESTS.get(str(path))
    if hit is not None and hit[0] == stamp:
        return hit[1], hit[2]
    data = path.read_bytes()
    _DIGESTS[str(path)] = (stamp, len(data), hashlib.blake2b(data, digest_size=16).hexdigest())
    return _DIGESTS[str(path)][1:]


#: The store as last read in this process, with the stamp of its file.
_STORE_READ: tuple[tuple[int, ...], dict[str, Any]] | None = None


def _store_read() -> dict[str, Any]:
    """The store's entries; {} when there is none or it cannot be read (it is only a cache)."""
    global _STORE_READ
    if CLOSURE_STORE is None:
        return {}
    try:
        st = Path(CLOSURE_STORE).stat()
        stamp = (st.st_size, st.st_mtime_ns, st.st_ctime_ns, st.st_ino, hash(str(CLOSURE_STORE)))
        if _STORE_READ is not None and _STORE_READ[0] == stamp:
            return dict(_STORE_READ[1])
        if not Path(CLOSURE_STORE).is_file() or st.st_size > 16 << 20:
            return {}
        data = json.loads(Path(CLOSURE_STORE).read_text())
        data = data if isinstance(data, dict) else {}
        _STORE_READ = (stamp, data)
        return dict(data)
    except (OSError, ValueError, UnicodeDecodeError, RecursionError):
        return {}


def _recall(key: str, roots: dict[str, Path]) -> dict[str, tuple[Path, list[Path]]] | None:
    """The remembered closure of ``key`` if none of the files and folders it was found from changed.

    An entry must name only the packages of ``roots`` at those roots and ``.py`` files inside
    them (the store is a cache file: anything else in it is ignored).
    """
    entry = _MEMO.get(key) or _store_read().get(key)
    try:
        out = {str(top): (Path(root), [Path(f) for f in files]) for top, (root, files) in entry["files"].items()}
        for top, (root, files) in out.items():
            if top not in roots or root != roots[top] or not all(
                    f.suffix == ".py" and f.resolve().is_relative_to(root) for f in files):
                return None
        paths = [str(f) for _, fs in out.values() for f in fs]
        if _stamp(paths) != entry["stamp"]:
            return None
    except (TypeError, KeyError, ValueError, AttributeError, OSError):
        return None
    _MEMO[key] = entry
    return out


def _remember(key: str, out: dict[str, tuple[Path, list[Path]]]) -> None:
    """Keep a closure in this process and, when there is a store, in it (atomically; errors ignored)."""
    paths = [str(f) for _, fs in out.values() for f in fs]
    try:
        entry = {"files": {top: [str(root), [str(f) for f in fs]] for top, (root, fs) in out.items()},
                 "stamp": _stamp(paths)}
    except OSError:
        return
    _MEMO[key] = entry
    if CLOSURE_STORE is None:
        return
    store = Path(CLOSURE_STORE)
    data = _store_read()
    data.pop(key, None)
    data[key] = entry
    while len(data) > CLOSURE_STORE_MAX:
        data.pop(next(iter(data)))
    tmp = store.with_name(f".{store.name}.{uuid.uuid4().hex}.tmp")
    try:
        tmp.write_text(json.dumps(data))
        os.replace(tmp, store)
    except OSError:
        pass
    finally:
        if tmp.exists():
            try:
                tmp.unlink()
            except OSError:
                pass


def code_files(target: type | str) -> dict[str, tuple[Path, list[Path]]]:
    """The package files an FMU of this component carries, by top-level package.

    Finding them parses every module on the way (the slow part of starting a run with
    FMUs); the answer is remembered with a stamp of the files and folders it came from
    (:data:`CLOSURE_STORE` keeps it for the next processes) and found again only when one
    of them changed. The FMU's code hash is always computed from the files' bytes.

    The component's own package contributes every module its module needs
    (transitively, through relative imports) and the ``__init__.py`` of each
    package on the way. A component outside :data:`PROTOCOL` (a user's
    package) that imports the component protocol absolutely
    (``from components.base import Component``) brings those protocol modules
    and what they need, as a second package.

    Returns
    -------
    dict
        ``package -> (root folder, sorted files)``; the component's package first.

    Raises
    ------
    ComponentError
        If a needed module imports its own package absolutely.
    """
    cls = resolve_class(target)
    top, root = _package_root(cls.__module__)
    roots = {top: root, PROTOCOL: _package_root(PROTOCOL)[1]}
    # the closure's rules are this file's: another adapter finds other closures
    key = f"{cls.__module__}:{cls.__qualname__}:{root}:{roots[PROTOCOL]}:{_adapter_digest()}"
    hit = _recall(key, roots)
    if hit is not None:
        return hit
    stamp_from = _stamp_sources(roots)
    files, protocol = _closure(top, root, [cls.__module__])
    out = {top: (root, sorted(files))}
    if protocol:
        proot = _package_root(PROTOCOL)[1]
        pfiles, _ = _closure(PROTOCOL, proot, sorted(protocol))
        out[PROTOCOL] = (proot, sorted(pfiles))
    if _stamp_sources(roots) == stamp_from:  # nothing changed while the modules were parsed
        _remember(key, out)
    return out


def _adapter_digest() -> str:
    """A digest of this module's source: the closure rules a remembered closure was found with."""
    global _ADAPTER_DIGEST
    if _ADAPTER_DIGEST is None:
        _ADAPTER_DIGEST = hashlib.blake2b(Path(__file__).read_bytes(), digest_size=8).hexdigest()
    return _ADAPTER_DIGEST


_ADAPTER_DIGEST: str | None = None


def _stamp_sources(roots: dict[str, Path]) -> list[tuple[str, int, int]]:
    """Size and modification time of every ``.py`` file under ``roots``: taken before and after a
    closure is found, a file edited meanwhile keeps the closure from being remembered."""
    out = []
    for root in roots.values():
        for p in sorted(root.rglob("*.py")):
            try:
                st = p.stat()
            except OSError:
                continue
            out.append((str(p), st.st_size, st.st_mtime_ns))
    return out


#: The slave template and the pythonfmu builder module for each FMI version ``build_fmu`` writes.
TEMPLATES = {2: ("slave_template.py", "pythonfmu.builder"), 3: ("slave_template3.py", "pythonfmu3.builder")}
#: Modules of this folder that both templates import, by the template's marker of their private
#: name: each FMU carries a copy named ``fmu_<module>_<build id>`` (imports: the standard library
#: and numpy only).
SHARED = {"@CODEC@": "statecodec.py", "@COMMON@": "slave_common.py", "@STRUCTURE@": "model_structure.py"}
#: FMI versions whose FMUs carry hooptruss-cosim's own binary (fmus/native_build.py) when a C
#: compiler is there; pythonfmu's binary otherwise.
NATIVE_FMI = (2, 3)


def code_hash(target: type | str, extra: str = "", fmi: int = 2, arrays: bool = False) -> str:
    """Short content hash of what an FMU of this component carries (code, template, adapter).

    ``fmi=2`` gives the hash FMI 2.0 FMUs always had; ``fmi=3`` hashes the FMI 3.0 template instead,
    and ``arrays=True`` (FMI 3 only: vector ports as FMI 3 arrays) gives another hash than the
    default scalars, so the two forms never share a cache entry or a state key.
    """
    _check_arrays(fmi, arrays)
    h = hashlib.sha256()
    for top, (root, files) in code_files(target).items():
        for p in files:
            h.update(f"{top}/{p.relative_to(root)}".encode())
            h.update("{}:{}".format(*_file_digest(p)).encode())  # size and digest of its bytes
    h.update((_HERE / TEMPLATES[_fmi_version(fmi)][0]).read_bytes())
    for shared in SHARED.values():
        h.update((_HERE / shared).read_bytes())
    h.update(Path(__file__).read_bytes())
    h.update((_HERE / "shared_code.py").read_bytes())  # the digests the FMU shares its modules by
    if _fmi_version(fmi) in NATIVE_FMI:
        h.update(native_build.native_token().encode())  # which binary the FMU carries
        h.update(Path(native_build.__file__).read_bytes())  # and how it is packed
    h.update(extra.encode())
    if arrays:
        h.update(b"\0fmi3-arrays")
    return h.hexdigest()[:12]


def _check_arrays(fmi: Any, arrays: bool) -> None:
    """A one-line ComponentError when arrays are asked of an FMI version without them."""
    if arrays and _fmi_version(fmi) != 3:
        raise ComponentError(f"vector ports as arrays are an FMI 3 form; FMI {fmi} FMUs always have "
                             "scalars x[1]..x[n] (build with fmi=3, or without arrays)")


def _rewrite_protocol_imports(text: str, private: str) -> str:
    """``from components.x import y`` -> ``from <private>.x import y`` on the import lines only."""
    tree = ast.parse(text)
    lines = text.splitlines(keepends=True)
    for node in ast.walk(tree):
        if isinstance(node, (ast.Import, ast.ImportFrom)) and any(
                n.split(".")[0] == PROTOCOL for n in _absolute_names(node) if n):
            for ln in range(node.lineno - 1, node.end_lineno):
                lines[ln] = re.sub(rf"\b{PROTOCOL}\b", private, lines[ln])
    return "".join(lines)


def _unit_definitions(cls: type, structural: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    probe = cls(**structural)
    out = {}
    for p in probe.ports.values():
        if p.type == "Real" and p.unit:
            out[p.unit] = parse_unit(p.unit).base_unit_attrib()
    return out


def _fmi_version(fmi: Any) -> int:
    if fmi not in TEMPLATES and str(fmi) not in {str(k) for k in TEMPLATES}:
        raise ComponentError(f"FMI version {fmi!r} cannot be exported; versions are: "
                             f"{', '.join(map(str, TEMPLATES))}")
    return int(fmi)


def build_fmu(target: type | str, out_dir: str | Path = _HERE, structural: Mapping[str, Any] | None = None,
              fmu_name: str | None = None, model_name: str | None = None, fmi: int = 2,
              arrays: bool = False) -> Path:
    """Build the FMU of one component class.

    Parameters
    ----------
    target : type or str
        A :class:`components.base.Component` subclass or ``"package.module:Class"``.
    out_dir : path
        Where the ``.fmu`` is written (created if missing).
    structural : mapping, optional
        Structural parameter values baked into the FMU (they fix port sizes).
    fmu_name : str, optional
        File name (default ``<model_name>.fmu``).
    model_name : str, optional
        The FMU's model name and identifier (default: the class's ``model_name``).
    fmi : {2, 3}
        FMI version: 2.0 with pythonfmu or 3.0 with pythonfmu3; both write vector ports as the
        scalars ``x[1]`` .. ``x[n]`` (what every host reads).
    arrays : bool
        FMI 3 only: vector ports as FMI 3 arrays ``x`` of shape ``(n,)`` instead (String vector
        ports are then refused: pythonfmu3 has no String arrays).

    Returns
    -------
    pathlib.Path
        The written FMU.
    """
    fmi = _fmi_version(fmi)
    _check_arrays(fmi, arrays)
    template_file, builder = TEMPLATES[fmi]
    if fmi == 2:
        FmuBuilder = pythonfmu_builder()
    else:
        try:
            FmuBuilder = importlib.import_module(builder).FmuBuilder
        except ImportError:
            raise ComponentError(f"FMI {fmi} export needs the package {builder.split('.')[0]} "
                                 f"(pip install {builder.split('.')[0]})") from None

    cls = resolve_class(target)
    model = model_name or cls.model_name
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", model):
        raise ComponentError(f"model name {model!r} must be an identifier (it names the FMU's binary)")
    structural = dict(structural or {})
    unknown = set(structural) - set(cls.structural_defaults)
    if unknown:
        raise ComponentError(
            f"{model}: unknown structural parameter(s) {sorted(unknown)}; structural parameters are: "
            f"{', '.join(cls.structural_defaults) or '(none)'}"
        )
    probe = cls(**structural)  # fail early, with the component's own message
    _check_dependencies(probe, model)
    if arrays:
        strings = [p.name for p in probe.ports.values() if p.type == "String" and p.size is not None]
        if strings:
            raise ComponentError(f"{model}: String vector port(s) {strings} cannot be exported to FMI 3 "
                                 "as arrays (pythonfmu3 has no String arrays); export them as scalars")
    structural_json = json.dumps({k: _jsonable(v) for k, v in probe.structural.items()}, sort_keys=True)
    packages = code_files(cls)
    top = next(iter(packages))
    build_id = uuid.uuid4().hex[:12]
    pkg = f"fmu_{top}_{build_id}"
    private = {t: f"fmu_{t}_{build_id}" for t in packages}
    script_module = f"cosim_{model}_{build_id}"
    shared = {marker: f"fmu_{Path(file).stem}_{build_id}" for marker, file in SHARED.items()}
    # every serialised state carries this key; a state of another model, code or structure is refused
    state_key = (f"{model}:{code_hash(cls, fmi=fmi, arrays=arrays)}:"
                 f"{hashlib.sha256(structural_json.encode()).hexdigest()[:12]}")
    rel_module = cls.__module__[len(top) + 1:]

    texts = {f: (_rewrite_protocol_imports(f.read_text(), private[PROTOCOL])
                 if t != PROTOCOL and PROTOCOL in private else f.read_text())
             for t, (_root, files) in packages.items() for f in files}
    shared_code = shared_code_digests(packages, private, texts, lambda f, d, t: _imports_of(f, d, t)[0])
    template = (_HERE / template_file).read_text()
    version = _version()
    units_json = json.dumps(_unit_definitions(cls, probe.structural), sort_keys=True)
    for marker, module in shared.items():
        template = template.replace(marker, module)
    script = (template.replace("SlaveTemplate", model)
              .replace("@PKG@", pkg).replace("@MODULE@", rel_module).replace("@CLASS@", cls.__name__)
              .replace("'@STRUCTURAL@'", repr(structural_json)).replace("'@UNITS@'", repr(units_json))
              .replace("@STATEKEY@", state_key).replace("@ARRAYS@", str(bool(arrays)))
              .replace("'@PRIVATE@'", repr(json.dumps({q: t for t, q in private.items()}, sort_keys=True)))
              .replace("'@SHAREDCODE@'", repr(json.dumps(shared_code, sort_keys=True)))
              .replace("@VERSION@", version).replace("@GENERATOR@", f"hooptruss-cosim {version}"))
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    dest = out_dir / (fmu_name or f"{model}.fmu")
    with tempfile.TemporaryDirectory(prefix="cosim_build_") as tmp:
        tmp = Path(tmp)
        script_path = tmp / f"{script_module}.py"
        script_path.write_text(script)
        shared_paths = []
        for marker, file in SHARED.items():
            shared_paths.append(tmp / f"{shared[marker]}.py")
            shared_paths[-1].write_text((_HERE / file).read_text())
        for t, (root, files) in packages.items():
            for p in files:
                target_path = tmp / private[t] / p.relative_to(root)
                target_path.parent.mkdir(parents=True, exist_ok=True)
                target_path.write_text(texts[p])
        try:
            state = ({"canGetAndSetFMUstate": True, "canSerializeFMUstate": True} if fmi == 2 else
                     {"canGetAndSetFMUState": True, "canSerializeFMUState": True})
            built = FmuBuilder.build_FMU(
                script_path, dest=tmp / "out" if fmi == 3 else dest,
                project_files=[*shared_paths, *(tmp / private[t] for t in packages)],
                canHandleVariableCommunicationStepSize=True, **state,
            )
            if fmi == 3:  # pythonfmu3 writes <model>.fmu into a folder
                shutil.move(str(built), str(dest))
        finally:
            # the builder imported our script and private package: forget them
            for name in list(sys.modules):
                if name == script_module or name in shared.values() \
                        or any(name == q or name.startswith(q + ".") for q in private.values()):
                    del sys.modules[name]
            _unshare(private.values())
            while str(tmp) in sys.path:
                sys.path.remove(str(tmp))
    problem = _missing_binary(dest, model, fmi)
    if problem:
        dest.unlink(missing_ok=True)
        raise ComponentError(f"{model}: the FMU {builder.split('.')[0]} built {problem}; nothing was written")
    if fmi in NATIVE_FMI:  # our own binary in place of pythonfmu's (kept where it cannot be compiled)
        native_build.install(dest, model, fmi, script_module,
                             input_derivative_order=int(cls.input_derivative_order) if cls.interpolates_inputs else 0)
    _add_bytecode(dest)
    return dest


def _unshare(packages: Any) -> None:
    """Take the modules of the build's private ``packages`` out of the process's table of shared
    modules (``fmus/slave_common.py``): the build imported them from a folder it removes."""
    prefixes = tuple(f"{q}." for q in packages)
    for table in (f for f in sys.meta_path if getattr(f, "mark", None) == SHARED_CODE_SCHEME):
        for name in [n for n in table.names if n.startswith(prefixes)]:
            digest = table.names.pop(name)
            module = table.modules.get(digest)
            if module is not None and module.__name__.startswith(prefixes):
                del table.modules[digest]
            table.files[digest] = [f for f in table.files.get(digest, []) if f"{os.sep}{name.split('.')[0]}{os.sep}" not in f]


def _check_dependencies(probe: Component, model: str) -> None:
    """A one-line ComponentError when the component's ``initial_dependencies`` names a wrong port."""
    from .model_structure import input_dependencies

    try:
        input_dependencies(probe)
    except ValueError as exc:
        raise ComponentError(f"{model}: {exc}") from None


def _add_bytecode(fmu: Path) -> None:
    """Pack a hash-checked ``.pyc`` beside each Python source of the FMU's resources.

    A host on this Python version then loads the compiled modules instead of compiling
    every one when it instantiates the FMU (about 2 ms a module); the ``.pyc`` is checked
    against its source's hash, not its time (extraction sets new times), and other
    versions ignore it and compile the source as before.
    """
    import importlib.util
    import py_compile

    with tempfile.TemporaryDirectory(prefix="cosim_pyc_") as tmp, \
            zipfile.ZipFile(fmu, "a", compression=zipfile.ZIP_DEFLATED) as z:
        names = set(z.namelist())
        for name in sorted(names):
            if not (name.startswith("resources/") and name.endswith(".py")):
                continue
            src = Path(tmp, *name.split("/"))
            src.parent.mkdir(parents=True, exist_ok=True)
            src.write_bytes(z.read(name))
            cfile = Path(importlib.util.cache_from_source(str(src)))
            py_compile.compile(str(src), cfile=str(cfile), doraise=True,
                               invalidation_mode=py_compile.PycInvalidationMode.CHECKED_HASH)
            arc = cfile.relative_to(tmp).as_posix()
            if arc not in names:
                z.write(cfile, arc)


def _real_pythonfmu(folder: Path) -> bool:
    """Whether ``folder`` is an installed pythonfmu (with its binaries), not an FMU's private copy."""
    return (folder / "resources" / "binaries").is_dir()


def pythonfmu_builder() -> type:
    """pythonfmu's ``FmuBuilder`` from the installed package, never from an FMU's private copy.

    A pythonfmu FMU carries a copy of pythonfmu without binaries in its
    resources and puts that folder on ``sys.path`` when it loads; if it was the
    first to import pythonfmu, a later build in the same process would use that
    copy and write an FMU without ``binaries/``. Here such a copy is set aside
    (``sys.modules`` and ``sys.path``) and the installed package imported.

    Raises
    ------
    ComponentError
        pythonfmu is not installed.
    """
    mod = sys.modules.get("pythonfmu")
    if mod is not None and getattr(mod, "__file__", None) and not _real_pythonfmu(Path(mod.__file__).parent):
        for name in [n for n in sys.modules if n == "pythonfmu" or n.startswith("pythonfmu.")]:
            del sys.modules[name]  # the FMU's objects keep their own references to the copy
        saved = list(sys.path)
        sys.path[:] = [e for e in sys.path
                       if not ((Path(e or ".") / "pythonfmu" / "__init__.py").is_file()
                               and not _real_pythonfmu(Path(e or ".") / "pythonfmu"))]
        try:
            builder = importlib.import_module("pythonfmu.builder")
        except ImportError as exc:
            raise ComponentError(f"cannot import the installed pythonfmu to build FMUs: {exc}") from None
        finally:
            sys.path[:] = saved
        return builder.FmuBuilder
    try:
        from pythonfmu.builder import FmuBuilder
    except ImportError as exc:
        raise ComponentError(f"building FMUs needs pythonfmu: {exc}") from None
    return FmuBuilder


def _missing_binary(fmu: Path, model: str, fmi: int = 2) -> str | None:
    """What the built ``fmu`` lacks (modelDescription.xml, the binary of this platform), or None."""
    import platform
    import zipfile

    system = {"linux": "linux", "darwin": "darwin", "win32": "win"}.get(sys.platform, sys.platform)
    bits = "64" if sys.maxsize > 2**32 else "32"
    ext = {"linux": ".so", "darwin": ".dylib", "win": ".dll"}.get(system, ".so")
    if fmi == 2:
        want = f"binaries/{system}{bits}/{model}{ext}"
    else:  # FMI 3 platform tuples: <arch>-<os>
        arch = {"amd64": "x86_64", "arm64": "aarch64"}.get(platform.machine().lower(), platform.machine().lower())
        system3 = {"win": "windows"}.get(system, system)
        want = f"binaries/{arch}-{system3}/{model}{ext}"
    try:
        with zipfile.ZipFile(fmu) as z:
            names = set(z.namelist())
    except (OSError, zipfile.BadZipFile) as exc:
        return f"is not a readable archive ({exc})"
    if "modelDescription.xml" not in names:
        return "has no modelDescription.xml"
    if want not in names:
        return (f"has no {want} for this platform ({platform.machine()}); was pythonfmu imported from an "
                "FMU's private copy?")
    return None


def _jsonable(v: Any) -> Any:
    if hasattr(v, "tolist"):
        return v.tolist()
    return v


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("hooptruss-cosim")
    except Exception:
        return "0+unknown"
