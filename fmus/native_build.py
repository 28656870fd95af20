"""hooptruss-cosim's own FMU binary: compiled once per C sources and Python, then put into FMUs.

The C sources are in ``fmus/native``: ``fmi2.c`` and ``fmi3.c`` are the FMU's binary
(``binaries/<platform>/<Model>.so``, no Python symbol in it), ``bridge.c`` the Python C-API
part, compiled against the build Python's ``Python.h`` and packed as
``resources/cosim_bridge.so``. ``resources/cosim_native.txt`` records what the binary needs
to find the model and a Python: the slave module and class, this Python's executable (a
venv's ``python``, so a started interpreter has the venv's ``sys.path``), its libpython and
sonames to try, and its version.

Both objects are compiled with the system's C compiler (``sysconfig``'s ``CC``, else ``cc``)
into a cache folder keyed by a hash of the C sources, the Python version and the compiler
(:func:`cache_dir`). Without a compiler (or with ``COSIM_FMU_BINARY=pythonfmu``) the FMU keeps
pythonfmu's binary, with a one-line notice.
"""

from __future__ import annotations

import hashlib
import os
import re
import shlex
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from pathlib import Path

__all__ = ["SOURCES", "TOOL", "binaries", "cache_dir", "compiler", "declare_input_derivatives", "install", "native_token",
           "python_record"]

_NATIVE = Path(__file__).resolve().parent / "native"
#: The C sources of the binary and the bridge.
SOURCES = ("bridge.h", "loader.h", "bridge.c", "fmi2.c", "fmi3.c")
#: File names inside an FMU.
BRIDGE = "cosim_bridge.so"
RECORD = "cosim_native.txt"
_NOTICED: set[str] = set()


def compiler() -> list[str] | None:
    """The C compiler command (``sysconfig``'s ``CC``, else ``cc``), or None when there is none."""
    cc = shlex.split(sysconfig.get_config_var("CC") or "")
    if cc and shutil.which(cc[0]):
        return cc
    found = shutil.which("cc")
    return [found] if found else None


def _digest() -> str:
    h = hashlib.sha256()
    for name in SOURCES:
        path = _NATIVE / name
        if path.exists():
            h.update(name.encode() + b"\0" + path.read_bytes())
    h.update(sys.version.encode())
    h.update(str(sysconfig.get_paths()["include"]).encode())
    h.update(" ".join(compiler() or ["none"]).encode())
    return h.hexdigest()[:16]


