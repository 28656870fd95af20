"""Parameter studies and Monte Carlo runs of a system on Dask (``cosim sweep``).

A :class:`Study` runs one system many times, each *run* with other values of
some parameters, and keeps one row per run: the parameter values, the metrics
computed from the run's results, whether it worked (``status`` ``ok``,
``failed`` with a one-line ``error``, or ``lost`` when its worker died or the
study was stopped), its wall time and the worker that ran it::

    from cosim.study import Study
    st = Study("examples/oscillator.toml",
               parameters={"mass1.m": [0.5, 1.0, 2.0], "mass1.kc": {"distribution": "uniform",
                                                                     "low": 1.0, "high": 9.0}},
               metrics={"x1_max": "max(mass1.x)", "x2_rms": {"stat": "rms", "of": "mass2.x"}},
               samples=4, seed=1, overrides={"stop_time": 2.0, "master": "inprocess"})
    df = st.run()                  # a LocalCluster for the call; or st.run(client=Client(...))
    df = st.run_serial()           # the same runs one by one in this process

Varied values: ``component.parameter`` (or ``system.stop_time``,
``system.macro_step``, ``system.algorithm``, ``system.start_time``,
``system.record_every``) given as a list or a range (``start``, ``stop`` and
``num`` with ``scale = "linear"|"log"``, or ``step``) make a grid (the
Cartesian product of every grid axis); a ``distribution`` (``normal`` mean/std,
``uniform`` low/high, ``lognormal`` mean/sigma of the logarithm) is sampled
``samples`` times by ``sampling = "monte_carlo"`` (default) or
``"latin_hypercube"`` from ``seed``; with both, every grid point gets the same
samples. A run is identified by a stable hash of its values (``run_id``),
which is how ``resume`` skips finished runs.

Metrics: ``stat(comp.var)`` with ``stat`` one of :data:`STATS` over the
recorded samples; a vector port is reduced at every sample to its max-norm
(largest absolute element) first; ``time_above`` needs a ``threshold``. Or a
function ``pkg.mod:func`` called with the :class:`~cosim.core.execution.RunResult`
and returning a float.

Execution: each run is one task on a ``dask.distributed`` cluster (a
``LocalCluster`` of single-threaded worker processes on 127.0.0.1 by default),
one co-simulation per worker process at a time. With the FMU master, the FMUs
are built once in the calling process (the content-addressed cache of
:mod:`cosim.slaves.cache`) and their bytes are shipped to every worker with
``Client.scatter(broadcast=True)``; a worker writes each under its SHA-256,
checks it and runs exactly that file, so every worker runs the same bytes and
the workers never build. The workers must run the same component code as the
client: each run checks the code hash of every model it uses and fails with
a message if it differs. A worker process that loaded FMUs leaves through
:func:`cosim.slaves.fmu.exit_without_teardown` (pythonfmu 0.7.0's teardown abort).

Rows are written as they complete (Parquet, CSV on request; rewritten
atomically at most every ``flush_s`` seconds and at the end, Ctrl-C included),
and the file carries a fingerprint of the system, the overrides and the
metrics, so that resuming a different study into it is refused.
"""

from __future__ import annotations

import copy
import hashlib
import importlib
import itertools
import json
import math
import os
import re
import sys
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from components.base import split_element
from components.errors import ComponentError, CosimError
from cosim.errors import one_line

__all__ = ["Study", "StudyError", "Metric", "Axis", "Distribution", "STATS", "DISTRIBUTIONS", "SYSTEM_KEYS",
           "run_point", "run_point_isolated", "run_process", "stop_run_process", "run_id", "plot_results",
           "local_cluster"]

#: Built-in statistics of a metric over the recorded samples.
STATS = ("max", "min", "final", "rms", "mean", "time_above")
#: Distributions of Monte Carlo parameters and their arguments.
DISTRIBUTIONS = {"normal": ("mean", "std"), "uniform": ("low", "high"), "lognormal": ("mean", "sigma")}
#: System settings a study may override or vary as ``system.<key>``.
SYSTEM_KEYS = ("start_time", "stop_time", "macro_step", "algorithm", "record_every")
SAMPLINGS = ("monte_carlo", "latin_hypercube")
MASTERS = ("fmu", "inprocess")
RESULT_COLUMNS = ("status", "error", "wall_s", "worker")


class StudyError(CosimError, ValueError):
    """A study is inconsistent (bad study file, unknown parameter or metric, unreachable scheduler)."""


# --------------------------------------------------------------------------- parameters
@dataclass
class Axis:
    """A grid axis: the values one parameter takes (``targets``: where it is set)."""

    name: str
    values: list[Any]
    targets: tuple[str, ...] = ()


@dataclass
class Distribution:
    """A Monte Carlo parameter: ``kind`` of :data:`DISTRIBUTIONS` with its arguments."""

    name: str
    kind: str
    args: dict[str, float]
    targets: tuple[str, ...] = ()

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """Values at the probabilities ``u`` in (0, 1) (inverse CDF)."""
        from scipy.special import ndtri

        a = self.args
        if self.kind == "uniform":
            return a["low"] + u * (a["high"] - a["low"])
        if self.kind == "normal":
            return a["mean"] + a["std"] * ndtri(u)
        return np.exp(a["mean"] + a["sigma"] * ndtri(u))


