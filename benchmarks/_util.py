"""Helpers for the benchmark scripts: machine line and README section updates."""

from __future__ import annotations

import os
import platform
import re
from pathlib import Path

README = Path(__file__).resolve().parent / "README.md"


def machine() -> str:
    """One line describing where the figures were measured (the commit dates them: git log)."""
    return f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}"


def child_env(root: Path) -> dict:
    """The environment of a timed ``cosim`` child process: ``root`` on ``PYTHONPATH``, and Python's
    bytecode cache on as a user's Python has it (``PYTHONDONTWRITEBYTECODE`` dropped: with it, every
    start compiles the master's and the components' modules again, in process and with FMUs alike)."""
    env = {**os.environ, "PYTHONPATH": str(root)}
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def run_wall(system, master: str, observers=()) -> float:
    """Wall time of ``system.build(master).run()`` alone (build and initialisation excluded)."""
    import time

    ex = system.build(master, observers=list(observers))
    ex.start()
    t = time.perf_counter()
    ex.run()
    wall = time.perf_counter() - t
    ex.terminate()
    return wall


def best_call_us(f, number: int = 2000, repeat: int = 15) -> float:
    """Best time of one call of ``f`` in microseconds, over ``repeat`` batches of ``number`` calls."""
    import time

    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        for _ in range(number):
            f()
        best = min(best, time.perf_counter() - t)
    return best / number * 1e6


def live_template_slave(component_class: str):
    """The live slave-template object (made by an FMU's binary in this process) whose component is of this class.

    Found with :mod:`gc`: the benchmarks that time the template's Python methods
    directly, beside the FMI calls into the same instance.
    """
    import gc

    for o in gc.get_objects():
        if hasattr(type(o), "_fmu_state_to_bytes") and type(getattr(o, "_c", None)).__name__ == component_class:
            return o
    raise SystemExit(f"no live FMU slave of {component_class} in this process")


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


def best_interleaved(timed, make, keys, repeat: int) -> dict:
    """Per key, the best (start-up, wall) of ``timed(make, key)`` over ``repeat`` interleaved rounds, with the last call count.

    ``timed`` returns ``(start_up_s, wall_s, calls)``; the keys alternate within each round so a
    change of machine load hits them alike.
    """
    best = {k: (1e9, 1e9, 0) for k in keys}
    for _ in range(repeat):
        for k in keys:
            got = timed(make, k)
            b = best[k]
            best[k] = (min(b[0], got[0]), min(b[1], got[1]), got[2])
    return best
