"""The in-process slave: a :class:`components.base.Component` called directly.

Running a system with these is the reference master: no FMI boundary, the
component's port values read and written in place (runs of consecutive elements
as slices, whole ports assigned without a view), and between two in-process
components Real values moved port to port (:meth:`InProcessSlave.direct_transfer`).

Input derivatives: a component that :attr:`~components.base.Component.interpolates_inputs`
makes a slave that :attr:`~InProcessSlave.can_interpolate_inputs`; its
:meth:`~InProcessSlave.derivative_writer` stores them with
:meth:`~components.base.Component.set_input_derivative`, and its writers (and the
port-to-port moves into it) forget the derivatives of the inputs they set, as a new
value set through FMI does. The component's :attr:`~components.base.Component.held_outputs`
are reported with variability ``discrete`` (what an FMU of it declares).

Initialization Mode: between :meth:`~InProcessSlave.enter_initialization` and
:meth:`~InProcessSlave.exit_initialization`, an output read through
:meth:`~InProcessSlave.initial_reader` initialises the component again
(:meth:`~components.base.Component.initialize`, idempotent from the parameters and
inputs) when an input or parameter changed since it last did, as our FMUs do
on a get in Initialization Mode; leaving initialises it once more, as it always has.
"""

from __future__ import annotations

from typing import Any, Callable, Sequence

import numpy as np

from components.base import Component, split_element
from components.errors import CosimError, PortError

from cosim.errors import SlaveStepError
from cosim.slaves.base import PortInfo, Slave, VarInfo

__all__ = ["InProcessSlave"]