def _number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _parse_parameter(name: str, spec: Any) -> Axis | Distribution:
    """One entry of ``parameters``: a list, a range table or a distribution table."""
    if isinstance(name, str) and name.count(".") < 1:
        raise StudyError(f"parameter {name!r}: expected 'component.parameter' or 'system.<key>'")
    also: tuple[str, ...] = ()
    if isinstance(spec, (Axis, Distribution)):
        return spec
    if isinstance(spec, Mapping):
        spec = dict(spec)
        also = spec.pop("also", ())
        if isinstance(also, str):
            also = (also,)
        if not (isinstance(also, (list, tuple)) and all(isinstance(a, str) and "." in a for a in also)):
            raise StudyError(f"parameter {name!r}: 'also' must be a list of 'component.parameter' names")
        also = tuple(also)
    targets = (name, *also)
    if isinstance(spec, (list, tuple, np.ndarray)):
        values = [v.item() if hasattr(v, "item") else v for v in spec]
        if not values:
            raise StudyError(f"parameter {name!r}: empty list of values")
        return _axis(name, values, targets)
    if not isinstance(spec, dict):
        raise StudyError(f"parameter {name!r}: expected a list of values, a range {{start, stop, num}} or "
                         f"a distribution {{distribution = ...}}, got {spec!r}")
    if "values" in spec:
        bad = set(spec) - {"values"}
        if bad:
            raise StudyError(f"parameter {name!r}: unknown key(s) {sorted(bad)} beside 'values'")
        v = spec["values"]
        if not isinstance(v, (list, tuple)) or not v:
            raise StudyError(f"parameter {name!r}: 'values' must be a non-empty list, got {v!r}")
        return _axis(name, list(v), targets)
    if "distribution" in spec:
        kind = spec.pop("distribution")
        if kind not in DISTRIBUTIONS:
            raise StudyError(f"parameter {name!r}: unknown distribution {kind!r}; distributions are: "
                             f"{', '.join(DISTRIBUTIONS)}")
        need = DISTRIBUTIONS[kind]
        if set(spec) != set(need):
            raise StudyError(f"parameter {name!r}: a {kind} distribution takes {', '.join(need)}, got "
                             f"{', '.join(sorted(spec)) or 'nothing'}")
        if not all(_number(spec[k]) for k in need):
            raise StudyError(f"parameter {name!r}: {kind} arguments must be finite numbers, got {spec}")
        args = {k: float(spec[k]) for k in need}
        if (kind == "uniform" and not args["high"] > args["low"]) or \
                (kind == "normal" and not args["std"] > 0) or (kind == "lognormal" and not args["sigma"] > 0):
            raise StudyError(f"parameter {name!r}: empty range: {kind} {args} (need high > low, std > 0, sigma > 0)")
        return Distribution(name, kind, args, targets)
    if "start" in spec:
        bad = set(spec) - {"start", "stop", "num", "step", "scale"}
        if bad:
            raise StudyError(f"parameter {name!r}: unknown range key(s) {sorted(bad)}; a range takes start, "
                             "stop and num (scale linear|log) or step")
        start, stop = spec.get("start"), spec.get("stop")
        if not (_number(start) and _number(stop)):
            raise StudyError(f"parameter {name!r}: range start and stop must be finite numbers, got {start!r}, {stop!r}")
        scale = spec.get("scale", "linear")
        if scale not in ("linear", "log"):
            raise StudyError(f"parameter {name!r}: scale must be 'linear' or 'log', got {scale!r}")
        if ("num" in spec) == ("step" in spec):
            raise StudyError(f"parameter {name!r}: a range takes exactly one of 'num' and 'step'")
        if "num" in spec:
            num = spec["num"]
            if not isinstance(num, int) or isinstance(num, bool) or num < 1 or (num > 1 and start == stop):
                raise StudyError(f"parameter {name!r}: empty range (num = {num!r}, start {start!r}, stop {stop!r})")
            if scale == "log":
                if start <= 0 or stop <= 0:
                    raise StudyError(f"parameter {name!r}: a log range needs start and stop > 0")
                values = np.geomspace(start, stop, num)
            else:
                values = np.linspace(start, stop, num)
            values[0], values[-1] = start, stop  # the ends exactly as written
        else:
            step = spec["step"]
            if scale != "linear":
                raise StudyError(f"parameter {name!r}: 'step' ranges are linear")
            if not _number(step) or step == 0 or (stop - start) / step < 0:
                raise StudyError(f"parameter {name!r}: empty range from {start!r} to {stop!r} by {step!r}")
            n = int(math.floor((stop - start) / step + 1e-9)) + 1
            values = start + step * np.arange(n)
            if all(isinstance(x, int) for x in (start, stop, step)):
                return _axis(name, [int(v) for v in values], targets)
        return _axis(name, [float(v) for v in values], targets)
    raise StudyError(f"parameter {name!r}: expected 'values', a range ('start', 'stop', 'num') or a "
                     f"'distribution', got keys {sorted(spec)}")


def _axis(name: str, values: list[Any], targets: tuple[str, ...]) -> Axis:
    for v in values:
        if not (isinstance(v, (str, bool)) or _number(v)):
            raise StudyError(f"parameter {name!r}: value {v!r} is not a finite number, a string or a boolean")
    if len({json.dumps(v) for v in values}) != len(values):
        raise StudyError(f"parameter {name!r}: duplicate values in {values}")
    return Axis(name, values, targets)


