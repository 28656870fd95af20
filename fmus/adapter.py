"""Build an FMI 2.0 co-simulation FMU from any component's port declarations.

One generic adapter (``slave_template.py``) serves every component. For each
build we:

1. copy the ``components`` package into a private package named
   ``hooptruss_components_<build id>``, unique to this FMU file, so an FMU
   carries the exact code it runs and two FMUs never share modules in one
   process (not even two builds of the same code, whose folders may be
   extracted and removed independently);
2. write the slave script ``cosim_<Model>_<build id>.py`` from the template
   (its own module name per FMU);
3. let pythonfmu pack script, package and its binary into ``<Model>.fmu``.

Components must import each other only with relative imports for step 1 to
work (checked here).
"""

from __future__ import annotations

import hashlib
import json
import re
import sys
import tempfile
import uuid
from pathlib import Path
from typing import Any, Mapping

import components
from components.catalog import CATALOG
from components.errors import ComponentError

__all__ = ["build_fmu", "build_all", "package_hash"]

_HERE = Path(__file__).resolve().parent
_PKG_DIR = Path(components.__file__).resolve().parent
_ABS_IMPORT = re.compile(r"^\s*(from|import)\s+components(\.|\s|$)", re.M)


def _package_files() -> list[Path]:
    return sorted(p for p in _PKG_DIR.rglob("*.py") if "__pycache__" not in p.parts)


def package_hash(extra: str = "") -> str:
    """Short content hash of the component package (plus ``extra``)."""
    h = hashlib.sha256()
    for p in _package_files():
        h.update(str(p.relative_to(_PKG_DIR)).encode())
        h.update(p.read_bytes())
    h.update(extra.encode())
    return h.hexdigest()[:10]


def _copy_package(dest: Path) -> None:
    for p in _package_files():
        text = p.read_text()
        if _ABS_IMPORT.search(text):
            raise ComponentError(
                f"{p.relative_to(_PKG_DIR.parent)}: imports 'components' absolutely; "
                "components must use relative imports to be packed into an FMU"
            )
        target = dest / p.relative_to(_PKG_DIR)
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(text)


def build_fmu(model: str, out_dir: str | Path = _HERE, structural: Mapping[str, Any] | None = None,
              fmu_name: str | None = None) -> Path:
    """Build the FMU of one catalogued component.

    Parameters
    ----------
    model : str
        Key of :data:`components.catalog.CATALOG` (``"Thermal"``, ...).
    out_dir : path
        Where the ``.fmu`` is written (created if missing).
    structural : mapping, optional
        Structural parameter values baked into the FMU (they fix port sizes).
    fmu_name : str, optional
        File name (default ``<model>.fmu``).

    Returns
    -------
    pathlib.Path
        The written FMU.
    """
    from pythonfmu.builder import FmuBuilder

    try:
        path = CATALOG[model]
    except KeyError:
        raise ComponentError(f"no component model {model!r}; models are: {', '.join(CATALOG)}") from None
    module, cls_name = path.split(":")
    if not module.startswith("components."):
        raise ComponentError(f"{model}: catalogued class {path!r} is not inside the components package")
    rel_module = module[len("components."):]
    # fail early (and with the component's own message) on bad structural parameters
    from components.catalog import load_class

    cls = load_class(model)
    structural = dict(structural or {})
    unknown = set(structural) - set(cls.structural_defaults)
    if unknown:
        raise ComponentError(
            f"{model}: unknown structural parameter(s) {sorted(unknown)}; structural parameters are: "
            f"{', '.join(cls.structural_defaults) or '(none)'}"
        )
    probe = cls(**structural)
    structural_json = json.dumps({k: _jsonable(v) for k, v in probe.structural.items()}, sort_keys=True)
    build_id = uuid.uuid4().hex[:12]
    pkg = f"hooptruss_components_{build_id}"
    script_module = f"cosim_{model}_{build_id}"

    template = (_HERE / "slave_template.py").read_text()
    version = _version()
    script = (template.replace("SlaveTemplate", model)
              .replace("@PKG@", pkg).replace("@MODULE@", rel_module).replace("@CLASS@", cls_name)
              .replace("@STRUCTURAL@", structural_json).replace("@VERSION@", version)
              .replace("@GENERATOR@", f"hooptruss-cosim {version}"))
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    dest = out_dir / (fmu_name or f"{model}.fmu")
    with tempfile.TemporaryDirectory(prefix="cosim_build_") as tmp:
        tmp = Path(tmp)
        script_path = tmp / f"{script_module}.py"
        script_path.write_text(script)
        _copy_package(tmp / pkg)
        try:
            FmuBuilder.build_FMU(
                script_path, dest=dest, project_files=[tmp / pkg],
                canGetAndSetFMUstate=True, canSerializeFMUstate=True,
                canHandleVariableCommunicationStepSize=True,
            )
        finally:
            # the builder imported our script and private package: forget them
            for name in list(sys.modules):
                if name == script_module or name == pkg or name.startswith(pkg + "."):
                    del sys.modules[name]
            while str(tmp) in sys.path:
                sys.path.remove(str(tmp))
    return dest


def build_all(out_dir: str | Path = _HERE, models: list[str] | None = None) -> list[Path]:
    """Build every catalogued component whose module imports (or those named)."""
    out = []
    for model in models or list(CATALOG):
        out.append(build_fmu(model, out_dir))
    return out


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