def cache_dir() -> Path:
    """Where compiled binaries are kept: ``$COSIM_NATIVE_CACHE``, else ``~/.cache/hooptruss-cosim/native``."""
    env = os.environ.get("COSIM_NATIVE_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "hooptruss-cosim" / "native"


def _wanted() -> bool:
    return os.environ.get("COSIM_FMU_BINARY", "native").strip().lower() != "pythonfmu"


def native_token() -> str:
    """What the binary of a new FMU will be (an FMU cache key part): the sources' hash, or ``pythonfmu``."""
    if not _wanted() or compiler() is None or sys.platform != "linux":
        return "pythonfmu"
    return "native-" + _digest()


def _compile(cmd: list[str]) -> str | None:
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return str(exc)
    if proc.returncode != 0:
        return (proc.stderr or proc.stdout).strip().splitlines()[-1] if (proc.stderr or proc.stdout) else "failed"
    return None


def binaries(fmi: int) -> tuple[Path, Path] | None:
    """The compiled FMU binary of FMI version ``fmi`` and the bridge, compiled if not cached.

    Returns None (after a one-line notice on stderr) when there is no C compiler, the
    platform is not Linux, or compiling fails.
    """
    if not _wanted():
        return None
    cc = compiler()
    if cc is None or sys.platform != "linux":
        _notice("no C compiler found" if cc is None else f"platform {sys.platform} is not supported")
        return None
    folder = cache_dir() / _digest()
    loader, bridge = folder / f"fmi{fmi}.so", folder / BRIDGE
    if loader.exists() and bridge.exists():
        return loader, bridge
    folder.mkdir(parents=True, exist_ok=True)
    flags = ["-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-Wall"]
    include = sysconfig.get_paths()["include"]
    with tempfile.TemporaryDirectory(dir=folder, prefix=".build_") as tmp:
        jobs = []
        if not loader.exists():
            jobs.append((loader, [*cc, *flags, str(_NATIVE / f"fmi{fmi}.c"), "-o", str(Path(tmp) / loader.name),
                                  "-ldl", "-lpthread"]))
        if not bridge.exists():
            jobs.append((bridge, [*cc, *flags, f"-I{include}", str(_NATIVE / "bridge.c"), "-o",
                                  str(Path(tmp) / bridge.name)]))
        for dest, cmd in jobs:
            error = _compile(cmd)
            if error:
                _notice(f"compiling {dest.name} failed ({error})")
                return None
            os.replace(Path(tmp) / dest.name, dest)
    return loader, bridge


def _notice(why: str) -> None:
    if why not in _NOTICED:
        _NOTICED.add(why)
        print(f"notice: {why}: FMUs carry pythonfmu's binary (plain C hosts need libpython preloaded)",
              file=sys.stderr)


def python_record(module: str, cls: str) -> str:
    """The text of ``resources/cosim_native.txt``: the model's slave and this Python's whereabouts."""
    libdir = sysconfig.get_config_var("LIBDIR") or ""
    names = [n for n in (sysconfig.get_config_var("INSTSONAME"), sysconfig.get_config_var("LDLIBRARY"),
                         f"libpython{sys.version_info[0]}.{sys.version_info[1]}.so") if n and ".so" in n]
    names = list(dict.fromkeys(names))
    libpython = next((str(Path(libdir) / n) for n in names if (Path(libdir) / n).exists()), "")
    fields = {
        "module": module, "cls": cls, "bridge": BRIDGE,
        "executable": sys.executable,
        "libpython": libpython,
        "sonames": " ".join(names),
        "version": f"{sys.version_info[0]}.{sys.version_info[1]}",
    }
    return "".join(f"{k}={v}\n" for k, v in fields.items())


#: The tool annotation naming the highest input derivative order an FMU takes (FMI 2.0 has no
#: attribute for it; cosim.slaves.fmi2 reads it): ``<Tool name=TOOL><InputDerivatives maxOrder=n/>``.
TOOL = "hooptruss-cosim"


def declare_input_derivatives(xml: str, max_order: int) -> str:
    """``modelDescription.xml`` text declaring input derivatives up to order ``max_order`` (FMI 2.0).

    ``canInterpolateInputs="true"`` on ``<CoSimulation>`` and, in ``<VendorAnnotations>``,
    ``<Tool name="hooptruss-cosim"><InputDerivatives maxOrder="n"/></Tool>``. Only for an FMU
    carrying our binary, whose ``fmi2SetRealInputDerivatives`` reaches the component
    (pythonfmu's answers with an error). ``maxOutputDerivativeOrder`` stays 0: no FMU of ours
    gives output derivatives.

    Raises
    ------
    ValueError
        The text has no ``<CoSimulation>`` or ``<ModelVariables>`` element, or ``max_order < 1``.
    """
    if isinstance(max_order, bool) or not isinstance(max_order, int) or max_order < 1:
        raise ValueError(f"input derivative order {max_order!r}: expected an integer >= 1")
    head, sep, tail = xml.partition("<CoSimulation")
    if not sep or not tail[:1].isspace():
        raise ValueError("modelDescription.xml has no <CoSimulation> element")
    tag, end, rest = tail.partition(">")
    tag = re.sub(r'\s+canInterpolateInputs\s*=\s*("[^"]*"|\'[^\']*\')', "", tag)  # pythonfmu writes "false"
    xml = f'{head}<CoSimulation canInterpolateInputs="true"{tag}{end}{rest}'
    tool = f'<Tool name="{TOOL}"><InputDerivatives maxOrder="{max_order}"/></Tool>'
    if "<VendorAnnotations>" in xml:
        return xml.replace("<VendorAnnotations>", f"<VendorAnnotations>{tool}", 1)
    head, sep, tail = xml.partition("<ModelVariables")
    if not sep:
        raise ValueError("modelDescription.xml has no <ModelVariables> element")
    return f"{head}<VendorAnnotations>{tool}</VendorAnnotations>\n\t{sep}{tail}"


def install(fmu: Path, model: str, fmi: int, module: str, input_derivative_order: int = 0) -> bool:
    """Replace pythonfmu's binary in ``fmu`` by ours (and add the bridge and the record).

    ``input_derivative_order``: the highest input derivative order the component takes (0:
    it takes none); an FMI 2.0 FMU then declares ``canInterpolateInputs`` and the order
    (:func:`declare_input_derivatives`), which only our binary implements. FMI 3.0 has no input derivatives for co-simulation
    (``fmi3SetInputDerivatives`` does not exist; inputs between communication points go
    through Intermediate Update Mode): nothing is declared there.

    Returns False, leaving the FMU as it is, when the binary cannot be had (see :func:`binaries`).
    """
    built = binaries(fmi)
    if built is None:
        return False
    loader, bridge = built
    binary = f"binaries/linux64/{model}.so" if fmi == 2 else f"binaries/x86_64-linux/{model}.so"
    tmp = fmu.with_name(f".{fmu.name}.native.tmp")
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            if info.filename in (binary, f"resources/{BRIDGE}", f"resources/{RECORD}"):
                continue
            data = src.read(info.filename)
            if info.filename == "modelDescription.xml" and input_derivative_order and fmi == 2:
                data = declare_input_derivatives(data.decode("utf-8"), input_derivative_order).encode("utf-8")
            dst.writestr(info, data)
        dst.write(loader, binary)
        dst.write(bridge, f"resources/{BRIDGE}")
        dst.writestr(f"resources/{RECORD}", python_record(module, model))
    os.replace(tmp, fmu)
    return True