def run_id(point: Mapping[str, Any]) -> str:
    """Stable hash of one run's parameter values (16 hex digits; floats by their exact repr)."""
    text = json.dumps({k: point[k] for k in sorted(point)}, sort_keys=True, allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


# --------------------------------------------------------------------------- metrics
_SHORT = re.compile(r"^\s*([a-z_]+)\s*\(\s*([^,()]+?)\s*(?:,\s*([^()]+?)\s*)?\)\s*$")


@dataclass
class Metric:
    """One number per run: a built-in statistic of a recorded variable, or a user function.

    ``stat`` is one of :data:`STATS` applied to ``of`` (``comp.var``,
    ``comp.port`` reduced to its max-norm over elements, or ``comp.port[i]``);
    ``function`` is an import path ``pkg.mod:func`` taking the
    :class:`~cosim.core.execution.RunResult`.
    """

    name: str
    stat: str | None = None
    of: str | None = None
    threshold: float | None = None
    function: str | None = None

    @classmethod
    def parse(cls, name: str, spec: Any) -> "Metric":
        """From ``"max(comp.var)"``, ``"time_above(comp.var, 300)"``, ``"pkg.mod:func"`` or a table."""
        if isinstance(spec, Metric):
            return spec
        if isinstance(spec, str):
            m = _SHORT.match(spec)
            if m:
                stat, of, thr = m.groups()
                spec = {"stat": stat, "of": of}
                if thr is not None:
                    try:
                        spec["threshold"] = float(thr)
                    except ValueError:
                        raise StudyError(f"metric {name!r}: threshold {thr!r} is not a number") from None
            elif ":" in spec:
                spec = {"function": spec.strip()}
            else:
                raise StudyError(f"metric {name!r}: unknown metric {spec!r}; expected stat(comp.var) with stat "
                                 f"one of {', '.join(STATS)}, or a function 'pkg.mod:func'")
        if not isinstance(spec, Mapping):
            raise StudyError(f"metric {name!r}: expected a string or a table, got {spec!r}")
        bad = set(spec) - {"stat", "of", "threshold", "function"}
        if bad:
            raise StudyError(f"metric {name!r}: unknown key(s) {sorted(bad)}; keys are stat, of, threshold, function")
        if "function" in spec:
            if set(spec) != {"function"} or not isinstance(spec["function"], str) or ":" not in spec["function"]:
                raise StudyError(f"metric {name!r}: 'function' is an import path 'pkg.mod:func' and comes alone")
            return cls(name, function=spec["function"])
        stat, of = spec.get("stat"), spec.get("of")
        if stat not in STATS:
            raise StudyError(f"metric {name!r}: unknown metric {stat!r}; stats are: {', '.join(STATS)} "
                             "(or a function 'pkg.mod:func')")
        if not isinstance(of, str) or "." not in of:
            raise StudyError(f"metric {name!r}: 'of' must name a recorded variable 'component.variable', got {of!r}")
        thr = spec.get("threshold")
        if (stat == "time_above") != (thr is not None):
            raise StudyError(f"metric {name!r}: 'threshold' is needed by time_above and only by it")
        if thr is not None and not _number(thr):
            raise StudyError(f"metric {name!r}: threshold must be a finite number, got {thr!r}")
        return cls(name, stat, of.strip(), None if thr is None else float(thr))

    def describe(self) -> str:
        """The metric as written in a study file."""
        if self.function:
            return self.function
        thr = f", {self.threshold!r}" if self.threshold is not None else ""
        return f"{self.stat}({self.of}{thr})"

    def load(self) -> Callable[[Any], float]:
        """The user function (imported now)."""
        module, _, func = self.function.partition(":")
        try:
            return getattr(importlib.import_module(module), func)
        except (ImportError, AttributeError) as exc:
            raise StudyError(f"metric {self.name!r}: cannot import {self.function!r}: {exc}") from None

    def columns(self, columns: Sequence[str]) -> list[int]:
        """Indices of the recorded columns this metric reads."""
        of = self.of
        idx = [i for i, c in enumerate(columns) if c == of or (c.startswith(of + "[") and "[" not in of)]
        return idx

    def compute(self, result: Any) -> float:
        """The metric of one run's :class:`~cosim.core.execution.RunResult`."""
        if self.function:
            return float(self.load()(result))
        idx = self.columns(result.columns)
        if not idx:
            raise StudyError(f"metric {self.name!r}: {self.of} was not recorded")
        v = np.asarray(result.values[:, idx], dtype=float)
        s = v[:, 0] if len(idx) == 1 and result.columns[idx[0]] == self.of else np.abs(v).max(axis=1)
        if self.stat == "max":
            return float(s.max())
        if self.stat == "min":
            return float(s.min())
        if self.stat == "final":
            return float(s[-1])
        if self.stat == "mean":
            return float(s.mean())
        if self.stat == "rms":
            return float(np.sqrt(np.mean(s * s)))
        t = np.asarray(result.time, dtype=float)  # time_above: left-rectangle rule on the recorded grid
        return float(np.sum(np.diff(t)[s[:-1] > self.threshold]))


# --------------------------------------------------------------------------- one run (on a worker)
_CODE_HASHES: dict[type, str] = {}
_VERIFIED: set[str] = set()
_EXIT_HOOK: list[bool] = []


def _code_hash(cls: type) -> str:
    if cls not in _CODE_HASHES:
        from fmus.adapter import code_hash

        _CODE_HASHES[cls] = code_hash(cls)
    return _CODE_HASHES[cls]


def _structural_key(model: str, structural: Mapping[str, Any]) -> str:
    return model + json.dumps({k: (v.tolist() if hasattr(v, "tolist") else v) for k, v in sorted(structural.items())})


def _materialize(sha: str, name: str, data: bytes | str | Path) -> Path:
    """The shipped FMU as a file on this machine, verified against its SHA-256."""
    if isinstance(data, (str, Path)):  # a local file (serial runs, or the client's own cache)
        path = Path(data)
    else:
        from cosim.slaves.cache import cache_dir

        folder = cache_dir() / "shipped" / sha[:16]
        path = folder / name
        if not path.exists():
            folder.mkdir(parents=True, exist_ok=True)
            tmp = folder / f".{name}.{os.getpid()}"
            tmp.write_bytes(data)
            os.replace(tmp, path)
    if str(path) not in _VERIFIED:
        got = hashlib.sha256(path.read_bytes()).hexdigest()
        if got != sha:
            raise ComponentError(f"shipped FMU {name}: SHA-256 {got[:12]} differs from the client's {sha[:12]}")
        _VERIFIED.add(str(path))
    return path


class _ShippedResolver:
    """Registered models as the FMUs the client built and shipped (never built here)."""

    def __init__(self, fmus: Mapping[str, Path]) -> None:
        self.fmus = fmus

    def resolve(self, spec: Any, master: str, fmu_dir: Path | None) -> Any:
        if spec.model is None or master != "fmu":
            return None
        from cosim.core.execution import Member
        from cosim.registry import registry
        from cosim.slaves.fmi2 import FMUSlave

        entry = registry.model(spec.model)
        structural, rest = entry.load().split_structural(spec.parameters)
        key = _structural_key(entry.name, structural)
        if key not in self.fmus:
            raise ComponentError(f"{spec.name}: no shipped FMU for {key}")
        return Member(FMUSlave(spec.name, self.fmus[key]), spec.step_multiple, rest)


def _apply(system: Any, point: Mapping[str, Any], targets: Mapping[str, Sequence[str]]) -> Any:
    """A copy of ``system`` with the run's values set."""
    s = copy.deepcopy(system)
    for name, value in point.items():
        for target in targets.get(name, (name,)):
            comp, _, key = target.partition(".")
            if comp == "system":
                setattr(s, key, value)
            else:
                s.components[comp].parameters[key] = value
    return s


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return get_worker().address
    except (ImportError, ValueError):
        return f"local:{os.getpid()}"


def _install_exit_hook() -> None:
    """In a Dask worker process that loaded FMUs: leave at exit without interpreter teardown."""
    if _EXIT_HOOK:
        return
    import atexit
    import multiprocessing

    from cosim.slaves.fmu import exit_without_teardown, fmus_loaded

    try:
        from distributed import get_worker

        get_worker()
    except (ImportError, ValueError):
        return  # not a worker (serial runs): the caller leaves the way it always does
    if multiprocessing.parent_process() is None or not fmus_loaded():
        return  # a worker in the client's process, or one without a nanny: not ours to end
    _EXIT_HOOK.append(True)
    atexit.register(exit_without_teardown, 0)


def run_point(system: Any, point: Mapping[str, Any], *, master: str, metrics: Sequence[Metric],
              targets: Mapping[str, Sequence[str]] | None = None, fmus: Mapping[str, tuple] | None = None,
              code_hashes: Mapping[str, str] | None = None, csv_path: str | None = None,
              index: int = 0) -> dict[str, Any]:
    """Run one point of a study and return its row (never raises for a failing run).

    This is the task each Dask worker runs; :meth:`Study.run_serial` calls it
    in process. ``fmus`` maps structural keys to ``(sha256, file name, bytes or
    path)``; ``code_hashes`` maps model names to the client's code hash.
    """
    t0 = time.perf_counter()
    row: dict[str, Any] = {"run_id": run_id(point), "index": index, **point}
    ex = None
    try:
        from cosim.registry import registry
        from cosim.system.resolve import ComponentResolver, FMUFileResolver, ModelResolver

        for model, want in (code_hashes or {}).items():
            have = _code_hash(registry.model(model).load())
            if have != want:
                raise StudyError(f"model {model}: this worker's code (hash {have}) differs from the client's "
                                 f"({want}); install the same version on every worker")
        s = _apply(system, point, targets or {})
        files = {key: _materialize(sha, name, data) for key, (sha, name, data) in (fmus or {}).items()}
        for spec in s.components.values():  # FMU-file members: the shipped copy of the client's file
            if spec.fmu is not None and f"file:{spec.fmu}" in files:
                spec.fmu = files[f"file:{spec.fmu}"]
        resolvers = (ComponentResolver(), FMUFileResolver(), _ShippedResolver(files), ModelResolver())
        observers = []
        if csv_path:
            from cosim.observers.base import CSVWriter

            Path(csv_path).parent.mkdir(parents=True, exist_ok=True)
            observers.append(CSVWriter(csv_path))
            row["output"] = str(csv_path)
        ex = s.build(master=master, observers=observers, resolvers=resolvers)
        result = ex.run(raise_errors=False)
        if result.error is not None:
            raise result.error
        for m in metrics:
            row[m.name] = m.compute(result)
        row["status"], row["error"] = "ok", None
    except Exception as exc:  # a failing run is a row, never the end of the study
        for m in metrics:
            row.setdefault(m.name, float("nan"))
        row["status"], row["error"] = "failed", one_line(exc, with_type=True)
    finally:
        if ex is not None:
            ex.terminate()
        _install_exit_hook()
    row["wall_s"] = time.perf_counter() - t0
    row["worker"] = _worker_name()
    return row


_RUNNER: list[Any] = []  # this worker's run process (a subprocess.Popen), started on first use


def _send(stream: Any, obj: Any) -> None:
    import pickle
    import struct

    data = pickle.dumps(obj)
    stream.write(struct.pack("<Q", len(data)))
    stream.write(data)
    stream.flush()


def _recv(stream: Any) -> Any:
    import pickle
    import struct

    head = stream.read(8)
    if len(head) < 8:
        raise EOFError("the run process closed its pipe")
    (n,) = struct.unpack("<Q", head)
    data = stream.read(n)
    if len(data) < n:
        raise EOFError("the run process closed its pipe")
    return pickle.loads(data)


def _runner() -> Any:
    import subprocess

    if _RUNNER and _RUNNER[0].poll() is not None:
        _RUNNER.clear()
    if not _RUNNER:
        code = "from cosim.study import _runner_main; _runner_main()"
        # stderr is the worker's: an unread pipe would block a chatty FMU
        _RUNNER.append(subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE,
                                        stdout=subprocess.PIPE))
    return _RUNNER[0]


