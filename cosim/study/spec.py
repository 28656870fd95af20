"""What a study is: its parameters, their grids and distributions, and its study file.

Varied values: ``component.parameter`` (or ``system.stop_time``,
``system.macro_step``, ``system.algorithm``, ``system.start_time``,
``system.record_every``) given as a list or a range (``start``, ``stop`` and
``num`` with ``scale = "linear"|"log"``, or ``step``) make a grid (the
Cartesian product of every grid axis); a ``distribution`` (``normal`` mean/std,
``uniform`` low/high, ``lognormal`` mean/sigma of the logarithm) is sampled
``samples`` times by ``sampling = "monte_carlo"`` (default) or
``"latin_hypercube"`` from ``seed``; with both, every grid point gets the same
samples (:func:`sample_points`). A run is identified by a stable hash of its
values (:func:`run_id`), which is how ``resume`` skips finished runs.

:func:`read_study_file` reads a study TOML file, :func:`check_names` checks
every parameter and metric name against the built system.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping, Sequence

import numpy as np

from components.base import split_element
from components.errors import CosimError

if TYPE_CHECKING:  # pragma: no cover - annotations only
    from cosim.system.system import System

__all__ = ["StudyError", "Axis", "Distribution", "STATS", "DISTRIBUTIONS", "SYSTEM_KEYS", "SAMPLINGS", "MASTERS",
           "RESULT_COLUMNS", "is_number", "parse_parameter", "run_id", "sample_points", "read_study_file",
           "check_names"]

#: Built-in statistics of a metric over the recorded samples.
STATS = ("max", "min", "final", "rms", "mean", "time_above")
#: Distributions of Monte Carlo parameters and their arguments.
DISTRIBUTIONS = {"normal": ("mean", "std"), "uniform": ("low", "high"), "lognormal": ("mean", "sigma")}
#: System settings a study may override or vary as ``system.<key>``.
SYSTEM_KEYS = ("start_time", "stop_time", "macro_step", "algorithm", "record_every")
#: How distributions are sampled.
SAMPLINGS = ("monte_carlo", "latin_hypercube")
#: The masters a study runs its system with.
MASTERS = ("fmu", "inprocess")
#: The columns of the results table after the parameters and the metrics.
RESULT_COLUMNS = ("status", "error", "wall_s", "worker")


class StudyError(CosimError, ValueError):
    """A study is inconsistent (bad study file, unknown parameter or metric, unreachable scheduler)."""


# --------------------------------------------------------------------------- parameters
@dataclass
class Axis:
    """A grid axis: the values one parameter takes.

    Attributes
    ----------
    name : str
        The parameter (``component.parameter`` or ``system.<key>``).
    values : list
        Its values (finite numbers, strings or booleans; no duplicates).
    targets : tuple of str
        Where each value is set: the parameter and its ``also`` names.
    """

    name: str
    values: list[Any]
    targets: tuple[str, ...] = ()


@dataclass
class Distribution:
    """A Monte Carlo parameter: ``kind`` of :data:`DISTRIBUTIONS` with its arguments.

    Attributes
    ----------
    name : str
        The parameter (``component.parameter`` or ``system.<key>``).
    kind : {'normal', 'uniform', 'lognormal'}
        The distribution.
    args : dict of str to float
        Its arguments (``mean``/``std``, ``low``/``high``, ``mean``/``sigma`` of the logarithm).
    targets : tuple of str
        Where each value is set: the parameter and its ``also`` names.
    """

    name: str
    kind: str
    args: dict[str, float]
    targets: tuple[str, ...] = ()

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """Values at the probabilities ``u`` in (0, 1) (inverse CDF).

        Parameters
        ----------
        u : numpy.ndarray
            Probabilities, strictly between 0 and 1.

        Returns
        -------
        numpy.ndarray
            The values, of the shape of ``u``.
        """
        from scipy.special import ndtri

        a = self.args
        if self.kind == "uniform":
            return a["low"] + u * (a["high"] - a["low"])
        if self.kind == "normal":
            return a["mean"] + a["std"] * ndtri(u)
        return np.exp(a["mean"] + a["sigma"] * ndtri(u))


def is_number(x: Any) -> bool:
    """Whether ``x`` is a finite int or float (not a bool).

    Parameters
    ----------
    x : object

    Returns
    -------
    bool
    """
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def parse_parameter(name: str, spec: Any) -> Axis | Distribution:
    """One entry of a study's ``parameters``: a list, a range table or a distribution table.

    Parameters
    ----------
    name : str
        ``component.parameter`` or ``system.<key>``.
    spec : list, mapping, Axis or Distribution
        A list of values, ``{values = [...]}``, a range (``start``, ``stop``
        and ``num`` with ``scale``, or ``step``) or a distribution
        (``distribution`` and its arguments); a table may add ``also``.

    Returns
    -------
    Axis or Distribution

    Raises
    ------
    StudyError
        The entry is malformed or its range is empty (one line, naming the parameter).
    """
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
        if not all(is_number(spec[k]) for k in need):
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
        if not (is_number(start) and is_number(stop)):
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
            if not is_number(step) or step == 0 or (stop - start) / step < 0:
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
        if not (isinstance(v, (str, bool)) or is_number(v)):
            raise StudyError(f"parameter {name!r}: value {v!r} is not a finite number, a string or a boolean")
    if len({json.dumps(v) for v in values}) != len(values):
        raise StudyError(f"parameter {name!r}: duplicate values in {values}")
    return Axis(name, values, targets)


def run_id(point: Mapping[str, Any]) -> str:
    """Stable hash of one run's parameter values (floats by their exact repr).

    Parameters
    ----------
    point : mapping
        Parameter name to value.

    Returns
    -------
    str
        16 hex digits, the same for the same values in any order.
    """
    text = json.dumps({k: point[k] for k in sorted(point)}, sort_keys=True, allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()[:16]




# --------------------------------------------------------------------------- the study file
def read_study_file(path: str | Path, system: Any = None) -> dict[str, Any]:
    """Read a study file (see ``docs/studies.md``) into the arguments of :class:`~cosim.study.Study`.

    Parameters
    ----------
    path : str or Path
        The study TOML file: tables ``[study]``, ``[parameters]``, ``[metrics]``, ``[system]``.
    system : System or path, optional
        The system to study; default: the file's ``[study] system``, relative to the file.

    Returns
    -------
    dict
        Keyword arguments of :class:`~cosim.study.Study` (``system``, ``parameters``,
        ``metrics``, ``overrides``, ``runs_dir``, ``name`` and the other ``[study]`` keys).

    Raises
    ------
    StudyError
        The file is missing, not TOML, or has unknown tables or keys.
    """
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
    return dict(system=system, parameters=data.get("parameters", {}), metrics=data.get("metrics", {}),
                overrides=data.get("system", {}), runs_dir=runs_dir, name=st.pop("name", path.stem), **st)


# --------------------------------------------------------------------------- the runs' values
def sample_points(parameters: Sequence[Axis | Distribution], sampling: str, samples: int | None,
                  seed: int) -> list[dict[str, Any]]:
    """Every run's values, in study order: grid product, then the samples at each grid point.

    Parameters
    ----------
    parameters : sequence of Axis and Distribution
        The study's parameters; the columns of each point come in this order.
    sampling : {'monte_carlo', 'latin_hypercube'}
        How the distributions are sampled.
    samples : int or None
        Number of samples of the distributions (unused without one).
    seed : int
        Seed of the random generator.

    Returns
    -------
    list of dict
        One mapping of parameter name to value per run.
    """
    grid = [p for p in parameters if isinstance(p, Axis)]
    random = [p for p in parameters if isinstance(p, Distribution)]
    combos = list(itertools.product(*[a.values for a in grid])) if grid else [()]
    draws: list[dict[str, float]] = [{}]
    if random:
        d, n = len(random), samples
        if sampling == "latin_hypercube":
            from scipy.stats import qmc

            u = qmc.LatinHypercube(d=d, rng=np.random.default_rng(seed)).random(n)
        else:
            u = np.random.default_rng(seed).random((n, d))
        u = np.clip(u, 1e-12, 1 - 1e-12)
        cols = [dist.ppf(u[:, j]) for j, dist in enumerate(random)]
        draws = [{dist.name: float(cols[j][i]) for j, dist in enumerate(random)} for i in range(n)]
    order = [p.name for p in parameters]
    pts = []
    for combo in combos:
        base = {a.name: v for a, v in zip(grid, combo)}
        for dr in draws:
            merged = {**base, **dr}
            pts.append({k: merged[k] for k in order})
    return pts


# --------------------------------------------------------------------------- names against the system
def check_names(system: System, parameters: Sequence[Axis | Distribution],
                metrics: Sequence[Any]) -> dict[str, str]:
    """Check every parameter and metric name against the system, built in process once.

    Parameters
    ----------
    system : System
        The system of the study (with its overrides).
    parameters : sequence of Axis and Distribution
        Every target must be a system setting of :data:`SYSTEM_KEYS` or a
        parameter of a component.
    metrics : sequence of Metric
        Every ``of`` must be a variable of a component; a function must import.

    Returns
    -------
    dict
        The unit of each parameter and metric by name (the port's unit; ``s`` for a
        ``time_above`` and the time settings; ``""`` when none is known: a function,
        a port declared without one).

    Raises
    ------
    StudyError
        The first unknown name, in one line listing the valid ones; or the
        system does not build.
    """
    s = system
    units: dict[str, str] = {}
    for p in parameters:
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
        for p in parameters:
            for target in p.targets or (p.name,):
                comp, _, key = target.partition(".")
                if comp == "system":
                    units.setdefault(p.name, "s" if key.endswith(("_time", "_step")) else "")
                    continue
                slave = ex.slaves[comp]
                params = [n for n, port in slave.ports.items() if port.causality == "parameter"]
                ok = split_element(key)[0] in params or (key in slave.variables
                                                         and slave.variables[key].causality == "parameter")
                if not ok:
                    raise StudyError(f"parameter {target!r}: unknown parameter {key!r} of {comp}; its parameters "
                                     f"are: {', '.join(params) or '(none)'}")
                port_info = slave.ports.get(split_element(key)[0])
                units.setdefault(p.name, (port_info.unit or "") if port_info is not None else "")
        for m in metrics:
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
            port_info = slave.ports.get(port)
            units[m.name] = "s" if m.stat == "time_above" else (port_info.unit or "") if port_info is not None else ""
    finally:
        ex.terminate()
    return units
