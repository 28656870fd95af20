"""Cost per recorded row of the results writers: the block CSV writer against per-row formatting.

Prints and saves (benchmarks/README.md, section "Observers: CSV writer") the time per row of
:class:`cosim.observers.CSVWriter` (rows collected in a numpy block, formatted with one
``%`` per block) and of the per-row writer it replaced (each row
formatted with ``",".join(map(repr, ...))`` and written at once, reimplemented here as the
baseline), for a narrow table (the oscillator: 6 columns) and a wide one (the paper system
records a few hundred). Also the in-memory :class:`cosim.observers.Table` (numpy blocks)
against a list of row arrays, and the peak memory of a run that keeps its table against one
that only streams. Interleaved, best of ``--repeat``; ratios in one run.

    python benchmarks/bench_observers.py [--rows 20000] [--repeat 5] [--mem-steps 100000]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _util import machine, update_section  # noqa: E402

from cosim.observers import CSVWriter, Table  # noqa: E402


class _Ex:
    """The little of an execution the writers read."""

    def __init__(self, n_cols: int) -> None:
        self.columns = [f"c{i // 3}.x[{i % 3 + 1}]" for i in range(n_cols)]
        self.text_columns: list[str] = []
        self.text_row: list[str] = []


class PerRowCSV:
    """The writer before issue 11: every row formatted in Python and written on its own."""

    def __init__(self, path: Path, flush_every: int = 200) -> None:
        self.path, self.flush_every, self._k = path, flush_every, 0

    def start(self, ex) -> None:
        self._f = open(self.path, "w", newline="")
        self._f.write(",".join(["time", *ex.columns]) + "\n")

    def record(self, n, t, row) -> None:
        self._f.write(",".join([repr(float(t)), *map(repr, row.tolist())]) + "\n")
        self._k += 1
        if self._k % self.flush_every == 0:
            self._f.flush()

    def finish(self, ex, error) -> None:
        self._f.close()


class ListTable:
    """The table before issue 11: a Python list of row arrays."""

    def start(self, ex) -> None:
        self._t, self._rows = [], []

    def record(self, n, t, row) -> None:
        self._t.append(t)
        self._rows.append(row)

    def finish(self, ex, error) -> None:
        np.array(self._t), np.array(self._rows)


def per_row_us(make, n_cols: int, rows: int, data: np.ndarray) -> float:
    """Microseconds per recorded row (start to finish) of the observer ``make()``."""
    ex = _Ex(n_cols)
    ob = make()
    t0 = time.perf_counter()
    ob.start(ex)
    for k in range(rows):
        ob.record(k, k * 1e-3, data[k % len(data)].copy())  # a new array per row, as Execution.read_row
    ob.finish(ex, None)
    if isinstance(ob, Table):
        ob.times(), ob.values(n_cols)
    return (time.perf_counter() - t0) / rows * 1e6


def peak_mib(steps: int, keep: bool) -> float:
    """Peak traced memory (MiB) of an oscillator run of ``steps`` steps with a CSV writer."""
    import tracemalloc

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "examples"))
    import oscillator as osc

    with tempfile.TemporaryDirectory() as d:
        ex = osc.make_system(macro_step=1e-3, stop_time=steps * 1e-3).build(
            "inprocess", observers=[CSVWriter(Path(d) / "m.csv")])
        ex.initialize()
        tracemalloc.start()
        ex.run(table=keep)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        ex.terminate()
    return peak / 2**20


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--mem-steps", type=int, default=100000)
    args = ap.parse_args()
    rng = np.random.default_rng(1)
    lines = []
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "r.csv"
        for n_cols in (6, 400):
            data = rng.standard_normal((64, n_cols))
            cases = {"CSV per row (before)": lambda: PerRowCSV(out), "CSV in blocks (CSVWriter)": lambda: CSVWriter(out),
                     "table as list of rows (before)": ListTable, "table in numpy blocks (Table)": Table}
            best = {k: float("inf") for k in cases}
            for _ in range(args.repeat):  # interleaved: the machine's load hits every case alike
                for name, make in cases.items():
                    best[name] = min(best[name], per_row_us(make, n_cols, args.rows, data))
            for name, us in best.items():
                lines.append(f"| {n_cols} | {name} | {us:.2f} |")
            lines.append(f"| {n_cols} | ratio CSV before / blocks | {best['CSV per row (before)'] / best['CSV in blocks (CSVWriter)']:.2f} |")
            lines.append(f"| {n_cols} | ratio table before / blocks | "
                         f"{best['table as list of rows (before)'] / best['table in numpy blocks (Table)']:.2f} |")
    mem = []
    for keep in (True, False):
        mem.append(f"| run(table={keep}) | {args.mem_steps} | {peak_mib(args.mem_steps, keep):.2f} |")
    body = (f"`python benchmarks/bench_observers.py --rows {args.rows} --repeat {args.repeat}`; {machine()}; "
            "best of the repeats, interleaved. Microseconds per recorded row, start to finish (the CSV "
            "written and closed, the table turned into arrays). The block writer also quotes names and "
            "String values per RFC 4180, which the per-row one did not.\n\n"
            "| columns | writer | us per row |\n|---|---|---|\n" + "\n".join(lines)
            + "\n\nPeak Python memory (tracemalloc) of an in-process oscillator run (6 columns) writing a CSV, "
            "keeping the table in memory (the Python API's default) or streaming only (what `cosim run` "
            "does since issue 11):\n\n| run | steps | peak MiB |\n|---|---|---|\n" + "\n".join(mem))
    print(body)
    update_section("Observers: CSV writer", body)


if __name__ == "__main__":
    main()
