"""The metrics of a study: one number per run, computed from the run's results.

``stat(comp.var)`` with ``stat`` one of :data:`~cosim.study.spec.STATS` over
the recorded samples; a vector port is reduced at every sample to its
max-norm (largest absolute element) first; ``time_above`` needs a
``threshold``. Or a function ``pkg.mod:func`` called with the
:class:`~cosim.core.execution.RunResult` and returning a float.
"""

from __future__ import annotations

import importlib
import re
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from cosim.study.spec import STATS, StudyError, is_number

__all__ = ["Metric"]

_SHORT = re.compile(r"^\s*([a-z_]+)\s*\(\s*([^,()]+?)\s*(?:,\s*([^()]+?)\s*)?\)\s*$")


@dataclass
class Metric:
    """One number per run: a built-in statistic of a recorded variable, or a user function.

    Attributes
    ----------
    name : str
        Its column in the results table.
    stat : str, optional
        One of :data:`~cosim.study.spec.STATS`, applied to ``of``.
    of : str, optional
        ``comp.var``, ``comp.port`` (reduced to its max-norm over elements at
        every sample) or ``comp.port[i]``.
    threshold : float, optional
        The level of ``time_above`` (and only of it).
    function : str, optional
        An import path ``pkg.mod:func`` taking the
        :class:`~cosim.core.execution.RunResult` and returning a float
        (instead of ``stat`` and ``of``).
    """

    name: str
    stat: str | None = None
    of: str | None = None
    threshold: float | None = None
    function: str | None = None

    @classmethod
    def parse(cls, name: str, spec: Any) -> "Metric":
        """A metric as written in a study.

        Parameters
        ----------
        name : str
            Its column name.
        spec : str, mapping or Metric
            ``"max(comp.var)"``, ``"time_above(comp.var, 300)"``,
            ``"pkg.mod:func"``, or a table of ``stat``, ``of``, ``threshold``
            (or ``function`` alone).

        Returns
        -------
        Metric

        Raises
        ------
        StudyError
            Unknown statistic or key, a missing or extra ``threshold``, a malformed name.
        """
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
        if thr is not None and not is_number(thr):
            raise StudyError(f"metric {name!r}: threshold must be a finite number, got {thr!r}")
        return cls(name, stat, of.strip(), None if thr is None else float(thr))

    def describe(self) -> str:
        """The metric as written in a study file.

        Returns
        -------
        str
            ``stat(of)``, ``stat(of, threshold)`` or the function's import path.
        """
        if self.function:
            return self.function
        thr = f", {self.threshold!r}" if self.threshold is not None else ""
        return f"{self.stat}({self.of}{thr})"

    def load(self) -> Callable[[Any], float]:
        """The user function, imported now.

        Returns
        -------
        callable
            Called with a :class:`~cosim.core.execution.RunResult`, returns a float.

        Raises
        ------
        StudyError
            The module or the function cannot be imported.
        """
        module, _, func = self.function.partition(":")
        try:
            return getattr(importlib.import_module(module), func)
        except (ImportError, AttributeError) as exc:
            raise StudyError(f"metric {self.name!r}: cannot import {self.function!r}: {exc}") from None

    def columns(self, columns: Sequence[str]) -> list[int]:
        """Indices of the recorded columns this metric reads.

        Parameters
        ----------
        columns : sequence of str
            The recorded column names (``comp.var`` and ``comp.port[i]``).

        Returns
        -------
        list of int
            ``of`` itself, or every element of the port ``of``.
        """
        of = self.of
        idx = [i for i, c in enumerate(columns) if c == of or (c.startswith(of + "[") and "[" not in of)]
        return idx

    def compute(self, result: Any) -> float:
        """The metric of one run.

        Parameters
        ----------
        result : RunResult
            The run's :class:`~cosim.core.execution.RunResult`.

        Returns
        -------
        float

        Raises
        ------
        StudyError
            ``of`` was not recorded.
        """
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

