"""The :class:`Study`: one system run many times, one row per run (see :mod:`cosim.study`).

It reads its parameters and metrics (:mod:`~cosim.study.spec`,
:mod:`~cosim.study.metrics`), builds the FMUs once (:mod:`~cosim.study.runs`),
runs every point as a task on Dask (:mod:`~cosim.study.cluster`; FMU-master
runs in each worker's run process, :mod:`~cosim.study.runner`) or one by one
in this process, and writes the rows as they come in (:mod:`~cosim.study.results`).
"""

from __future__ import annotations

import hashlib
import json
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Mapping

from cosim.errors import one_line
from cosim.study.cluster import local_cluster, ship_fmus
from cosim.study.metrics import Metric
from cosim.study.results import Progress, Results, read_previous
from cosim.study.runner import run_point_isolated
from cosim.study.runs import model_code_hashes, prepare_fmus, run_point
from cosim.study.spec import (MASTERS, RESULT_COLUMNS, SAMPLINGS, SYSTEM_KEYS, Distribution, StudyError, check_names,
                              parse_parameter, read_study_file, run_id, sample_points)

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["Study"]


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
    """A parameter study or Monte Carlo study of a system (see :mod:`cosim.study`).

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
        The study's name (plot titles, the default folder of the per-run CSV files).
    fmu_dir : path, optional
        Where the FMUs are built (default: the cache of :mod:`cosim.slaves.cache`).

    Raises
    ------
    StudyError
        Any inconsistency of the arguments, in one line.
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
        self.parameters = [parse_parameter(k, v) for k, v in parameters.items()]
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
        #: the unit of each parameter and metric by name ("" when none is known), set by :meth:`check`
        self.units: dict[str, str] = {}

    # ---------------------------------------------------------------- reading
    @classmethod
    def from_toml(cls, path: str | Path, system: Any = None) -> "Study":
        """Read a study file (see ``docs/studies.md``).

        Parameters
        ----------
        path : str or Path
            The study TOML file.
        system : System or path, optional
            The system to study; default: the file's ``[study] system``.

        Returns
        -------
        Study

        Raises
        ------
        StudyError
            The file or its contents are inconsistent (one line).
        """
        return cls(**read_study_file(path, system))

    # ---------------------------------------------------------------- the runs
    @property
    def targets(self) -> dict[str, tuple[str, ...]]:
        """Where each varied value is set: parameter name to the parameter itself and its ``also`` names."""
        return {p.name: p.targets or (p.name,) for p in self.parameters}

    def points(self) -> list[dict[str, Any]]:
        """Every run's values, in study order: grid product, then the samples at each grid point.

        Returns
        -------
        list of dict
            One mapping of parameter name to value per run.
        """
        return sample_points(self.parameters, self.sampling, self.samples, self.seed)

    def fingerprint(self) -> str:
        """Hash of what makes two results files comparable: system, overrides, master, metrics.

        Returns
        -------
        str
            16 hex digits, kept in the Parquet file's metadata.
        """
        desc = {"system": _describe_system(self.system), "master": self.master,
                "metrics": [[m.name, m.describe()] for m in self.metrics], "keep": self.keep}
        return hashlib.sha256(json.dumps(desc, sort_keys=True, default=repr).encode()).hexdigest()[:16]

    def columns(self) -> list[str]:
        """The columns of the results table.

        Returns
        -------
        list of str
            ``run_id``, ``index``, the parameters, the metrics, ``status``,
            ``error``, ``wall_s``, ``worker`` (and ``output`` with ``keep = "csv"``).
        """
        cols = ["run_id", "index", *[p.name for p in self.parameters], *[m.name for m in self.metrics],
                *RESULT_COLUMNS]
        if self.keep == "csv":
            cols.append("output")
        return cols

    def check(self) -> None:
        """Check every name against the built system (once); one-line :class:`StudyError` otherwise.

        Without per-run outputs and function metrics, the runs then record only
        what the metrics read.

        Raises
        ------
        StudyError
            An unknown system setting, component, parameter or variable (the
            valid ones listed), or a system that does not build.
        """
        if self._checked:
            return
        self.units = check_names(self.system, self.parameters, self.metrics)
        if self.keep == "none" and not any(m.function for m in self.metrics):
            # record only what the metrics read (the results are the same; recording is read-only)
            self.system.record = sorted({m.of for m in self.metrics})
        self._checked = True

    def _csv_path(self, rid: str) -> str | None:
        if self.keep != "csv":
            return None
        folder = self.runs_dir or Path(f"{self.name}_runs")
        return str(folder.resolve() / f"{rid}.csv")

    def _start(self, out: str | Path | None, csv: str | Path | None,
               resume: bool) -> tuple[list[tuple[int, dict[str, Any]]], Results]:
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
            previous = read_previous(out, fp, set(ids))
        done = {r["run_id"] for r in previous}
        todo = [(i, p) for i, p in enumerate(points) if ids[i] not in done]
        results = Results(out, csv, self.columns(), fp, previous)
        self.summary = {"total": len(points), "skipped": len(done), "todo": len(todo), "ok": 0, "failed": 0,
                        "lost": 0, "interrupted": False, "out": out, "csv": csv}
        return todo, results

    def _kwargs(self, fmus: Mapping[str, tuple]) -> dict[str, Any]:
        return dict(master=self.master, metrics=self.metrics, targets=self.targets, fmus=fmus,
                    code_hashes=model_code_hashes(self.system))

    def _count(self, row: Mapping[str, Any]) -> None:
        self.summary[row["status"]] += 1

    def run_serial(self, out: str | Path | None = None, csv: str | Path | None = None,
                   resume: bool = False, progress: bool | None = None) -> pd.DataFrame:
        """Every run one by one in this process (no Dask); the same rows as :meth:`run`.

        Parameters
        ----------
        out, csv : path, optional
            Parquet (and CSV) file written as rows come in.
        resume : bool
            Keep the finished rows of ``out`` and run only the others.
        progress : bool, optional
            Show the progress line (default: when stderr is a terminal).

        Returns
        -------
        pandas.DataFrame
            One row per run, in study order.
        """
        todo, results = self._start(out, csv, resume)
        kw = self._kwargs(prepare_fmus(self.system, [p for _, p in todo], self.targets, self.master, self.fmu_dir))
        bar = Progress(len(todo), enabled=progress)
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
            on_client: Callable[[Any], None] | None = None) -> pd.DataFrame:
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

        Returns
        -------
        pandas.DataFrame
            One row per run, in study order (``lost`` rows for runs whose worker died).

        Raises
        ------
        StudyError
            The study is inconsistent, or ``out`` exists without ``resume``.
        KeyboardInterrupt
            After the rows so far were written (``summary["interrupted"]``).
        """
        todo, results = self._start(out, csv, resume)
        fmus = prepare_fmus(self.system, [p for _, p in todo], self.targets, self.master, self.fmu_dir)
        if client is None:
            from distributed import Client

            with local_cluster(workers) as cluster, Client(cluster) as c:
                return self._run_on(c, todo, results, fmus, progress, on_client)
        return self._run_on(client, todo, results, fmus, progress, on_client)

    def _run_on(self, client: Any, todo: list[tuple[int, dict[str, Any]]], results: Results,
                fmus: Mapping[str, tuple], progress: bool | None,
                on_client: Callable[[Any], None] | None) -> pd.DataFrame:
        from distributed import as_completed

        if on_client is not None:
            on_client(client)
        t0 = time.perf_counter()
        self.summary["workers"] = len(client.nthreads())
        shipped = ship_fmus(client, fmus)
        self.summary["ship_s"] = time.perf_counter() - t0
        kw = self._kwargs(shipped)
        system = client.scatter(self.system, broadcast=True, hash=False)
        futures = {}
        for i, pt in todo:
            task = run_point_isolated if kw.get("master") == "fmu" else run_point
            f = client.submit(task, system, pt, index=i, csv_path=self._csv_path(run_id(pt)), pure=False,
                              **{k: v for k, v in kw.items() if k != "fmus"}, fmus=shipped)
            futures[f] = (i, pt)
        bar = Progress(len(todo), enabled=progress)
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

