"""FMUs of registered models, built on demand and cached by content.

``--master fmu`` needs an FMU per registered model. A prebuilt file in a
given folder (``cosim build --out DIR``, given as ``fmu_dir``) must exist and
match; otherwise the FMU is built once into ``$COSIM_FMU_CACHE`` (default
``~/.cache/hooptruss-cosim``) under a key made of the content hash of exactly
the code the FMU carries (:func:`fmus.adapter.code_hash`) and the structural
parameters, so it is never stale, and editing a module the component does not
import rebuilds nothing.
"""

from __future__ import annotations

import hashlib
import json
import os
import threading
from pathlib import Path
from typing import Any, Mapping

from components.errors import ComponentError

__all__ = ["fmu_for", "cache_dir"]

_LOCK = threading.Lock()


def cache_dir() -> Path:
    """Folder of the FMU cache."""
    return Path(os.environ.get("COSIM_FMU_CACHE", Path.home() / ".cache" / "hooptruss-cosim"))


def fmu_for(model: str, structural: Mapping[str, Any] | None = None, fmu_dir: Path | None = None,
            cls: type | None = None, fmi: int = 2) -> Path:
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
    """
    from fmus.adapter import build_fmu, code_hash

    from .registry import registry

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
        defaults = dict(cls.structural_defaults)
        changed = {k: v for k, v in structural.items() if defaults.get(k) != v}
        if changed:
            raise ComponentError(
                f"--fmu-dir {fmu_dir}: {candidate.name} is built with the default structural parameters "
                f"{defaults}, the system asks for {changed}; drop --fmu-dir to build a matching FMU")
        return candidate
    key = json.dumps({k: (v.tolist() if hasattr(v, "tolist") else v) for k, v in sorted(structural.items())})
    tag = hashlib.sha256(key.encode()).hexdigest()[:8]
    folder = cache_dir() / code_hash(cls, fmi=fmi)
    path = folder / (f"{model}_{tag}.fmu" if fmi == 2 else f"{model}_{tag}_fmi{fmi}.fmu")
    with _LOCK:
        if not path.exists():
            tmp = build_fmu(cls, folder, structural, fmu_name=f".{model}_{tag}.{os.getpid()}.fmu",
                            model_name=model, fmi=fmi)
            os.replace(tmp, path)
    return path
