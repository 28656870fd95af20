"""Cost per recorded row of the results writers, and of the CSV on the paper run per macro step.

Prints and saves (benchmarks/README.md, section "Observers: CSV writer"; JSON in
benchmarks/results/bench_observers.json) the time per row of
:class:`cosim.observers.base.CSVWriter` (rows collected in a numpy block, the numbers formatted by
orjson) beside simpler writers, reimplemented here as baselines: a block
writer formatting the whole block by one ``%r`` string format, a per-row writer
(``",".join(map(repr, ...))`` per row), and a pyarrow candidate (``pyarrow.compute.cast``
to string + ``binary_join``, not used: measured slower), for a narrow table (the oscillator: 6
columns) and the paper's (489). Also the in-memory :class:`cosim.observers.base.Table` against a
list of row arrays, the peak memory of a run that keeps its table against one that only
streams, and the paper run (examples/paper/paper.toml, in-process master, ``--paper-stop``
seconds, 489 columns every 10 macro steps, streamed as ``cosim run --csv`` does): the wall per
macro step without a CSV, with CSVWriter and with the ``%r`` block writer, and the writer's own time per
macro step (its ``record`` and ``finish`` calls timed inside the run). Interleaved, best of
``--repeat``; ratios in one run.

    python benchmarks/bench_observers.py [--rows 20000] [--repeat 5] [--mem-steps 100000] [--paper-stop 3]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _util import machine, save_json, update_section  # noqa: E402

from cosim.core.description import RunDescription  # noqa: E402
from cosim.observers.base import CSVWriter, Table  # noqa: E402

PAPER = Path(__file__).resolve().parent.parent / "examples" / "paper" / "paper.toml"


def _Ex(n_cols: int) -> RunDescription:
    """The description of a run of ``n_cols`` columns, as the writers get it."""
    return RunDescription("bench", 0.0, 1.0, 1e-3, 1000, 1, "jacobi",
                          tuple(f"c{i // 3}.x[{i % 3 + 1}]" for i in range(n_cols)))


class PerRowCSV:
    """Baseline per-row writer: every row formatted in Python and written on its own."""

    def __init__(self, path: Path, flush_every: int = 200) -> None:
        self.path, self.flush_every, self._k = path, flush_every, 0

    def start(self, run) -> None:
        self._f = open(self.path, "w", newline="")
        self._f.write(",".join(["time", *run.columns]) + "\n")

    def record(self, n, t, row, text=()) -> None:
        self._f.write(",".join([repr(float(t)), *map(repr, row.tolist())]) + "\n")
        self._k += 1
        if self._k % self.flush_every == 0:
            self._f.flush()

    def finish(self, run, error) -> None:
        self._f.close()


class ReprBlockCSV(CSVWriter):
    """Baseline block writer: the whole block formatted by one ``%r`` string format."""

    def _write(self) -> None:
        if self._k and self._f is not None and not self._text:
            fmt = ",".join(["%r"] * self._buf.shape[1]) + "\r\n"
            data = ((fmt * self._k) % tuple(self._buf[:self._k].ravel().tolist())).encode()
            self._f.write(data)
            self._f.flush()
            self._good = self._f.tell()
            self.saved_until = float(self._buf[self._k - 1, 0])
            self._k = 0


class ArrowCSV(CSVWriter):
    """A candidate not taken: pyarrow's cast of the block to strings, integers given their ".0"
    (as repr and orjson write them, so that no reader takes a column for integers), joined by
    ``binary_join``."""

    def _write(self) -> None:
        import pyarrow as pa
        import pyarrow.compute as pc

        if self._k and self._f is not None and not self._text:
            block = self._buf[:self._k]
            k, w = block.shape
            s = pc.cast(pa.array(block.ravel()), pa.string())
            ints = (block == np.trunc(block)).ravel()
            if ints.any():
                s = pc.replace_with_mask(s, pa.array(ints), pa.array([repr(x) for x in block.ravel()[ints].tolist()]))
            rows = pc.binary_join(pa.ListArray.from_arrays(pa.array(np.arange(0, k * w + 1, w, dtype=np.int32)), s), ",")
            text = pc.binary_join(pa.ListArray.from_arrays(pa.array(np.array([0, k], dtype=np.int32)), rows), "\r\n")
            self._f.write(text[0].as_buffer().to_pybytes() + b"\r\n")
            self._f.flush()
            self._good = self._f.tell()
            self.saved_until = float(block[-1, 0])
            self._k = 0


class Timed:
    """Wraps an observer and adds up the wall time of its ``record`` and ``finish`` calls."""

    def __init__(self, inner) -> None:
        self.inner, self.seconds = inner, 0.0

    def start(self, run) -> None:
        t = time.perf_counter()
        self.inner.start(run)
        self.seconds += time.perf_counter() - t

    def record(self, n, t, row, text=()) -> None:
        t0 = time.perf_counter()
        self.inner.record(n, t, row, text)
        self.seconds += time.perf_counter() - t0

    def finish(self, run, error) -> None:
        t = time.perf_counter()
        self.inner.finish(run, error)
        self.seconds += time.perf_counter() - t


def paper_run(stop: float, make, out: Path) -> tuple[float, float, int]:
    """The paper run, in-process, streamed (``run(table=False)``, as ``cosim run``) with the CSV
    writer ``make(out)`` (None: no CSV). Returns ``(wall of run, writer's own seconds, macro steps)``."""
    from cosim.system.system import System

    s = System.from_toml(PAPER)
    s.stop_time = stop
    obs = [Timed(make(out))] if make is not None else []
    ex = s.build("inprocess", observers=obs)
    ex.start()
    t = time.perf_counter()
    ex.run(table=False)
    wall = time.perf_counter() - t
    ex.terminate()
    return wall, (obs[0].seconds if obs else 0.0), ex.grid.n_steps


class ListTable:
    """Baseline table: a Python list of row arrays."""

    def start(self, run) -> None:
        self._t, self._rows = [], []

    def record(self, n, t, row, text=()) -> None:
        self._t.append(t)
        self._rows.append(row)

    def finish(self, run, error) -> None:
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
        ex.start()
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
    ap.add_argument("--paper-stop", type=float, default=3.0, help="seconds of the paper run (0: skip it)")
    args = ap.parse_args()
    rng = np.random.default_rng(1)
    lines, figures = [], {}
    new, old = "CSV, orjson (CSVWriter)", "CSV, one %r format per block (baseline)"
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "r.csv"
        for n_cols in (6, 489):
            data = rng.standard_normal((64, n_cols)) * 10.0 ** rng.integers(-12, 12, (64, n_cols))
            data[:, ::7] = 0.0  # zeros and integers, as recorded tables have
            data[:, 3::7] = np.round(data[:, 3::7])
            cases = {"CSV per row (baseline)": lambda: PerRowCSV(out), old: lambda: ReprBlockCSV(out),
                     "CSV, pyarrow cast (candidate)": lambda: ArrowCSV(out), new: lambda: CSVWriter(out),
                     "table as list of rows (baseline)": ListTable, "table in numpy blocks (Table)": Table}
            best = {k: float("inf") for k in cases}
            for _ in range(args.repeat):  # interleaved: the machine's load hits every case alike
                for name, make in cases.items():
                    best[name] = min(best[name], per_row_us(make, n_cols, args.rows, data))
            for name, us in best.items():
                lines.append(f"| {n_cols} | {name} | {us:.2f} |")
            for label, a, b in (("CSV %r block / orjson", old, new),
                                ("CSV pyarrow / orjson", "CSV, pyarrow cast (candidate)", new),
                                ("CSV per row / orjson", "CSV per row (baseline)", new),
                                ("table list of rows / blocks", "table as list of rows (baseline)",
                                 "table in numpy blocks (Table)")):
                lines.append(f"| {n_cols} | ratio {label} | {best[a] / best[b]:.2f} |")
            figures[f"us_per_row_{n_cols}"] = best
        paper = []
        if args.paper_stop > 0:
            runs = {"no CSV": None, new: CSVWriter, old: ReprBlockCSV}
            wall = {k: float("inf") for k in runs}
            own = {k: float("inf") for k in runs}
            steps = 0
            for _ in range(args.repeat):
                for name, make in runs.items():
                    w, o, steps = paper_run(args.paper_stop, make, Path(d) / "p.csv")
                    wall[name], own[name] = min(wall[name], w), min(own[name], o)
            for name in runs:
                us, ous = wall[name] / steps * 1e6, own[name] / steps * 1e6
                extra = (wall[name] - wall["no CSV"]) / steps * 1e6
                paper.append(f"| {name} | {us:.1f} | {extra:+.1f} | {ous:.2f} |")
            paper.append(f"| ratio %r block / orjson | | | {own[old] / own[new]:.2f} |")
            figures["paper"] = {"stop_time": args.paper_stop, "steps": steps,
                                "us_per_step_wall": {k: wall[k] / steps * 1e6 for k in runs},
                                "us_per_step_writer": {k: own[k] / steps * 1e6 for k in runs}}
    mem = []
    for keep in (True, False):
        mem.append(f"| run(table={keep}) | {args.mem_steps} | {peak_mib(args.mem_steps, keep):.2f} |")
    cmd = f"python benchmarks/bench_observers.py --rows {args.rows} --repeat {args.repeat} --paper-stop {args.paper_stop:g}"
    body = (f"`{cmd}`; {machine()}; "
            "best of the repeats, interleaved. Microseconds per recorded row, start to finish (the CSV "
            "written and closed, the table turned into arrays); random doubles over 24 decades, every "
            "seventh column zero and another integer. The block writers also quote names and "
            "String values per RFC 4180, which the per-row one did not; the pyarrow candidate is the "
            "cast of the block to strings with integers given their `.0`, joined by `binary_join` "
            "(not used).\n\n"
            "| columns | writer | us per row |\n|---|---|---|\n" + "\n".join(lines))
    if paper:
        body += (f"\n\nThe paper run (examples/paper/paper.toml, in-process master, {args.paper_stop:g} s = "
                 f"{figures['paper']['steps']} macro steps, 489 columns recorded every 10 steps, streamed as "
                 "`cosim run --csv` does): wall per macro step, its difference from the run without a CSV "
                 "(noisy: a few us in a run of hundreds), and the writer's own time per macro step (its "
                 "`record` and `finish` calls timed inside the run; target: at most 1/5 of the %r block "
                 "writer's).\n\n| CSV | wall us/step | vs no CSV | writer us/step |\n|---|---|---|---|\n"
                 + "\n".join(paper))
    body += ("\n\nPeak Python memory (tracemalloc) of an in-process oscillator run (6 columns) writing a CSV, "
             "keeping the table in memory (the Python API's default) or streaming only (what `cosim run` "
             "does):\n\n| run | steps | peak MiB |\n|---|---|---|\n" + "\n".join(mem))
    print(body)
    update_section("Observers: CSV writer", body)
    save_json("bench_observers", {"command": cmd, "machine": machine(), "figures": figures})


if __name__ == "__main__":
    main()
