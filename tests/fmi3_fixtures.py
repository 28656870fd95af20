"""Build the test FMI 3.0 FMUs of tests/data/fmi3 (our own C code) with gcc against fmpy's FMI 3 headers.

Used by tests/test_fmi3.py and tests/test_inspect.py; the tests skip when gcc is missing.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import zipfile
from pathlib import Path

DATA = Path(__file__).resolve().parent / "data" / "fmi3"


def have_gcc() -> bool:
    """Whether a C compiler is on the path."""
    return shutil.which("gcc") is not None


def compile_alltypes(out_dir: Path) -> Path:
    """Compile AllTypes3's shared library into ``out_dir`` (bounded by a timeout)."""
    import fmpy

    inc = Path(fmpy.__file__).parent / "c-code"
    lib = out_dir / "AllTypes3.so"
    subprocess.run(["gcc", "-shared", "-fPIC", "-O1", f"-I{inc}", "-o", str(lib),
                    str(DATA / "alltypes.c"), str(DATA / "stubs.c")], check=True, timeout=120,
                   capture_output=True)
    return lib


def pack(lib: Path, dest: Path, xml: str | None = None) -> Path:
    """An FMU of the compiled library with the model description (or ``xml`` instead)."""
    from fmpy import platform_tuple

    xml = (DATA / "modelDescription.xml").read_text() if xml is None else xml
    with zipfile.ZipFile(dest, "w") as z:
        z.writestr("modelDescription.xml", xml)
        z.write(lib, f"binaries/{platform_tuple}/AllTypes3.so")
    return dest


def variant(xml_edit: dict[str, str]) -> str:
    """The model description with each regex ``pattern -> replacement`` applied once."""
    xml = (DATA / "modelDescription.xml").read_text()
    for pat, rep in xml_edit.items():
        xml, n = re.subn(pat, rep, xml, count=1)
        assert n == 1, pat
    return xml
