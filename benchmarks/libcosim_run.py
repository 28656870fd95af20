"""Run one of our systems, as FMUs, under libcosim (libcosimpy) instead of our master.

Used by tests/test_libcosim.py (same results) and benchmarks/bench_libcosim.py
(speed). The system is built with our FMU master first (``System.build("fmu")``),
which resolves the FMU files, the parameters to set and the connections as
scalar links; the same are then given to a libcosim execution: one local slave
per FMU, ``*_initial_value`` per parameter, ``connect_*_variables`` per
scalar connection, libcosim's fixed-step (Jacobi) algorithm at the base macro
step. libcosimpy 0.0.6 offers no per-slave step multiple, so every slave must
step every macro step (checked).

libcosimpy is optional: import this module only where it is installed.
"""

from __future__ import annotations

from ctypes import POINTER, c_double, c_int, c_int64, c_size_t, c_uint32
from typing import Any

import numpy as np
from libcosimpy import CosimConstants
from libcosimpy.CosimEnums import CosimVariableType
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave
from libcosimpy._internal import libcosimc, wrap_function

__all__ = ["LibcosimRun"]

_TYPES = {"Real": CosimVariableType.REAL, "Integer": CosimVariableType.INTEGER,
          "Enumeration": CosimVariableType.INTEGER, "Boolean": CosimVariableType.BOOLEAN,
          "String": CosimVariableType.STRING}