class InProcessSlave(Slave):
    """A component object called directly (the reference master's slave).

    It cannot run in a worker process (:meth:`~cosim.slaves.base.Slave.reopen_spec`
    is None: the object lives here), so isolation leaves it in the master.

    Parameters
    ----------
    name : str
        Instance name in the system (set as the component's ``instance_name``).
    component : components.base.Component
        The component object; its port values are read and written in place.
    """

    kind = "inprocess"

    def __init__(self, name: str, component: Component) -> None:
        self.name = name
        self.component = component
        component.instance_name = name
        self.model_name = component.model_name
        self.variables = {}
        held = component.held_outputs
        for sname, port, idx in component.scalar_variables():
            start = None
            if port.causality != "output":
                sv = port.start_value()
                start = sv if idx is None else sv[idx]
            self.variables[sname] = VarInfo(sname, port.causality, port.type, port.unit, start,
                                            port.description,
                                            variability="discrete" if port.name in held else None)
        #: the component takes input derivatives (:meth:`derivative_writer`)
        self.can_interpolate_inputs = bool(component.interpolates_inputs)
        #: the highest input derivative order the component uses (0: none)
        self.max_input_derivative_order = int(component.input_derivative_order) if self.can_interpolate_inputs \
            else 0
        self.ports = {p.name: PortInfo(p.name, p.causality, p.type, p.unit, p.scalar_names())
                      for p in component.ports.values()}
        self._t0 = 0.0
        self._initializing = False
        #: the inputs the component was last initialised from in Initialization Mode (None: not yet)
        self._initialized_from: dict[str, Any] | None = None
        self._inputs = [p.name for p in component.ports.values() if p.causality == "input"]

    def setup(self, start_time: float, stop_time: float) -> None:
        self._t0 = float(start_time)

    def enter_initialization(self) -> None:
        """Enter Initialization Mode: outputs read through :meth:`initial_reader` follow the inputs set."""
        self._initializing = True
        self._initialized_from = None

    def initial_reader(self, scalars: Sequence[str]) -> Callable[[], np.ndarray]:
        """As :meth:`reader`; in Initialization Mode the component is first initialised again if an input
        or a parameter changed since it last was (FMI 2.0 section 3.2.3)."""
        read = self.reader(scalars)

        def read_initial() -> np.ndarray:
            if self._initializing:
                self._initialize_on_demand()
            return read()
        return read_initial

    def _initialize_on_demand(self) -> None:
        values = self.component.values
        now = {n: _copy(values[n]) for n in self._inputs}
        seen = self._initialized_from
        if seen is not None and all(_same(now[n], seen[n]) for n in self._inputs):
            return
        self._initialized_from = None  # a failure leaves it to be tried again
        self.component.initialize(self._t0)
        self._initialized_from = now

    def no_feedthrough(self, scalars: Sequence[str]) -> bool:
        # components compute outputs in initialize/step only; inputs are written
        # straight into the port values without recomputing anything
        return True

    def set_parameters(self, values: dict[str, Any]) -> None:
        c = self.component
        for key, val in values.items():
            base, i = split_element(key)
            if i is not None and base in c.ports:
                size = c.ports[base].size
                if size is None:
                    raise PortError(f"{self.name}.{key}: {base} is a scalar; set it as {base} (no element index)")
                if not 1 <= i <= size:
                    raise PortError(f"{self.name}.{key}: element [{i}] out of range; {base} has elements "
                                    f"[1]..[{size}] (1-based)")
                arr = c.get(base)
                arr[i - 1] = c.ports[base].coerce([val] * size, self.name)[0]  # type-checked element
                c.set(base, arr)
            else:
                c.set(key, val)
        self._initialized_from = None

    def exit_initialization(self) -> None:
        self._initializing = False
        self.component.initialize(self._t0)

    def do_step(self, t: float, h: float) -> None:
        try:
            self.component.step(t, h)
        except CosimError as exc:
            raise SlaveStepError(f"slave {self.name!r}: step at t={t:.9g} s failed: {exc}",
                                 slave=self.name, time=t) from exc
        except Exception as exc:  # a bug or a numerical failure inside the model
            raise SlaveStepError(
                f"slave {self.name!r}: step at t={t:.9g} s failed: {type(exc).__name__}: {exc}",
                slave=self.name, time=t) from exc

    def terminate(self) -> None:
        pass

    def _locate(self, scalars: Sequence[str]) -> list[tuple[str, int | None]]:
        out = []
        for s in scalars:
            base, i = split_element(s)
            if i is not None and base in self.component.ports and self.component.ports[base].size:
                out.append((base, i - 1))
            else:
                out.append((s, None))
        return out

    def _segments(self, scalars: Sequence[str]) -> list[tuple[str, slice, np.ndarray | None]]:
        """Runs of consecutive scalars of one port: ``(port, slice of scalars, element indices or None)``."""
        segs: list[tuple[str, int, list[int] | None]] = []
        for k, (p, i) in enumerate(self._locate(scalars)):
            if segs and segs[-1][0] == p and i is not None and segs[-1][2] is not None:
                segs[-1][2].append(i)
            else:
                segs.append((p, k, None if i is None else [i]))
        out = []
        for j, (p, start, idx) in enumerate(segs):
            stop = segs[j + 1][1] if j + 1 < len(segs) else len(scalars)
            out.append((p, slice(start, stop), None if idx is None else np.array(idx)))
        return out

    def reader(self, scalars: Sequence[str]) -> Callable[[], np.ndarray]:
        return self._reader(scalars, fresh=True)

    def transfer_reader(self, scalars: Sequence[str]) -> Callable[[], np.ndarray]:
        """As :meth:`reader`, but the array returned is the reader's own buffer (no copy per call)."""
        return self._reader(scalars, fresh=False)

    def _reader(self, scalars: Sequence[str], fresh: bool) -> Callable[[], np.ndarray]:
        # The port values are looked up per call (``put`` stores a new array, set_state a new
        # dict); runs of consecutive elements are read as slices (no fancy indexing per call).
        segs = [(p, sl, _as_slice(idx)) for p, sl, idx in self._segments(scalars)]
        comp = self.component
        ports = comp.ports
        if len(segs) == 1 and segs[0][2] is not None:  # one vector port, or a part of it
            pname, _, src = segs[0]
            if isinstance(src, slice) and src == slice(0, ports[pname].size):
                return lambda: np.array(comp.values[pname], dtype=float)
            if fresh:
                return lambda: np.array(comp.values[pname][src], dtype=float)
        n = len(scalars)
        out = np.empty(n)
        if all(src is None for _, _, src in segs):  # scalar ports only
            names = [(k, p) for k, (p, _, _) in enumerate(segs)]

            def read_scalars() -> np.ndarray:
                v = comp.values
                for k, p in names:
                    out[k] = float(v[p])
                return out.copy() if fresh else out
            return read_scalars
        # kind 0: a scalar port; 1: a whole vector port (assigned without a view of it); 2: a part
        plan = [(p, sl.start if src is None else sl,
                 0 if src is None else 1 if isinstance(src, slice) and src == slice(0, ports[p].size) else 2, src)
                for p, sl, src in segs]

        def read() -> np.ndarray:
            v = comp.values
            for p, sl, kind, src in plan:
                if kind == 1:
                    out[sl] = v[p]
                elif kind == 0:
                    out[sl] = float(v[p])
                else:
                    out[sl] = v[p][src]
            return out.copy() if fresh else out
        return read

    def direct_transfer(self, scalars: Sequence[str], target: Slave,
                        target_scalars: Sequence[str]) -> Callable[[], None] | None:
        """Port to port between two in-process components: Real values copied in place, no array in between.

        Only where every run of consecutive source elements lands on a run of
        the same length of one Real target port (else None: the master reads and
        writes). The values are those the reader and writer would move: a Real
        scalar as ``float``, vector elements copied into the target's array.
        """
        if not isinstance(target, InProcessSlave) or len(scalars) != len(target_scalars) or not scalars:
            return None
        move = self._direct_transfer(scalars, target, target_scalars)
        return None if move is None else target._forgetting(move, target_scalars)

    def _direct_transfer(self, scalars: Sequence[str], target: "InProcessSlave",
                         target_scalars: Sequence[str]) -> Callable[[], None] | None:
        src, dst = self._segments(scalars), target._segments(target_scalars)
        if len(src) != len(dst):
            return None
        sports, tports = self.component.ports, target.component.ports
        moves = []
        for (p, sl, idx), (q, tsl, tidx) in zip(src, dst):
            if sl != tsl or (idx is None) != (tidx is None) or p not in sports or q not in tports \
                    or sports[p].type != "Real" or tports[q].type != "Real":
                return None
            moves.append((p, _as_slice(idx), q, _as_slice(tidx)))
        a, b = self.component, target.component
        # a whole port into a whole port of its size: assigned without slicing either side
        whole = [isinstance(s, slice) and isinstance(d, slice) and s == slice(0, sports[p].size) == d
                 and sports[p].size == tports[q].size for p, s, q, d in moves]
        if len(moves) == 1 and moves[0][1] is not None:
            p, s, q, d = moves[0]
            if whole[0]:
                def move_port() -> None:
                    b.values[q][:] = a.values[p]
                return move_port

            def move_one() -> None:
                b.values[q][d] = a.values[p][s]
            return move_one
        plan = [(p, s, q, d, w) for (p, s, q, d), w in zip(moves, whole)]
        put = b.put

        def move() -> None:
            sv, tv = a.values, b.values  # looked up per call: set_state replaces the dicts
            for p, s, q, d, w in plan:
                if w:
                    tv[q][:] = sv[p]
                elif s is None:
                    put(q, float(sv[p]))
                else:
                    tv[q][d] = sv[p][s]
        return move

    def _forgetting(self, write: Callable, scalars: Sequence[str]) -> Callable:
        """``write`` followed by forgetting the input derivatives of ``scalars`` (of those elements only,
        for part of a vector port); ``write`` itself when the component takes none."""
        if not self.can_interpolate_inputs:
            return write
        comp = self.component
        parts = []
        for p, _, idx in self._segments(scalars):
            size = comp.ports[p].size if p in comp.ports else None
            whole = idx is None or (size is not None and sorted(idx.tolist()) == list(range(size)))
            parts.append((p, None if whole else idx))

        def write_and_forget(*a: Any) -> None:
            write(*a)
            d = comp._input_derivatives
            if d:
                for key in [k for k in d if any(k[0] == p for p, _ in parts)]:
                    for p, idx in parts:
                        if key[0] != p or key not in d:
                            continue
                        if idx is None:
                            del d[key]
                        else:
                            d[key][idx] = 0.0
        return write_and_forget

    def derivative_writer(self, scalars: Sequence[str], order: int) -> Callable[[np.ndarray], None]:
        """A function setting the ``order``-th time derivative of Real inputs ``scalars`` for the next
        step (:meth:`components.base.Component.set_input_derivative`).

        Raises
        ------
        PortError
            The component takes no input derivatives, a scalar is not a Real input, or the
            order is above the component's :attr:`~components.base.Component.input_derivative_order`.
        """
        comp = self.component
        if not self.can_interpolate_inputs:
            raise PortError(f"slave {self.name!r}: its inputs take no time derivatives "
                            f"({type(comp).__name__} does not interpolate its inputs)")
        segs = [(p, sl, _as_slice(idx)) for p, sl, idx in self._segments(scalars)]
        for p, _, _ in segs:
            port = comp.ports.get(p)
            if port is None or port.causality != "input" or port.type != "Real":
                raise PortError(f"slave {self.name!r}: {p} is not a Real input; input derivatives are for "
                                "Real inputs")
        if isinstance(order, bool) or not isinstance(order, (int, np.integer)) \
                or not 1 <= order <= self.max_input_derivative_order:
            raise PortError(f"slave {self.name!r}: input derivative order {order!r} is out of range; expected "
                            f"1 .. {self.max_input_derivative_order}")
        plan = [(p, sl.start if dst is None else sl, dst) for p, sl, dst in segs]
        k = int(order)

        def write(a: np.ndarray) -> None:
            for p, sl, dst in plan:
                if dst is None:
                    comp.set_input_derivative(p, k, float(a[sl]))
                else:
                    comp.set_input_derivative(p, k, a[sl], index=dst)
        return write

    def writer(self, scalars: Sequence[str]) -> Callable[[np.ndarray], None]:
        return self._forgetting(self._writer(scalars), scalars)

    def _writer(self, scalars: Sequence[str]) -> Callable[[np.ndarray], None]:
        segs = [(p, sl, _as_slice(idx)) for p, sl, idx in self._segments(scalars)]
        comp = self.component
        ports = comp.ports
        if len(segs) == 1 and segs[0][2] is not None:
            pname, _, dst = segs[0]

            def write_vec(a: np.ndarray) -> None:
                comp.values[pname][dst] = a
            return write_vec
        conv = {p: {"Real": float, "Integer": int, "Boolean": bool}.get(ports[p].type, float)
                for p, _, dst in segs if dst is None}
        plan = [(p, sl.start if dst is None else sl, dst, conv.get(p)) for p, sl, dst in segs]
        put = comp.put

        def write(a: np.ndarray) -> None:
            v = comp.values
            for p, sl, dst, cv in plan:
                if dst is None:
                    put(p, cv(a[sl]))
                else:
                    v[p][dst] = a[sl]
        return write

    def text_reader(self, scalars: Sequence[str]) -> Callable[[], list[str]]:
        loc = self._locate(scalars)

        def read() -> list[str]:
            v = self.component.values
            return [str(v[p]) if i is None else str(v[p][i]) for p, i in loc]
        return read

    def text_writer(self, scalars: Sequence[str]) -> Callable[[Sequence[str]], None]:
        loc = self._locate(scalars)

        def write(a: Sequence[str]) -> None:
            c = self.component
            v = c.values
            for (p, i), x in zip(loc, a):
                if i is None:
                    c.put(p, str(x))
                else:
                    v[p][i] = str(x)
        return write

    def get_state(self) -> Any:
        return self.component.get_state()

    def set_state(self, state: Any) -> None:
        self.component.set_state(state)


def _as_slice(idx: np.ndarray | None) -> slice | np.ndarray | None:
    """Element indices as a slice when they are one ascending run (``a[s]`` is then a view, no gather)."""
    if idx is None or len(idx) == 0:
        return idx
    a = int(idx[0])
    if np.array_equal(idx, np.arange(a, a + len(idx))):
        return slice(a, a + len(idx))
    return idx


def _copy(v: Any) -> Any:
    """A port value kept for comparison (arrays copied; scalars are immutable)."""
    return v.copy() if isinstance(v, np.ndarray) else v


def _same(a: Any, b: Any) -> bool:
    """Whether two port values are the same (arrays element by element; NaN never is)."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and a.shape == b.shape \
            and bool(np.all(a == b))
    return bool(a == b)
