"""FMUs of catalogued components, built on demand and cached by content.

``--master fmu`` needs an FMU per catalogued component. A prebuilt file in a
given folder (``cosim build --out DIR``) is used when present; otherwise the
FMU is built once into ``$COSIM_FMU_CACHE`` (default
``~/.cache/hooptruss-cosim``) under a key made of the component package's
content hash and the structural parameters, so it is never stale.
"""

from __future__ import annotations

import hashlib
import json
import os
import threading
from pathlib import Path
from typing import Any, Mapping

__all__ = ["fmu_for", "cache_dir"]

_LOCK = threading.Lock()


def cache_dir() -> Path:
    """Folder of the FMU cache."""
    return Path(os.environ.get("COSIM_FMU_CACHE", Path.home() / ".cache" / "hooptruss-cosim"))


def fmu_for(model: str, structural: Mapping[str, Any] | None = None, fmu_dir: Path | None = None) -> Path:
    """Path of an up-to-date FMU for ``model`` with these structural parameters."""
    from fmus.adapter import build_fmu, package_hash

    structural = dict(structural or {})
    if fmu_dir is not None and not structural:
        candidate = Path(fmu_dir) / f"{model}.fmu"
        if candidate.exists():
            return candidate
    key = json.dumps({k: (v.tolist() if hasattr(v, "tolist") else v) for k, v in sorted(structural.items())})
    tag = hashlib.sha256(key.encode()).hexdigest()[:8]
    folder = cache_dir() / package_hash()
    path = folder / f"{model}_{tag}.fmu"
    with _LOCK:
        if not path.exists():
            tmp = build_fmu(model, folder, structural, fmu_name=f".{model}_{tag}.{os.getpid()}.fmu")
            os.replace(tmp, path)
    return path
