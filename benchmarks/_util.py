"""Helpers for the benchmark scripts: machine line and README section updates."""

from __future__ import annotations

import os
import platform
import re
from datetime import date
from pathlib import Path

README = Path(__file__).resolve().parent / "README.md"


def machine() -> str:
    """One line describing where the figures were measured."""
    return (f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
            f"{date.today().isoformat()}")


def run_wall(system, master: str, observers=()) -> float:
    """Wall time of ``system.build(master).run()`` alone (build and initialisation excluded)."""
    import time

    ex = system.build(master, observers=list(observers))
    ex.initialize()
    t = time.perf_counter()
    ex.run()
    wall = time.perf_counter() - t
    ex.terminate()
    return wall


def update_section(title: str, body: str) -> None:
    """Replace (or append) the ``## title`` section of benchmarks/README.md."""
    text = README.read_text() if README.exists() else "# Benchmarks\n\nFigures written by the scripts in this folder; rerun a script to refresh its section.\n"
    block = f"## {title}\n\n{body.strip()}\n"
    pattern = re.compile(rf"^## {re.escape(title)}\n.*?(?=^## |\Z)", re.S | re.M)
    if pattern.search(text):
        text = pattern.sub(block + "\n", text)
    else:
        text = text.rstrip() + "\n\n" + block
    README.write_text(text.rstrip() + "\n")


def save_json(name: str, data: dict) -> Path:
    """Write ``data`` to benchmarks/results/<name>.json (the figures of one benchmark run)."""
    import json

    out = README.parent / "results" / f"{name}.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
    return out
