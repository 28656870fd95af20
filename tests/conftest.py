"""Shared fixtures: a private FMU cache per test session, the C test FMU."""

from __future__ import annotations

import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DATA = Path(__file__).resolve().parent / "data"


@pytest.fixture(scope="session", autouse=True)
def _fmu_cache(tmp_path_factory):
    """Build FMUs into a fresh cache for this session (never a stale user cache)."""
    old = os.environ.get("COSIM_FMU_CACHE")
    os.environ["COSIM_FMU_CACHE"] = str(tmp_path_factory.mktemp("fmucache"))
    os.environ.setdefault("RERUN", "on")
    yield
    if old is None:
        os.environ.pop("COSIM_FMU_CACHE", None)
    else:
        os.environ["COSIM_FMU_CACHE"] = old


@pytest.fixture(scope="session")
def c_fmu(tmp_path_factory) -> Path:
    """A third-party FMI 2.0 CS FMU compiled here from C (tests/data/cfmu)."""
    import fmpy

    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler on this machine")
    include = Path(fmpy.__file__).parent / "c-code"
    out = tmp_path_factory.mktemp("cfmu")
    so = out / "lag.so"
    subprocess.run([cc, "-shared", "-fPIC", "-O2", f"-I{include}", str(DATA / "cfmu" / "lag.c"),
                    "-o", str(so), "-lm"], check=True, capture_output=True)
    fmu = out / "Lag.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.write(DATA / "cfmu" / "modelDescription.xml", "modelDescription.xml")
        z.write(so, "binaries/linux64/lag.so")
        z.write(DATA / "cfmu" / "lag.c", "sources/lag.c")
    return fmu


@pytest.fixture(scope="session")
def oscillator_toml() -> Path:
    return ROOT / "examples" / "oscillator.toml"