def run_process() -> Any | None:
    """This process's run process (a :class:`subprocess.Popen`) if one was started, else ``None``."""
    return _RUNNER[0] if _RUNNER else None


def stop_run_process(timeout: float = 30.0) -> int | None:
    """End this process's run process (it leaves at the end of its input); its exit status, or ``None``."""
    if not _RUNNER:
        return None
    proc = _RUNNER.pop()
    proc.stdin.close()
    return proc.wait(timeout=timeout)


def _runner_main() -> None:
    """The run process: points in on stdin, rows out on stdout (pickles this package wrote), until EOF."""
    import os

    from cosim.slaves.fmu import exit_without_teardown

    inp, out = sys.stdin.buffer, os.fdopen(os.dup(sys.stdout.fileno()), "wb")
    sys.stdout = sys.stderr  # nothing a model prints may corrupt the protocol
    while True:
        try:
            system, point, kw = _recv(inp)
        except EOFError:
            break
        _send(out, run_point(system, point, **kw))
    out.flush()
    exit_without_teardown(0)  # pythonfmu 0.7.0 can abort in interpreter teardown
    sys.exit(0)


def run_point_isolated(system: Any, point: Mapping[str, Any], **kw: Any) -> dict[str, Any]:
    """:func:`run_point` in this worker's own run process (the task of FMU-master studies).

    pythonfmu FMUs run Python inside the host process and cross into it at every
    FMI call. Inside a Dask worker the co-simulation runs in a thread of the task
    pool beside the worker's event loop and profiler, and an FMU run there was
    measured 30-45 % slower than in a plain process (in-process runs were not).
    Each worker therefore keeps one run process (a child started once and
    reused, so the FMUs' modules and their modal data stay loaded between runs;
    Dask's daemonic workers cannot use multiprocessing) in which the
    co-simulation runs on the main thread. It also isolates the worker from an
    FMU that crashes: a dead run process is a ``failed`` row saying how it died,
    and the next run starts a new one.
    """
    import signal as _signal

    proc = _runner()
    try:
        _send(proc.stdin, (system, dict(point), kw))
        row = _recv(proc.stdout)
    except (EOFError, BrokenPipeError, OSError):
        code = proc.wait()
        _RUNNER.clear()
        how = f"signal {_signal.Signals(-code).name}" if code < 0 else f"exit status {code}"
        row = {"run_id": run_id(point), "index": kw.get("index", 0), **point,
               **{m.name: float("nan") for m in kw.get("metrics", ())}, "status": "failed",
               "error": f"the run's process died ({how}); see the worker's log", "wall_s": float("nan")}
    row["worker"] = _worker_name()
    return row


