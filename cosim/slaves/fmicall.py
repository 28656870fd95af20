"""The raw FMI calls as C builtins: a tiny extension module compiled once, with ctypes as the fallback.

A ctypes function pointer converts its four arguments through ctypes' generic
machinery on every call, which costs a few microseconds: more than our own
FMUs' whole get of a vector. ``fmicall.c`` (next to this file) defines
builtins with ``METH_FASTCALL`` taking the same arguments (integer
addresses, floats) and calling the same standard FMI function, each bound
to one function address (:func:`binder`). Nothing else changes: the master
still makes only standard FMI calls, any FMU's binary goes through it.

The module is compiled with the system's C compiler (``sysconfig``'s ``CC``,
else ``cc``) against this Python's headers, into a cache folder keyed by a hash
of the source, the Python version and the compiler
(``$COSIM_NATIVE_CACHE``, else ``~/.cache/hooptruss-cosim/native``, the folder
of the FMUs' own binary). Without a compiler, when compiling fails, or with
``COSIM_FMI_CALLS=ctypes``, :func:`binder` returns None and the callers keep
ctypes' function pointers.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path
from types import ModuleType
from typing import Any, Callable

__all__ = ["binder", "module"]

_SOURCE = Path(__file__).resolve().with_name("fmicall.c")
#: the builtins' indices in fmicall.c's CALLS, by (call, GIL held)
_WHICH = {("getset", True): 0, ("getset", False): 1, ("dostep", True): 2, ("dostep", False): 3}
_LOADED: list[ModuleType | None] = []


def _build() -> Path | None:
    """The compiled module's path (compiled if not cached), or None."""
    if sys.platform == "win32" or not _SOURCE.exists():
        return None
    suffix = sysconfig.get_config_var("EXT_SUFFIX") or ".so"
    include = sysconfig.get_paths()["include"]
    h = hashlib.sha256(_SOURCE.read_bytes())
    h.update(sys.version.encode() + include.encode() + suffix.encode())
    from fmus.native_build import cache_dir, compiler  # the FMU binary's compiler and cache

    folder = cache_dir() / f"fmicall-{h.hexdigest()[:16]}"
    target = folder / f"_fmicall{suffix}"
    if target.exists():
        return target
    cc = compiler()
    if cc is None:
        return None
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=folder, prefix=".build_") as tmp:
            out = Path(tmp) / target.name
            proc = subprocess.run([*cc, "-O2", "-fPIC", "-shared", "-Wall", f"-I{include}", str(_SOURCE),
                                   "-o", str(out)], capture_output=True, text=True, timeout=300)
            if proc.returncode != 0 or not out.exists():
                return None
            os.replace(out, target)
    except (OSError, subprocess.SubprocessError):
        return None
    return target


def module() -> ModuleType | None:
    """The compiled ``_fmicall`` module (built and loaded once per process), or None (see the module docstring)."""
    if not _LOADED:
        mod = None
        if os.environ.get("COSIM_FMI_CALLS", "").strip().lower() != "ctypes":
            path = _build()
            if path is not None:
                try:
                    spec = importlib.util.spec_from_file_location("_fmicall", path)
                    if spec is not None and spec.loader is not None:
                        mod = importlib.util.module_from_spec(spec)
                        spec.loader.exec_module(mod)
                except (ImportError, OSError):
                    mod = None
        _LOADED.append(mod)
    return _LOADED[0]


def binder(call: str, holds_gil: bool) -> Callable[[int], Any] | None:
    """A function turning an FMI function's address into a fast builtin calling it, or None (use ctypes).

    Parameters
    ----------
    call : str
        ``getset`` (``f(component, vr_address, n, buffer_address) -> status``, any
        ``fmi2Get<Type>`` / ``fmi2Set<Type>``) or ``dostep`` (``f(component, t, h, flag) -> status``,
        ``fmi2DoStep``).
    holds_gil : bool
        Keep the GIL during the call (as ctypes' ``PYFUNCTYPE``); else release it (``CFUNCTYPE``).
    """
    mod = module()
    if mod is None:
        return None
    which = _WHICH[(call, bool(holds_gil))]
    bind = mod.bind
    return lambda address: bind(address, which)
