"""One run of a study: the system with the run's values, built, run, and its metrics as a row.

:func:`run_point` is the task each Dask worker runs (for FMU-master studies
inside the worker's run process, :mod:`cosim.study.runner`) and what
:meth:`Study.run_serial <cosim.study.Study.run_serial>` calls in process; it
never raises for a failing run.

With the FMU master, the FMUs are built once in the calling process
(:func:`prepare_fmus`, the content-addressed cache of :mod:`cosim.slaves.cache`)
and their bytes are shipped to every worker; a worker writes each under its
SHA-256, checks it and runs exactly that file, so every worker runs the same
bytes and the workers never build. The workers must run the same component
code as the client: each run checks the code hash of every model it uses
(:func:`model_code_hashes`) and fails with a message if it differs. A worker
process that loaded FMUs leaves through
:func:`cosim.slaves.fmu.exit_without_teardown` (the use-after-free at exit in pythonfmu's binary).
"""

from __future__ import annotations

import copy
import hashlib
import json
import os
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping, Sequence

from components.errors import ComponentError, CosimError
from cosim.errors import one_line
from cosim.study.spec import StudyError, run_id

if TYPE_CHECKING:
    from cosim.study.metrics import Metric
    from cosim.system.system import System

__all__ = ["run_point", "prepare_fmus", "model_code_hashes", "worker_name"]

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


def worker_name() -> str:
    """Who runs this: the Dask worker's address, or ``local:<pid>`` outside a worker.

    Returns
    -------
    str
    """
    try:
        from distributed import get_worker

        return get_worker().address
    except (ImportError, ValueError):
        return f"local:{os.getpid()}"


def _install_exit_hook() -> None:
    """In a Dask worker process that loaded FMUs with pythonfmu's binary: leave at exit without
    interpreter teardown (that binary's exit code has a use-after-free)."""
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
    if multiprocessing.parent_process() is None or not fmus_loaded(pythonfmu=True):
        return  # a worker in the client's process, or one without a nanny: not ours to end
    _EXIT_HOOK.append(True)
    atexit.register(exit_without_teardown, 0)


def run_point(system: Any, point: Mapping[str, Any], *, master: str, metrics: Sequence[Metric],
              targets: Mapping[str, Sequence[str]] | None = None, fmus: Mapping[str, tuple] | None = None,
              code_hashes: Mapping[str, str] | None = None, csv_path: str | None = None,
              index: int = 0) -> dict[str, Any]:
    """Run one point of a study and return its row (never raises for a failing run).

    This is the task each Dask worker runs; :meth:`Study.run_serial
    <cosim.study.Study.run_serial>` calls it in process.

    Parameters
    ----------
    system : System
        The study's system (not changed: the run sets its values on a copy).
    point : mapping
        The run's values, parameter name to value.
    master : {'fmu', 'inprocess'}
        How the system is built.
    metrics : sequence of Metric
        The row's metrics.
    targets : mapping, optional
        Where each value is set (default: the parameter itself).
    fmus : mapping, optional
        Structural key (or ``file:<path>``) to ``(sha256, file name, bytes or
        path)``: the FMUs the client built.
    code_hashes : mapping, optional
        Model name to the client's code hash; a run whose code differs fails.
    csv_path : str, optional
        Write the run's results table there (and its path in the ``output`` column).
    index : int
        The run's place in the study.

    Returns
    -------
    dict
        ``run_id``, ``index``, the values, the metrics (NaN unless ``ok``),
        ``status`` (``ok`` or ``failed``), ``error`` (one line, or ``None``),
        ``wall_s``, ``worker`` (and ``output``).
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
    row["worker"] = worker_name()
    return row


def prepare_fmus(system: System, points: Sequence[Mapping[str, Any]], targets: Mapping[str, Sequence[str]],
             master: str, fmu_dir: Path | None = None) -> dict[str, tuple[str, str, Path]]:
    """Build (or find in the cache) every FMU the runs need, in this process.

    Parameters
    ----------
    system : System
        The study's system.
    points : sequence of mapping
        The values of the runs to come (structural parameters may need other FMUs).
    targets : mapping
        Where each varied value is set (:attr:`Study.targets <cosim.study.Study.targets>`).
    master : {'fmu', 'inprocess'}
        Registered models need FMUs only with the FMU master; FMU files always count.
    fmu_dir : Path, optional
        Where the FMUs are built (default: the cache of :mod:`cosim.slaves.cache`).

    Returns
    -------
    dict
        Key (``file:<path>`` or the model and its structural parameters) to
        ``(sha256, file name, path)``.

    Raises
    ------
    StudyError
        An FMU file is missing or an FMU cannot be built.
    """
    from cosim.slaves.cache import fmu_for
    from cosim.registry import registry

    out: dict[str, tuple[str, str, Path]] = {}
    shas: dict[Path, str] = {}

    def add(key: str, path: Path) -> None:
        if path not in shas:
            shas[path] = hashlib.sha256(path.read_bytes()).hexdigest()
        out[key] = (shas[path], path.name, path)

    for pt in points:
        s = _apply(system, pt, targets)
        for spec in s.components.values():
            if spec.fmu is not None and f"file:{spec.fmu}" not in out:
                if not Path(spec.fmu).exists():
                    raise StudyError(f"{spec.name}: FMU file not found: {spec.fmu}")
                add(f"file:{spec.fmu}", Path(spec.fmu))
            if spec.model is None or master != "fmu":
                continue
            entry = registry.model(spec.model)
            cls = entry.load()
            structural, _ = cls.split_structural(spec.parameters)
            key = _structural_key(entry.name, structural)
            if key not in out:
                try:
                    add(key, fmu_for(entry.name, structural, fmu_dir, cls=cls))
                except CosimError as exc:
                    raise StudyError(f"{spec.name}: cannot build its FMU: {exc}") from None
    return out


def model_code_hashes(system: System) -> dict[str, str]:
    """The code hash of every registered model of ``system``, as this process has it.

    Parameters
    ----------
    system : System

    Returns
    -------
    dict of str to str
        Model name to the hash of its code (:func:`fmus.adapter.code_hash`).
    """
    from cosim.registry import registry

    return {registry.model(c.model).name: _code_hash(registry.model(c.model).load())
            for c in system.components.values() if c.model is not None}