# --------------------------------------------------------------------------- results file
def _to_table(rows: list[dict[str, Any]], columns: list[str], fingerprint: str):
    import pandas as pd
    import pyarrow as pa

    df = pd.DataFrame(rows, columns=columns)
    if len(df):
        df = df.sort_values("index", kind="stable").reset_index(drop=True)
    table = pa.Table.from_pandas(df, preserve_index=False)
    meta = dict(table.schema.metadata or {})
    meta[b"cosim.study"] = fingerprint.encode()
    return df, table.replace_schema_metadata(meta)


class _Results:
    """The rows of a study, rewritten atomically to Parquet (and CSV) as they come in."""

    def __init__(self, out: Path | None, csv: Path | None, columns: list[str], fingerprint: str,
                 rows: list[dict[str, Any]], flush_s: float = 1.0) -> None:
        self.out, self.csv, self.columns, self.fingerprint = out, csv, columns, fingerprint
        self.rows = list(rows)
        self.flush_s = flush_s
        self._last = 0.0
        self._dirty = True

    def add(self, row: dict[str, Any]) -> None:
        self.rows.append(row)
        self._dirty = True
        if time.monotonic() - self._last >= self.flush_s:
            self.flush()

    def frame(self):
        return _to_table(self.rows, self.columns, self.fingerprint)[0]

    def flush(self) -> None:
        if not self._dirty:
            return
        df, table = _to_table(self.rows, self.columns, self.fingerprint)
        if self.out is not None:
            import pyarrow.parquet as pq

            self.out.parent.mkdir(parents=True, exist_ok=True)
            tmp = self.out.with_name(f".{self.out.name}.{os.getpid()}.tmp")
            pq.write_table(table, tmp)
            os.replace(tmp, self.out)
        if self.csv is not None:
            self.csv.parent.mkdir(parents=True, exist_ok=True)
            tmp = self.csv.with_name(f".{self.csv.name}.{os.getpid()}.tmp")
            df.to_csv(tmp, index=False)
            os.replace(tmp, self.csv)
        self._last = time.monotonic()
        self._dirty = False


def _read_previous(out: Path, fingerprint: str, ids: set[str]) -> list[dict[str, Any]]:
    """Finished rows (``ok`` and ``failed``) of an earlier run of the same study."""
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(out)
    except Exception as exc:
        raise StudyError(f"--resume: cannot read {out}: {one_line(exc, with_type=True)}") from None
    got = (table.schema.metadata or {}).get(b"cosim.study", b"").decode()
    if got != fingerprint:
        raise StudyError(f"--resume: {out} was written by another study (system, overrides or metrics differ); "
                         "give another --out")
    df = table.to_pandas()
    if "run_id" not in df or "status" not in df:
        raise StudyError(f"--resume: {out} has no run_id/status columns")
    foreign = sorted(set(df["run_id"]) - ids)
    if foreign:
        raise StudyError(f"--resume: {out} holds {len(foreign)} run(s) that are not in this study "
                         f"(first run_id {foreign[0]}); give another --out")
    df = df[df["status"].isin(["ok", "failed"])]
    rows = df.to_dict("records")
    for r in rows:
        r["error"] = None if r.get("error") is None or (isinstance(r["error"], float) and math.isnan(r["error"])) \
            else r["error"]
    return rows


# --------------------------------------------------------------------------- progress
class _Progress:
    """One terminal line: done / total, ok, failed, running, elapsed."""

    def __init__(self, total: int, stream: Any = None, enabled: bool | None = None) -> None:
        self.total = total
        self.stream = stream or sys.stderr
        self.enabled = self.stream.isatty() if enabled is None else enabled
        self.t0 = time.monotonic()
        self._last = 0.0

    def update(self, ok: int, failed: int, running: int, force: bool = False) -> None:
        if not self.enabled or (not force and time.monotonic() - self._last < 0.2):
            return
        self._last = time.monotonic()
        done = ok + failed
        width = 30
        fill = int(width * done / self.total) if self.total else width
        self.stream.write(f"\r[{'#' * fill}{'.' * (width - fill)}] {done}/{self.total} completed "
                          f"({failed} failed), {running} running, {time.monotonic() - self.t0:.0f} s ")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()


# --------------------------------------------------------------------------- clusters
def local_cluster(workers: int | None = None, **kwargs: Any):
    """A ``LocalCluster`` of single-threaded worker processes on 127.0.0.1 (use as a context manager).

    The dashboard is on a free port of 127.0.0.1 (when bokeh is installed).
    """
    import logging

    from distributed import LocalCluster

    opts = dict(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                host="127.0.0.1", dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR)
    opts.update(kwargs)
    return LocalCluster(**opts)


def connect(address: str, timeout: float = 10.0):
    """A ``Client`` of the scheduler at ``address``; a one-line :class:`StudyError` if unreachable."""
    from distributed import Client

    try:
        return Client(address, timeout=timeout)
    except Exception as exc:
        raise StudyError(f"cannot reach the Dask scheduler at {address}: {one_line(exc, with_type=True)}") from None


def dashboard_link(client: Any) -> str | None:
    """The dashboard address of ``client``'s cluster, if it serves one."""
    try:
        info = client.scheduler_info()
        if "dashboard" not in info.get("services", {}):
            return None
        return client.dashboard_link
    except Exception:
        return None


# --------------------------------------------------------------------------- the study
def _describe_system(s: Any) -> dict[str, Any]:
    comps = {}
    for c in s.components.values():
        fmu_sha = hashlib.sha256(c.fmu.read_bytes()).hexdigest() if c.fmu is not None and c.fmu.exists() else None
        comps[c.name] = {"model": c.model, "fmu": fmu_sha, "instance": type(c.instance).__name__ if c.instance else None,
                         "parameters": {k: repr(v) for k, v in sorted(c.parameters.items())},
                         "step_multiple": c.step_multiple}
    return {"components": comps, "connections": [[c.source, c.target] for c in s.connections],
            "times": [repr(s.start_time), repr(s.stop_time), repr(s.macro_step)],
            "algorithm": s.algorithm if isinstance(s.algorithm, str) else repr(s.algorithm),
            "order": s.order, "record": s.record, "record_every": s.record_every}


