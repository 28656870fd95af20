"""The one slave interface of the master: :class:`Slave`, and the variable view it shares.

A slave is what the master steps: a component called in process
(:class:`cosim.slaves.inprocess.InProcessSlave`), an FMU
(:class:`cosim.slaves.fmi2.FMUSlave` for FMI 2.0, :class:`cosim.slaves.fmi3.FMU3Slave`
for FMI 3.0, both on :class:`cosim.slaves.fmu.FMUBase`), a table source, or one of
those in a worker process (:class:`cosim.slaves.isolation.IsolatedSlave`).

Every slave exposes the same *scalar-variable* view (FMI names such as
``T_mean[3]``, :class:`VarInfo`), grouped into ports (``T_mean`` of size 64,
:class:`PortInfo`, :func:`group_ports`) so that systems can connect whole vectors or
single elements. Values move through accessors compiled once
(:meth:`Slave.reader` / :meth:`Slave.writer`), so the hot loop does no name look-ups.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from components.base import split_element
from components.errors import PortError

__all__ = ["VarInfo", "PortInfo", "Slave", "group_ports"]


@dataclass(frozen=True)
class VarInfo:
    """One scalar variable: an FMI scalar variable, an element of an FMI 3 array, or a component port element.

    Attributes
    ----------
    name : str
        Scalar name (``x``, ``x[3]``, ``A[1,2]``).
    causality : str
        ``parameter``, ``input``, ``output``, ``local``, ``calculatedParameter``,
        ``structuralParameter`` (FMI 3) or ``independent``.
    type : str
        ``Real``, ``Integer``, ``Boolean``, ``String``, ``Enumeration`` (FMI 3 also ``Binary``).
    unit : str
        Unit, ``""`` when none.
    start : Any
        Start value, None when none is declared.
    description : str
        Description text.
    vr : int
        FMI value reference (-1 in process).
    initial : str or None
        ``exact``, ``approx`` or ``calculated``; None when not given.
    variability : str or None
        FMI variability; None when not given.
    min, max : number or None
        Declared range (of the variable, else of its declared type); None when open.
    """

    name: str
    causality: str  # parameter | input | output | local | calculatedParameter | independent
    type: str  # Real | Integer | Boolean | String | Enumeration
    unit: str = ""
    start: Any = None
    description: str = ""
    vr: int = -1
    initial: str | None = None  # exact | approx | calculated (FMI 2.0; None: not given)
    variability: str | None = None
    min: Any = None
    max: Any = None

    @property
    def settable(self) -> bool:
        """Whether a start value may be set (FMI 2.0: an input, or not constant with initial exact/approx)."""
        return self.causality in ("parameter", "input") or (
            self.variability != "constant" and self.initial in ("exact", "approx"))

    def range_text(self) -> str:
        """``[min, max]`` (``-inf``/``inf`` where not declared)."""
        lo = "-inf" if self.min is None else f"{self.min:g}"
        hi = "inf" if self.max is None else f"{self.max:g}"
        return f"[{lo}, {hi}]"


@dataclass
class PortInfo:
    """Scalar variables grouped into a port: ``x`` or ``x[1]..x[n]``.

    Attributes
    ----------
    name : str
        Port name.
    causality, type, unit : str
        Those of its scalars (the same for all).
    scalars : list of str
        Its scalar names in order (``[name]`` for a scalar port).
    """

    name: str
    causality: str
    type: str
    unit: str
    scalars: list[str] = field(default_factory=list)

    @property
    def size(self) -> int | None:
        """Number of elements of a vector port; None for a scalar port."""
        return None if self.scalars == [self.name] else len(self.scalars)


def group_ports(variables: Sequence[VarInfo]) -> dict[str, PortInfo]:
    """Group scalar variables into ports by the structured naming convention.

    ``x[1]``..``x[n]`` (contiguous, same causality, type and unit) form the vector
    port ``x``; anything else stays a scalar port under its own name.

    Parameters
    ----------
    variables : sequence of VarInfo
        The scalars to group, in declaration order.

    Returns
    -------
    dict of str to PortInfo
        The ports by name, in the order of their first scalar.
    """
    groups: dict[str, list[tuple[int, VarInfo]]] = {}
    order: list[str] = []
    for v in variables:
        key, i = split_element(v.name)
        idx = 0 if i is None else i
        if key not in groups:
            groups[key] = []
            order.append(key)
        groups[key].append((idx, v))
    ports: dict[str, PortInfo] = {}
    for key in order:
        items = groups[key]
        first = items[0][1]
        same = all(v.causality == first.causality and v.type == first.type and v.unit == first.unit
                   for _, v in items)
        idx = [i for i, _ in items]
        if len(items) == 1 and idx[0] == 0:
            ports[key] = PortInfo(key, first.causality, first.type, first.unit, [first.name])
        elif same and sorted(idx) == list(range(1, len(idx) + 1)):
            scal = [v.name for _, v in sorted(items, key=lambda t: t[0])]
            ports[key] = PortInfo(key, first.causality, first.type, first.unit, scal)
        else:  # irregular: every element is its own scalar port
            for _, v in items:
                ports[v.name] = PortInfo(v.name, v.causality, v.type, v.unit, [v.name])
    return ports


class Slave(ABC):
    """What the master needs of a simulator: the contract every slave implements.

    The master (:class:`cosim.core.execution.Execution` and the algorithms of
    :mod:`cosim.algorithms`) relies on these rules and on nothing else; an
    implementation may rely on the master keeping them.

    1. **Metadata.** The constructor sets :attr:`name`, :attr:`kind`,
       :attr:`model_name`, :attr:`variables` (scalar name to :class:`VarInfo`) and
       :attr:`ports` (port name to :class:`PortInfo`, see :func:`group_ports`); they
       never change afterwards. The constructor checks what it can (an FMU's model
       description) and raises a one-line error naming the slave; it loads no FMU
       binary (the master may only read the metadata, or hand the slave to
       :func:`cosim.slaves.isolation.isolated`).
    2. **Calling order.** ``setup`` -> ``set_parameters`` (once or more) ->
       ``enter_initialization`` (optional) -> ``exit_initialization`` -> any number of
       macro steps (``do_step``, or ``begin_step`` then ``finish_step``), readers
       and writers called, ``get_state`` / ``set_state`` -> ``terminate``.
       Readers and writers may be *made* from construction on; they are *called*
       only between ``setup`` and ``terminate`` (writers of inputs also before
       ``exit_initialization``: start values). A slave called outside that order raises a
       one-line error; it never calls into freed or unloaded code.
    3. **Errors.** Every failure is one line naming the slave (``slave 'x': ...``),
       a :class:`~components.errors.CosimError`: a failed step a
       :class:`~cosim.errors.SlaveStepError` carrying ``slave`` and ``time``; a
       slave that asks to end the run raises :class:`~cosim.errors.TerminationRequested`
       from its step (not a failure). After any error a slave raised, the slave is
       broken: the master calls nothing on it but :meth:`terminate`.
    4. **terminate** frees everything the slave holds, never raises, and may be
       called more than once, before ``setup``, and after any error.
    5. **Readers** (:meth:`reader`) return a new float64 array, one value per
       scalar in the order asked (Integer and Enumeration as their value, Boolean
       as 0 or 1); the caller may keep it. :meth:`transfer_reader` may instead
       return the same buffer on every call, valid until its next call (the caller
       uses it at once). :meth:`text_reader` returns a new list of str.
    6. **Writers** (:meth:`writer`) take an array of floats, one per scalar, and
       copy them (the caller may reuse its array): Integer and Enumeration inputs
       rounded half to even, Boolean true where non-zero. A value set is seen by
       the next read of an output with direct feedthrough and by the next step.
    7. **Steps.** ``do_step(t, h)`` advances from ``t`` to ``t + h`` (``t`` is the
       master's time ``t0 + n h``, never accumulated). With :attr:`overlaps_steps`
       False, :meth:`begin_step` is the whole step (the default calls
       :meth:`do_step`) and :meth:`finish_step` does nothing. With it True,
       :meth:`begin_step` only starts the step and :meth:`finish_step` waits for it:
       an algorithm begins the steps of several such slaves, then finishes each,
       and between the two calls it calls no other method of that slave. Either
       call may raise the step's error; ``do_step`` does both.
    8. **State.** :meth:`get_state` returns a picklable snapshot (an FMU's
       serialised state: ``bytes``) of everything future values depend on, and
       :meth:`set_state` restores one so that the run repeats bit for bit. When
       :attr:`can_get_set_state` is False both raise a one-line error.
    9. **Feedthrough.** :meth:`no_feedthrough` is True only for outputs that
       change by a step alone, never by setting an input; :meth:`direct_inputs`
       names the inputs one output depends on directly. False and None (all
       inputs) are always safe answers.
    10. **Initialization Mode.** Between :meth:`enter_initialization` and
        :meth:`exit_initialization`, :meth:`initial_reader` returns outputs
        computed from the parameters and the inputs set so far, where the slave
        can (FMI 2.0 section 3.2.3, FMI 3.0 Initialization Mode: outputs read
        after inputs are set reflect them); a slave that cannot returns what it
        has (its start values). Computing them again any number of times gives
        what computing them once from the same inputs gives. Outside
        Initialization Mode it reads as :meth:`reader`.
    11. **Worker processes.** :meth:`reopen_spec` says how to open the same slave
        in another process (``(dotted class path, constructor arguments)``, all
        picklable), or returns None (the default) when it cannot be reopened
        there; isolation (:mod:`cosim.slaves.isolation`) needs it.

    Attributes
    ----------
    name : str
        Instance name in the system.
    kind : str
        ``"inprocess"``, ``"fmu"``, ... (what the slave runs).
    model_name : str
        The model's name (a component class's ``model_name``, an FMU's ``modelName``).
    variables : dict of str to VarInfo
        Every scalar variable by name.
    ports : dict of str to PortInfo
        The connectable ports (parameters, inputs, outputs) by name.
    """

    name: str
    kind: str
    model_name: str
    variables: dict[str, VarInfo]
    ports: dict[str, PortInfo]

    #: True when :meth:`begin_step` only starts the step and :meth:`finish_step` waits for it
    #: (a slave in a worker process): an algorithm may then begin the steps of several such
    #: slaves before finishing any, so they overlap. False: :meth:`begin_step` is the whole step.
    overlaps_steps: bool = False

    #: True when the slave takes time derivatives of its Real inputs
    #: (:meth:`derivative_writer`; FMI ``canInterpolateInputs``): over the next step it then
    #: sees ``u(t) = u + du (t - t_n) + d2u (t - t_n)^2 / 2 ...`` instead of a held ``u``.
    can_interpolate_inputs: bool = False

    #: The relative tolerance the master gives an FMU when it sets the experiment up
    #: (``fmi2SetupExperiment``'s ``toleranceDefined``/``tolerance``, FMI 3's
    #: ``fmi3EnterInitializationMode``), set before :meth:`setup` (the system's ``tolerance``);
    #: None: not defined (the FMU's own default). Slaves that take none ignore it.
    tolerance: float | None = None

    # life cycle ------------------------------------------------------------
    @abstractmethod
    def setup(self, start_time: float, stop_time: float) -> None:
        """Instantiate and set up the experiment from ``start_time`` to ``stop_time`` (s)."""

    @abstractmethod
    def set_parameters(self, values: dict[str, Any]) -> None:
        """Set parameters and start values (scalar names or whole vector ports) before initialisation."""

    def enter_initialization(self) -> None:
        """Enter initialisation mode (after the start values are set; default: nothing)."""

    @abstractmethod
    def exit_initialization(self) -> None:
        """Leave initialisation mode (entering it first if :meth:`enter_initialization` was not called)."""

    @abstractmethod
    def do_step(self, t: float, h: float) -> None:
        """Advance from ``t`` to ``t + h``; raise :class:`~cosim.errors.SlaveStepError` on failure."""

    def begin_step(self, t: float, h: float) -> None:
        """Start the step from ``t`` to ``t + h``; :meth:`finish_step` completes it.

        Between the two calls no other method of this slave may be called. The
        default steps at once (:meth:`do_step`). A failure may be raised by
        either call.
        """
        self.do_step(t, h)

    def finish_step(self) -> None:
        """Complete the step started by :meth:`begin_step` (default: nothing left to do)."""

    @abstractmethod
    def terminate(self) -> None:
        """End the simulation and free resources (never raises; safe to call twice)."""

    # values ------------------------------------------------------------------
    @abstractmethod
    def reader(self, scalars: Sequence[str]) -> Callable[[], np.ndarray]:
        """A function returning the current values of ``scalars`` as a new float array."""

    @abstractmethod
    def writer(self, scalars: Sequence[str]) -> Callable[[np.ndarray], None]:
        """A function setting ``scalars`` (inputs) from an array."""

    def derivative_writer(self, scalars: Sequence[str], order: int) -> Callable[[np.ndarray], None]:
        """A function setting the ``order``-th time derivative of Real inputs ``scalars`` (FMI
        ``fmi2SetRealInputDerivatives``), valid for the next step only; setting an input again
        resets its derivatives to zero. Only for a slave with :attr:`can_interpolate_inputs`."""
        raise PortError(f"slave {self.name!r}: its inputs take no time derivatives")

    def initial_reader(self, scalars: Sequence[str]) -> Callable[[], np.ndarray]:
        """As :meth:`reader`, for outputs read in Initialization Mode (rule 10): computed from the inputs set.

        The default is :meth:`reader`: an FMU computes its outputs itself when
        they are read in Initialization Mode (or keeps what it has).
        """
        return self.reader(scalars)

    def transfer_reader(self, scalars: Sequence[str]) -> Callable[[], np.ndarray]:
        """As :meth:`reader`, for a caller that uses the result at once and keeps no reference.

        An implementation may then return the same buffer on every call, valid
        until the next one (the FMU slave does: no allocation per transfer).
        """
        return self.reader(scalars)

    def direct_transfer(self, scalars: Sequence[str], target: "Slave",
                        target_scalars: Sequence[str]) -> Callable[[], None] | None:
        """A function moving ``scalars`` of this slave into inputs ``target_scalars`` of ``target``, or None.

        For a pair of slaves that can move values without the master's array in
        between (the same values as ``target.writer(target_scalars)(self.reader(scalars)())``).
        The default is None: the master reads and writes.
        """
        return None

    def text_reader(self, scalars: Sequence[str]) -> Callable[[], list[str]]:
        """A function returning the current values of String variables ``scalars``."""
        raise PortError(f"slave {self.name!r}: String variables cannot be read")

    def text_writer(self, scalars: Sequence[str]) -> Callable[[Sequence[str]], None]:
        """A function setting String inputs ``scalars``."""
        raise PortError(f"slave {self.name!r}: String inputs cannot be set")

    # state ------------------------------------------------------------------------
    @abstractmethod
    def get_state(self) -> Any:
        """Opaque, picklable snapshot of the slave's whole state."""

    @abstractmethod
    def set_state(self, state: Any) -> None:
        """Restore a snapshot from :meth:`get_state`."""

    @property
    def can_get_set_state(self) -> bool:
        """Whether :meth:`get_state` and :meth:`set_state` work (default True)."""
        return True

    # structure --------------------------------------------------------------------
    def no_feedthrough(self, scalars: Sequence[str]) -> bool:
        """True when these outputs change only when the slave steps (not when inputs are set)."""
        return False

    def direct_inputs(self, scalar: str) -> frozenset[str] | None:
        """The input scalars output ``scalar`` depends on directly, or None for all of them.

        The default follows :meth:`no_feedthrough`: none when the output has no
        direct feedthrough, else all. An FMU answers from its model structure.
        """
        return frozenset() if self.no_feedthrough([scalar]) else None

    def reopen_spec(self) -> tuple[str, tuple] | None:
        """How to open this slave again in another process, or None if it cannot be.

        Returns
        -------
        tuple or None
            ``(dotted class path, constructor arguments)``, both picklable:
            importing the class and calling it with the arguments in a fresh
            process gives a slave with the same metadata, not yet set up. None
            (the default): this slave lives only here (a component object, a
            table read into memory).
        """
        return None