class LibcosimRun:
    """A libcosim execution of the FMUs, parameters and connections of our built ``execution``.

    Parameters
    ----------
    execution : cosim.core.execution.Execution
        Built with the FMU master, not initialised (its slaves are only read).
    record : bool
        Attach a time-series observer to every recorded (numeric) column of
        ``execution`` so that :meth:`table` can return them.
    last_value : bool
        Attach libcosim's last-value observer too (it keeps the newest value of
        every variable of every slave, read after each step).
    """

    def __init__(self, execution: Any, record: bool = True, last_value: bool = False) -> None:
        ex = execution
        multi = {n: m for n, m in {n: m.step_multiple for n, m in ex.members.items()}.items() if m != 1}
        if multi:
            raise ValueError(f"libcosimpy 0.0.6 has no per-slave step multiple; these step slower: {multi}")
        self.source = ex
        self.h = ex.grid.h
        self.n_steps = ex.grid.n_steps
        self.step_ns = int(round(ex.grid.h * 1e9))
        if abs(self.step_ns * 1e-9 - ex.grid.h) > 1e-15 * ex.grid.h + 1e-18:
            raise ValueError(f"macro step {ex.grid.h} s is not a whole number of nanoseconds")
        log_output_level(CosimLogLevel.WARNING)  # libcosim logs every FMI call at debug level
        self.cosim = CosimExecution.from_step_size(step_size=self.step_ns)
        self.index: dict[str, int] = {}
        self._slaves = []  # keep the local-slave objects alive with the execution
        for name, member in ex.members.items():
            slave = member.slave
            if getattr(slave, "kind", "") != "fmu":
                raise ValueError(f"{name}: not an FMU slave (build the system with master='fmu')")
            local = CosimLocalSlave(fmu_path=str(slave.path), instance_name=name)
            self._slaves.append(local)
            self.index[name] = self.cosim.add_local_slave(local_slave=local)
            self._set_parameters(name, slave, member.parameters)
        for link in ex.links:
            if link.convert is not None:
                raise ValueError(f"{link.source} -> {link.target}: converting connections are not mapped")
            src, dst = ex.slaves[link.source], ex.slaves[link.target]
            for s, d in zip(link.source_scalars, link.target_scalars):
                typ = dst.variables[d].type
                connect = {"Real": self.cosim.connect_real_variables, "Integer": self.cosim.connect_integer_variables,
                           "Enumeration": self.cosim.connect_integer_variables,
                           "Boolean": self.cosim.connect_boolean_variables,
                           "String": self.cosim.connect_string_variables}[typ]
                code = connect(self.index[link.source], src.variables[s].vr, self.index[link.target], dst.variables[d].vr)
                if code != CosimConstants.success:  # (these return the C status, not a bool)
                    raise RuntimeError(f"libcosim refused the connection {link.source}.{s} -> {link.target}.{d}")
        # libcosim's time-series observer keeps Real and Integer series only: Boolean columns are left out
        self.columns = [c for c in ex.columns
                        if ex.slaves[c.partition(".")[0]].variables[c.partition(".")[2]].type != "Boolean"]
        self._observer = None
        self._last_value = None
        if last_value:
            self._last_value = CosimObserver.create_last_value()
            self.cosim.add_observer(observer=self._last_value)
        if record:
            self._observer = CosimObserver.create_time_series()
            self.cosim.add_observer(observer=self._observer)
            for col in self.columns:
                comp, _, var = col.partition(".")
                v = ex.slaves[comp].variables[var]
                self._observer.start_time_series(self.index[comp], v.vr, _TYPES[v.type])

    def _set_parameters(self, name: str, slave: Any, params: dict) -> None:
        for key, val in params.items():
            port = slave.ports.get(key)
            if port is not None and port.size:
                arr = np.asarray(val, dtype=object)
                vals = list(arr) if arr.ndim else [val] * len(port.scalars)
                items = list(zip(port.scalars, vals))
            else:
                items = [(key, val)]
            for scalar, x in items:
                v = slave.variables[scalar]
                i = self.index[name]
                if v.type == "Real":
                    ok = self.cosim.real_initial_value(i, v.vr, float(x))
                elif v.type in ("Integer", "Enumeration"):
                    ok = self.cosim.integer_initial_value(i, v.vr, int(x))
                elif v.type == "Boolean":
                    ok = self.cosim.boolean_initial_value(i, v.vr, bool(x))
                else:
                    ok = self.cosim.string_initial_value(i, v.vr, str(x))
                if not ok:
                    raise RuntimeError(f"libcosim refused the initial value {name}.{scalar} = {x!r}")

    def run(self) -> None:
        """Run to the stop time (the base steps of the source execution)."""
        ok = self.cosim.simulate_until(target_time=self.n_steps * self.step_ns)
        if not ok:
            raise RuntimeError("libcosim: simulate_until failed")

    def table(self) -> tuple[np.ndarray, np.ndarray]:
        """``(time, values)`` of :attr:`columns` (the source's recorded non-Boolean columns), one row per macro step from t = 0."""
        if self._observer is None:
            raise ValueError("built with record=False")
        n = self.n_steps + 1
        get = wrap_function(lib=libcosimc(), funcname="cosim_observer_slave_get_real_samples",
                            argtypes=[POINTER(CosimObserver), c_int, c_uint32, c_int64, c_size_t,
                                      POINTER(c_double), POINTER(c_int64), POINTER(c_int64)],
                            restype=c_int64)
        get_int = wrap_function(lib=libcosimc(), funcname="cosim_observer_slave_get_integer_samples",
                                argtypes=[POINTER(CosimObserver), c_int, c_uint32, c_int64, c_size_t,
                                          POINTER(c_int), POINTER(c_int64), POINTER(c_int64)],
                                restype=c_int64)
        values = np.empty((n, len(self.columns)))
        time = None
        for j, col in enumerate(self.columns):
            comp, _, var = col.partition(".")
            v = self.source.slaves[comp].variables[var]
            steps = (c_int64 * n)()
            times = (c_int64 * n)()
            if v.type == "Real":
                buf = (c_double * n)()
                got = get(self._observer.ptr(), self.index[comp], v.vr, 0, n, buf, steps, times)
            else:  # Integer/Enumeration
                buf = (c_int * n)()
                got = get_int(self._observer.ptr(), self.index[comp], v.vr, 0, n, buf, steps, times)
            if got != n or list(steps) != list(range(n)):
                raise RuntimeError(f"libcosim: {got} samples of {col}, expected steps 0..{n - 1}")
            values[:, j] = np.asarray(buf, dtype=float)
            if time is None:
                time = np.asarray(times, dtype=np.int64) * 1e-9
        return time, values