class Study:
    """A parameter study or Monte Carlo study of a system (see the module docstring).

    Parameters
    ----------
    system : System, or path of a system TOML file
    parameters : mapping
        ``"component.parameter"`` (or ``"system.<key>"``) to a list of values, a
        range table (``start``, ``stop``, ``num``/``step``, ``scale``) or a
        distribution table (``distribution`` and its arguments); any of them may
        add ``also = ["other.parameter"]`` to set the same value there too.
    metrics : mapping
        Name to ``"stat(comp.var)"``, ``"time_above(comp.var, threshold)"``,
        ``"pkg.mod:func"``, a table (``stat``, ``of``, ``threshold`` / ``function``)
        or a :class:`Metric`.
    sampling : {'monte_carlo', 'latin_hypercube'}
        How distributions are sampled.
    samples, seed : int
        Number of samples of the distributions and the random seed.
    overrides : mapping
        System settings for every run: ``stop_time``, ``macro_step``,
        ``algorithm``, ``start_time``, ``record_every`` and ``master``
        (``fmu``, the default, or ``inprocess``).
    keep : {'none', 'csv'}
        Per-run outputs: ``csv`` writes each run's results table to
        ``runs_dir/<run_id>.csv`` (a path the workers can write).
    runs_dir : path, optional
        Folder of the per-run CSV files.
    name : str
    """

    def __init__(self, system: Any, parameters: Mapping[str, Any], metrics: Mapping[str, Any],
                 sampling: str = "monte_carlo", samples: int | None = None, seed: int = 0,
                 overrides: Mapping[str, Any] | None = None, keep: str = "none",
                 runs_dir: str | Path | None = None, name: str = "study", fmu_dir: str | Path | None = None) -> None:
        from cosim.system.system import System

        self.system = system if isinstance(system, System) else System.from_toml(system)
        self.name = name
        if not parameters:
            raise StudyError("a study needs at least one parameter to vary")
        self.parameters = [_parse_parameter(k, v) for k, v in parameters.items()]
        if not metrics:
            raise StudyError("a study needs at least one metric")
        self.metrics = [Metric.parse(k, v) for k, v in metrics.items()]
        clash = {m.name for m in self.metrics} & ({p.name for p in self.parameters} | {"run_id", "index", "output",
                                                                                       *RESULT_COLUMNS})
        if clash:
            raise StudyError(f"metric name(s) {sorted(clash)} clash with a parameter or a result column")
        if sampling not in SAMPLINGS:
            raise StudyError(f"sampling {sampling!r} is unknown; samplings are: {', '.join(SAMPLINGS)}")
        self.sampling = sampling
        self.random = [p for p in self.parameters if isinstance(p, Distribution)]
        if self.random and (not isinstance(samples, int) or isinstance(samples, bool) or samples < 1):
            raise StudyError(f"a study with distributions needs 'samples' >= 1, got {samples!r}")
        self.samples = samples
        if not isinstance(seed, int) or isinstance(seed, bool):
            raise StudyError(f"seed must be an integer, got {seed!r}")
        self.seed = seed
        overrides = dict(overrides or {})
        self.master = overrides.pop("master", "fmu")
        if self.master not in MASTERS:
            raise StudyError(f"master {self.master!r} is unknown; masters are: {', '.join(MASTERS)}")
        bad = set(overrides) - set(SYSTEM_KEYS)
        if bad:
            raise StudyError(f"unknown system override(s) {sorted(bad)}; overrides are: "
                             f"{', '.join((*SYSTEM_KEYS, 'master'))}")
        self.overrides = overrides
        for k, v in overrides.items():
            setattr(self.system, k, v)
        if keep not in ("none", "csv"):
            raise StudyError(f"keep must be 'none' or 'csv', got {keep!r}")
        self.keep = keep
        self.runs_dir = Path(runs_dir) if runs_dir else None
        self.fmu_dir = Path(fmu_dir) if fmu_dir else None
        self.summary: dict[str, Any] = {}
        self._checked = False

    # ---------------------------------------------------------------- reading
    @classmethod
    def from_toml(cls, path: str | Path, system: Any = None) -> "Study":
        """Read a study file (see ``docs/studies.md``); ``system`` defaults to its ``[study] system``."""
        path = Path(path)
        if not path.exists():
            raise StudyError(f"study file not found: {path}")
        try:
            data = tomllib.loads(path.read_text())
        except tomllib.TOMLDecodeError as exc:
            raise StudyError(f"{path}: not valid TOML: {' '.join(str(exc).split())}") from None
        known = {"study", "parameters", "metrics", "system"}
        bad = set(data) - known
        if bad:
            raise StudyError(f"{path.name}: unknown table(s) {sorted(bad)}; tables are: {', '.join(sorted(known))}")
        st = dict(data.get("study", {}))
        skeys = {"name", "system", "sampling", "samples", "seed", "keep", "runs_dir"}
        bad = set(st) - skeys
        if bad:
            raise StudyError(f"{path.name} [study]: unknown key(s) {sorted(bad)}; keys are: {', '.join(sorted(skeys))}")
        if system is None:
            if "system" not in st:
                raise StudyError(f"{path.name}: give the system file (cosim sweep SYSTEM.toml) or [study] system")
            system = path.parent / st["system"]
        st.pop("system", None)
        runs_dir = st.pop("runs_dir", None)
        if runs_dir is not None:
            runs_dir = path.parent / runs_dir
        for table in ("parameters", "metrics", "system"):
            if not isinstance(data.get(table, {}), dict):
                raise StudyError(f"{path.name}: [{table}] must be a table")
        return cls(system, data.get("parameters", {}), data.get("metrics", {}), overrides=data.get("system", {}),
                   runs_dir=runs_dir, name=st.pop("name", path.stem), **st)

    # ---------------------------------------------------------------- the runs
    @property
    def targets(self) -> dict[str, tuple[str, ...]]:
        """Where each varied value is set (the parameter itself and its ``also`` names)."""
        return {p.name: p.targets or (p.name,) for p in self.parameters}

    def points(self) -> list[dict[str, Any]]:
        """Every run's values, in study order: grid product, then the samples at each grid point."""
        grid = [p for p in self.parameters if isinstance(p, Axis)]
        combos = list(itertools.product(*[a.values for a in grid])) if grid else [()]
        draws: list[dict[str, float]] = [{}]
        if self.random:
            d, n = len(self.random), self.samples
            if self.sampling == "latin_hypercube":
                from scipy.stats import qmc

                u = qmc.LatinHypercube(d=d, rng=np.random.default_rng(self.seed)).random(n)
            else:
                u = np.random.default_rng(self.seed).random((n, d))
            u = np.clip(u, 1e-12, 1 - 1e-12)
            cols = [dist.ppf(u[:, j]) for j, dist in enumerate(self.random)]
            draws = [{dist.name: float(cols[j][i]) for j, dist in enumerate(self.random)} for i in range(n)]
        order = [p.name for p in self.parameters]
        pts = []
        for combo in combos:
            base = {a.name: v for a, v in zip(grid, combo)}
            for dr in draws:
                merged = {**base, **dr}
                pts.append({k: merged[k] for k in order})
        return pts

    def fingerprint(self) -> str:
        """Hash of what makes two results files comparable: system, overrides, master, metrics."""
        desc = {"system": _describe_system(self.system), "master": self.master,
                "metrics": [[m.name, m.describe()] for m in self.metrics], "keep": self.keep}
        return hashlib.sha256(json.dumps(desc, sort_keys=True, default=repr).encode()).hexdigest()[:16]

    def columns(self) -> list[str]:
        """The columns of the results table."""
        cols = ["run_id", "index", *[p.name for p in self.parameters], *[m.name for m in self.metrics],
                *RESULT_COLUMNS]
        if self.keep == "csv":
            cols.append("output")
        return cols

    def check(self) -> None:
        """Check every name against the built system (once); one-line :class:`StudyError` otherwise."""
        if self._checked:
            return
        s = self.system
        for p in self.parameters:
            for target in p.targets or (p.name,):
                comp, _, key = target.partition(".")
                if comp == "system":
                    if key not in SYSTEM_KEYS:
                        raise StudyError(f"parameter {target!r}: unknown system setting {key!r}; settings are: "
                                         f"{', '.join(SYSTEM_KEYS)}")
                elif comp not in s.components:
                    raise StudyError(f"parameter {target!r}: unknown component {comp!r}; components are: "
                                     f"{', '.join(s.components)}")
        try:
            ex = s.build(master="inprocess")
        except CosimError as exc:
            raise StudyError(f"the system does not build: {exc}") from None
        try:
            for p in self.parameters:
                for target in p.targets or (p.name,):
                    comp, _, key = target.partition(".")
                    if comp == "system":
                        continue
                    slave = ex.slaves[comp]
                    params = [n for n, port in slave.ports.items() if port.causality == "parameter"]
                    ok = split_element(key)[0] in params or (key in slave.variables
                                                             and slave.variables[key].causality == "parameter")
                    if not ok:
                        raise StudyError(f"parameter {target!r}: unknown parameter {key!r} of {comp}; its parameters "
                                         f"are: {', '.join(params) or '(none)'}")
            for m in self.metrics:
                if m.function:
                    m.load()
                    continue
                comp, _, var = m.of.partition(".")
                if comp not in ex.slaves:
                    raise StudyError(f"metric {m.name!r}: unknown component {comp!r}; components are: "
                                     f"{', '.join(ex.slaves)}")
                slave = ex.slaves[comp]
                port, idx = split_element(var)
                if port not in slave.ports and var not in slave.variables:
                    raise StudyError(f"metric {m.name!r}: {comp} has no variable {var!r}; its outputs are: "
                                     f"{', '.join(n for n, pi in slave.ports.items() if pi.causality == 'output')}")
        finally:
            ex.terminate()
        if self.keep == "none" and not any(m.function for m in self.metrics):
            # record only what the metrics read (the results are the same; recording is read-only)
            self.system.record = sorted({m.of for m in self.metrics})
        self._checked = True

    def _prepare_fmus(self, points: Sequence[Mapping[str, Any]]) -> dict[str, tuple[str, str, Path]]:
        """Build (or find in the cache) every FMU the runs need: key -> (sha256, file name, path)."""
        from cosim.slaves.cache import fmu_for
        from cosim.registry import registry

        out: dict[str, tuple[str, str, Path]] = {}
        shas: dict[Path, str] = {}

        def add(key: str, path: Path) -> None:
            if path not in shas:
                shas[path] = hashlib.sha256(path.read_bytes()).hexdigest()
            out[key] = (shas[path], path.name, path)

        for pt in points:
            s = _apply(self.system, pt, self.targets)
            for spec in s.components.values():
                if spec.fmu is not None and f"file:{spec.fmu}" not in out:
                    if not Path(spec.fmu).exists():
                        raise StudyError(f"{spec.name}: FMU file not found: {spec.fmu}")
                    add(f"file:{spec.fmu}", Path(spec.fmu))
                if spec.model is None or self.master != "fmu":
                    continue
                entry = registry.model(spec.model)
                cls = entry.load()
                structural, _ = cls.split_structural(spec.parameters)
                key = _structural_key(entry.name, structural)
                if key not in out:
                    try:
                        add(key, fmu_for(entry.name, structural, self.fmu_dir, cls=cls))
                    except CosimError as exc:
                        raise StudyError(f"{spec.name}: cannot build its FMU: {exc}") from None
        return out

    def _code_hashes(self) -> dict[str, str]:
        from cosim.registry import registry

        return {registry.model(c.model).name: _code_hash(registry.model(c.model).load())
                for c in self.system.components.values() if c.model is not None}

    def _csv_path(self, rid: str) -> str | None:
        if self.keep != "csv":
            return None
        folder = self.runs_dir or Path(f"{self.name}_runs")
        return str(folder.resolve() / f"{rid}.csv")

    def _start(self, out: str | Path | None, csv: str | Path | None, resume: bool):
        self.check()
        points = self.points()
        ids = [run_id(p) for p in points]
        if len(set(ids)) != len(ids):
            raise StudyError("two runs of the study have the same values (repeated grid values?)")
        out = Path(out) if out else None
        csv = Path(csv) if csv else None
        fp = self.fingerprint()
        previous: list[dict[str, Any]] = []
        if out is not None and out.exists():
            if not resume:
                raise StudyError(f"{out} exists: pass --resume (resume=True) to continue that study, or remove it")
            previous = _read_previous(out, fp, set(ids))
        done = {r["run_id"] for r in previous}
        todo = [(i, p) for i, p in enumerate(points) if ids[i] not in done]
        results = _Results(out, csv, self.columns(), fp, previous)
        self.summary = {"total": len(points), "skipped": len(done), "todo": len(todo), "ok": 0, "failed": 0,
                        "lost": 0, "interrupted": False, "out": out, "csv": csv}
        return todo, results

    def _kwargs(self, fmus: Mapping[str, tuple]) -> dict[str, Any]:
        return dict(master=self.master, metrics=self.metrics, targets=self.targets, fmus=fmus,
                    code_hashes=self._code_hashes())

    def _count(self, row: Mapping[str, Any]) -> None:
        self.summary[row["status"]] += 1

    def run_serial(self, out: str | Path | None = None, csv: str | Path | None = None,
                   resume: bool = False, progress: bool | None = None):
        """Every run one by one in this process (no Dask); the same rows as :meth:`run`."""
        todo, results = self._start(out, csv, resume)
        kw = self._kwargs({k: (sha, name, path) for k, (sha, name, path) in self._prepare_fmus([p for _, p in todo]).items()})
        bar = _Progress(len(todo), enabled=progress)
        t0 = time.perf_counter()
        try:
            for i, pt in todo:
                row = run_point(self.system, pt, index=i, csv_path=self._csv_path(run_id(pt)), **kw)
                results.add(row)
                self._count(row)
                bar.update(self.summary["ok"], self.summary["failed"], 1)
        except KeyboardInterrupt:
            self.summary["interrupted"] = True
            raise
        finally:
            results.flush()
            bar.close()
            self.summary["wall_s"] = time.perf_counter() - t0
        return results.frame()

    def run(self, client: Any = None, workers: int | None = None, out: str | Path | None = None,
            csv: str | Path | None = None, resume: bool = False, progress: bool | None = None,
            on_client: Callable[[Any], None] | None = None):
        """Run the study on Dask and return the results (a ``pandas.DataFrame``, one row per run).

        Parameters
        ----------
        client : distributed.Client, optional
            Where to run; default: a :func:`local_cluster` of ``workers``
            processes for this call, closed afterwards.
        out, csv : path, optional
            Parquet (and CSV) file written as rows come in.
        resume : bool
            Keep the finished rows of ``out`` and run only the others.
        progress : bool, optional
            Show the progress line (default: when stderr is a terminal).
        on_client : callable, optional
            Called with the client before the runs start (the CLI prints the dashboard address).
        """
        todo, results = self._start(out, csv, resume)
        fmus = self._prepare_fmus([p for _, p in todo])
        if client is None:
            from distributed import Client

            with local_cluster(workers) as cluster, Client(cluster) as c:
                return self._run_on(c, todo, results, fmus, progress, on_client)
        return self._run_on(client, todo, results, fmus, progress, on_client)

    def _run_on(self, client: Any, todo, results: _Results, fmus, progress, on_client):
        from distributed import as_completed

        if on_client is not None:
            on_client(client)
        t0 = time.perf_counter()
        self.summary["workers"] = len(client.nthreads())
        shipped: dict[str, tuple] = {}
        if fmus:
            blobs = {}
            for key, (sha, name, path) in fmus.items():
                if sha not in blobs:
                    blobs[sha] = client.scatter(path.read_bytes(), broadcast=True, hash=False)
                shipped[key] = (sha, name, blobs[sha])
        self.summary["ship_s"] = time.perf_counter() - t0
        kw = self._kwargs(shipped)
        system = client.scatter(self.system, broadcast=True, hash=False)
        futures = {}
        for i, pt in todo:
            task = run_point_isolated if kw.get("master") == "fmu" else run_point
            f = client.submit(task, system, pt, index=i, csv_path=self._csv_path(run_id(pt)), pure=False,
                              **{k: v for k, v in kw.items() if k != "fmus"}, fmus=shipped)
            futures[f] = (i, pt)
        bar = _Progress(len(todo), enabled=progress)
        slots = max(1, sum(client.nthreads().values()))
        try:
            for fut in as_completed(list(futures)):
                try:
                    row = fut.result()
                except Exception as exc:  # the worker died: not the run's fault, --resume reruns it
                    i, pt = futures[fut]
                    row = {"run_id": run_id(pt), "index": i, **pt, **{m.name: float("nan") for m in self.metrics},
                           "status": "lost", "error": one_line(exc, with_type=True), "wall_s": float("nan"), "worker": None}
                results.add(row)
                self._count(row)
                s = self.summary
                left = len(todo) - s["ok"] - s["failed"] - s["lost"]
                bar.update(s["ok"], s["failed"] + s["lost"], min(left, slots))
        except KeyboardInterrupt:
            self.summary["interrupted"] = True
            client.cancel(list(futures))
            raise
        finally:
            results.flush()
            bar.close()
            self.summary["wall_s"] = time.perf_counter() - t0
        return results.frame()

    @property
    def is_monte_carlo(self) -> bool:
        """Whether some parameter is drawn from a distribution."""
        return bool(self.random)


# --------------------------------------------------------------------------- plots
def plot_results(df: Any, study: Study, folder: str | Path) -> list[Path]:
    """PNG plots: each metric against each varied parameter, and a histogram per metric for Monte Carlo."""
    try:
        import matplotlib
    except ImportError:
        raise StudyError("--plot needs matplotlib (pip install matplotlib)") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    ok = df[df["status"] == "ok"]
    written = []

    def safe(s: str) -> str:
        return re.sub(r"[^A-Za-z0-9_.-]+", "_", s)

    for m in study.metrics:
        for p in study.parameters:
            x = ok[p.name]
            if not all(_number(v) for v in x):
                continue
            fig, ax = plt.subplots(figsize=(5, 3.5))
            ax.plot(x, ok[m.name], "o" if study.is_monte_carlo else "o-", ms=4)
            vals = [float(v) for v in x]
            if vals and min(vals) > 0 and max(vals) / min(vals) > 100:
                ax.set_xscale("log")
            ys = [float(v) for v in ok[m.name] if _number(v)]
            if ys and min(ys) > 0 and max(ys) / min(ys) > 100:
                ax.set_yscale("log")
            ax.set_xlabel(p.name)
            ax.set_ylabel(f"{m.name} = {m.describe()}")
            ax.set_title(f"{study.name}: {len(ok)} runs", fontsize=9)
            ax.grid(True, alpha=0.3)
            fig.tight_layout()
            path = folder / f"{safe(m.name)}_vs_{safe(p.name)}.png"
            fig.savefig(path, dpi=100)
            plt.close(fig)
            written.append(path)
        if study.is_monte_carlo:
            fig, ax = plt.subplots(figsize=(5, 3.5))
            ax.hist([float(v) for v in ok[m.name] if _number(v)], bins="auto")
            ax.set_xlabel(f"{m.name} = {m.describe()}")
            ax.set_ylabel("runs")
            ax.set_title(f"{study.name}: {len(ok)} runs", fontsize=9)
            fig.tight_layout()
            path = folder / f"{safe(m.name)}_hist.png"
            fig.savefig(path, dpi=100)
            plt.close(fig)
            written.append(path)
    return written
