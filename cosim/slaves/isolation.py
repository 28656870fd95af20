"""Slaves in worker processes: a model that crashes cannot take the master down.

pythonfmu FMUs run Python inside the host's interpreter, so a segfault, an
``abort()``, an ``exit(7)`` or the pythonfmu teardown abort in one of them ends
the master, and everything not yet flushed with it. An :class:`IsolatedSlave`
wraps any slave that can be reopened elsewhere (its
:meth:`~cosim.slaves.base.Slave.reopen_spec`: an FMI 2.0
:class:`~cosim.slaves.fmi2.FMUSlave` or an FMI 3.0
:class:`~cosim.slaves.fmi3.FMU3Slave`): a worker process of its own opens the same
slave again from that spec and runs it; the master keeps the wrapped object,
never set up (its metadata, ports, feedthrough and checks; the FMU's binary is
never loaded in the master), and talks to the worker through two pipes.
:func:`isolated` wraps what can be wrapped and leaves in-process slaves alone.

Protocol: length-prefixed pickled tuples (both ends are this module). The
per-step traffic is *one request and one reply per slave and step*: the
inputs set since the last request travel with the ``step`` request, and the
reply carries every output any reader of the master asked for, which the
readers then serve from memory. A read that must see inputs just set (an
input, a local, or an output with direct feedthrough) sends a ``get`` with
the pending inputs first, so values are exactly those of the slave in process.
Input derivatives (a wrapped slave that :attr:`~cosim.slaves.base.Slave.can_interpolate_inputs`)
travel the same way, after the values they belong to.

An isolated slave overlaps its steps (:attr:`IsolatedSlave.overlaps_steps`, the
slave contract's rule 7): :meth:`IsolatedSlave.begin_step` only sends the step,
:meth:`IsolatedSlave.finish_step` reads its reply, and ``do_step`` does both. A
parallel Jacobi (:class:`cosim.algorithms.base.Jacobi` with ``parallel=True``)
begins every due worker's step, then finishes each, so the workers step at the
same time; any request that waits reads the outstanding replies first, so no
read ever sees values older than the step.

When the worker dies, the next request sees the pipe close; the master
raises :class:`SlaveDied` (a :class:`~cosim.errors.SlaveStepError`) naming
the slave, what it was doing, the time and the exit status or signal. The
run then ends like any failed step: observers keep every row up to the last
finished step and the CLI exits 1.

Workers run in their own session (a Ctrl-C on the terminal reaches only the
master, which ends the run between steps and then the workers), ignore
SIGINT/SIGTERM/SIGHUP, and die with the master (``PR_SET_PDEATHSIG`` on Linux;
elsewhere they leave at the end of their input). A worker leaves with
``os._exit`` after terminating its slave (``fmi2Terminate``/``fmi3Terminate``
and freeing the instance), so the exit code of pythonfmu's binary (a use-after-free that
can abort) never runs. While the master
waits for a worker, a second signal (Ctrl-C twice) abandons it: the worker is
killed and the run ends as interrupted, so a step that never returns cannot hold
the master.
"""

from __future__ import annotations

import importlib
import os
import select
import signal
import subprocess
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from components.errors import ComponentError, CosimError, PortError

from cosim.errors import FMUError, Interrupted, NonFiniteError, SlaveStepError, TerminationRequested
from cosim.core.signals import deferral, signal_name
from cosim.slaves.base import Slave
from cosim.slaves.inprocess import InProcessSlave
from cosim.util.pipes import recv as _recv, send as _send, start_worker

__all__ = ["IsolatedSlave", "SlaveDied", "isolated"]

#: exceptions a worker may send back, rebuilt by name
_ERRORS: dict[str, type] = {c.__name__: c for c in (FMUError, SlaveStepError, NonFiniteError, TerminationRequested,
                                                     PortError, ComponentError, CosimError)}


class SlaveDied(SlaveStepError):
    """The worker process of an isolated slave died (or was abandoned after a repeated signal).

    Parameters
    ----------
    message : str
        One line naming the slave, what it was doing, the time and the cause.
    slave : str
        The slave's name.
    time : float
        The master time of the request that found the worker gone (NaN before the first step).
    exitcode : int, optional
        The worker's exit status, negative for a signal (``-9``: SIGKILL).
    """

    def __init__(self, message: str, slave: str = "", time: float = float("nan"), exitcode: int | None = None) -> None:
        super().__init__(message, slave=slave, time=time)
        self.exitcode = exitcode


# ------------------------------------------------------------------------------ worker
def _die_with_parent() -> None:
    try:
        import ctypes

        ctypes.CDLL(None).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except Exception:  # not Linux: the worker leaves at EOF
        pass


def _error_reply(exc: BaseException) -> tuple:
    kind = type(exc).__name__ if type(exc).__name__ in _ERRORS else "FMUError"
    msg = str(exc) if isinstance(exc, CosimError) else f"{type(exc).__name__}: {exc}"
    return ("err", kind, msg, getattr(exc, "slave", ""), getattr(exc, "time", float("nan")))


def _open(cls_path: str, args: Sequence[Any]) -> Slave:
    """The slave a :meth:`~cosim.slaves.base.Slave.reopen_spec` describes: ``cls_path(*args)``."""
    module, _, qual = cls_path.rpartition(".")
    try:
        cls = getattr(importlib.import_module(module), qual)
    except (ImportError, AttributeError, ValueError) as exc:
        raise FMUError(f"isolated worker: cannot import the slave class {cls_path!r}: {exc}") from None
    if not (isinstance(cls, type) and issubclass(cls, Slave)):
        raise FMUError(f"isolated worker: {cls_path!r} is not a Slave class")
    return cls(*args)


def _worker_main(rfd: int, wfd: int, parent: int) -> None:
    """The worker: open the slave from its reopen spec, answer requests until ``terminate`` or EOF."""
    _die_with_parent()
    if os.getppid() != parent:  # the master died before prctl
        os._exit(0)
    slave: Slave | None = None
    read_all: Callable[[], np.ndarray] = lambda: np.zeros(0)  # noqa: E731
    writers: list[Callable] = []
    treaders: list[Callable] = []
    twriters: list[Callable] = []

    def apply(writes: Sequence[tuple[int, Any]]) -> None:
        for i, values in writes:
            writers[i](values)

    while True:
        try:
            req = _recv(rfd)
        except EOFError:
            break
        op = req[0]
        try:
            if op == "open":
                _, cls_path, args = req
                slave = _open(cls_path, args)
                out: Any = None
            elif op == "access":  # the master's readers and writers, by index
                _, reads, writes, treads, twrites = req
                read_all = slave.reader(reads)
                # a writer of values (a list of scalars) or of input derivatives ((order, scalars))
                writers = [slave.writer(s) if isinstance(s, list) else slave.derivative_writer(s[1], s[0])
                           for s in writes]
                treaders = [slave.text_reader(s) for s in treads]
                twriters = [slave.text_writer(s) for s in twrites]
                out = None
            elif op == "step":
                _, writes, t, h = req
                apply(writes)
                slave.do_step(t, h)
                out = read_all()
            elif op == "get":
                apply(req[1])
                out = read_all()
            elif op == "setup":
                slave.tolerance = req[3]
                slave.setup(req[1], req[2])
                out = None
            elif op == "params":
                slave.set_parameters(req[1])
                out = None
            elif op == "enter":
                apply(req[1])
                slave.enter_initialization()
                out = None
            elif op == "init":
                apply(req[1])
                slave.exit_initialization()
                out = read_all()
            elif op == "tget":
                out = treaders[req[1]]()
            elif op == "tset":
                twriters[req[1]](req[2])
                out = None
            elif op == "getstate":
                apply(req[1])
                out = slave.get_state()
            elif op == "setstate":
                slave.set_state(req[1])
                out = read_all()
            elif op == "terminate":
                if slave is not None:
                    slave.terminate()
                try:
                    _send(wfd, ("ok", None))
                except OSError:
                    pass
                break
            else:
                raise FMUError(f"isolated worker: unknown request {op!r}")
            reply: tuple = ("ok", out)
        except Exception as exc:
            reply = _error_reply(exc)
        try:
            _send(wfd, reply)
        except OSError:  # the master closed its end (it abandoned this worker or died): leave quietly
            break
    from cosim.slaves.fmu import exit_without_teardown

    exit_without_teardown(0)  # never run pythonfmu's binary's exit code (a use-after-free: it can abort)
    os._exit(0)


_WORKER_CODE = (
    "import signal, sys\n"
    "for s in ('SIGINT', 'SIGTERM', 'SIGHUP'):\n"
    "    if hasattr(signal, s): signal.signal(getattr(signal, s), signal.SIG_IGN)\n"
    "from cosim.slaves.isolation import _worker_main\n"
    "_worker_main(int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]))\n"
)


# ------------------------------------------------------------------------------ master side
class IsolatedSlave(Slave):
    """A slave run in a worker process of its own (see the module docstring).

    Parameters
    ----------
    inner : Slave
        The slave to isolate, not yet set up, whose
        :meth:`~cosim.slaves.base.Slave.reopen_spec` is not None: the worker opens
        the same slave from that spec. The master keeps ``inner`` (:attr:`inner`)
        for the metadata, which the wrapper shares (``name``, ``kind``,
        ``model_name``, ``variables``, ``ports``, ``path`` if it has one), for
        feedthrough and state capability, and to check readers and writers when
        they are made; it never sets it up.

    Raises
    ------
    FMUError
        ``inner`` cannot be reopened, or the worker process cannot be started.
    """

    #: seconds the master waits for a worker to terminate before killing it
    terminate_timeout = 10.0
    #: :meth:`begin_step` only sends its request, so that the steps of several workers overlap;
    #: :meth:`finish_step` (or the next request that waits) reads the reply
    overlaps_steps = True

    def __init__(self, inner: Slave) -> None:
        spec = inner.reopen_spec() if isinstance(inner, Slave) else None
        if spec is None:
            raise FMUError(f"slave {getattr(inner, 'name', '?')!r}: a {type(inner).__name__} cannot be reopened "
                           "in a worker process (its reopen_spec() is None)")
        self.inner = inner
        self.name = inner.name
        self.kind = inner.kind
        self.model_name = inner.model_name
        self.variables = inner.variables
        self.ports = inner.ports
        #: the slave's file (an FMU's), or None
        self.path = getattr(inner, "path", None)
        #: the wrapped slave's input derivatives (forwarded to the worker) and highest order (None: not said)
        self.can_interpolate_inputs = bool(inner.can_interpolate_inputs)
        self.max_input_derivative_order: int | None = getattr(inner, "max_input_derivative_order", None)
        self._what = "the FMU" if self.kind == "fmu" else "the slave"
        self._start_worker(spec)

    def _start_worker(self, spec: tuple[str, tuple]) -> None:
        import cosim

        self._reads: list[str] = []
        self._read_index: dict[str, int] = {}
        self._writes: list[list[str]] = []
        self._treads: list[list[str]] = []
        self._twrites: list[list[str]] = []
        self._pending: dict[int, Any] = {}
        self._dpending: dict[int, Any] = {}  # input derivatives, sent after the values
        self._out = np.zeros(0)
        self._fresh = False
        self._sent_access: tuple[int, ...] = ()  # how many accessors of each kind the worker knows
        self._t = float("nan")
        self._doing = "start-up"
        self._dead: SlaveDied | None = None
        # what each request not yet answered does, and who takes its value, oldest first
        self._outstanding: list[tuple[str, Callable[[Any], None] | None]] = []
        env = dict(os.environ)
        root = str(Path(cosim.__file__).resolve().parent.parent)  # the worker imports this very cosim
        env["PYTHONPATH"] = os.pathsep.join([root, *filter(None, [env.get("PYTHONPATH")])])
        try:
            self._proc, self._wfd, self._rfd = start_worker(_WORKER_CODE, str(os.getpid()), env=env,
                                                            start_new_session=True)
        except OSError as exc:
            raise FMUError(f"slave {self.name!r}: cannot start its worker process: {exc}") from None
        self._in_init = False
        self._request(("open", spec[0], tuple(spec[1])), f"loading {self._what}", wait=False)

    @property
    def worker_pid(self) -> int | None:
        """Process id of the worker (``None`` once terminated)."""
        proc = getattr(self, "_proc", None)
        return None if proc is None else proc.pid

    # -- the wire ---------------------------------------------------------------------
    def _request(self, msg: tuple, doing: str, wait: bool = True,
                 keep: Callable[[Any], None] | None = None) -> Any:
        """Send one request; with ``wait``, read every outstanding reply and return this one's value.

        A request sent without waiting may name ``keep``, which gets its reply's
        value when that reply is read (an overlapped step's outputs).
        """
        if self._dead is not None:
            raise self._dead
        if self._wfd < 0:
            raise FMUError(f"slave {self.name!r}: {doing}: the slave was terminated")
        self._outstanding.append((doing, keep))
        try:
            _send(self._wfd, msg)
        except (BrokenPipeError, OSError):
            self._doing = self._outstanding[0][0]
            self._died()
        return self._wait() if wait else None

    def _wait(self) -> Any:
        """Read every outstanding reply (none stays in the pipe); return the last one's value.

        The replies are answered in order: the first error among them is raised,
        after every reply was read.
        """
        if self._dead is not None:  # its pipes are closed: nothing more will come
            raise self._dead
        replies = []
        while self._outstanding:
            self._doing = self._outstanding[0][0]
            replies.append((self._receive(), self._outstanding.pop(0)[1]))
        value = None
        for reply, keep in replies:
            value = self._answer(reply)
            if keep is not None:
                keep(value)
        return value

    def _receive(self) -> tuple:
        while True:
            ready, _, _ = select.select([self._rfd], [], [], 0.25)
            if ready:
                break
            if self._proc.poll() is not None:
                break  # read the EOF (or what it wrote last)
            if deferral.pending is not None and deferral.count >= 2:
                self._abandon()
        try:
            return _recv(self._rfd)
        except (EOFError, OSError):
            self._died()

    def _answer(self, reply: tuple) -> Any:
        if reply[0] == "ok":
            return reply[1]
        _, kind, msg, slave, t = reply
        cls = _ERRORS.get(kind, FMUError)
        if cls in (SlaveStepError, NonFiniteError, TerminationRequested):
            raise cls(msg, slave=slave, time=t)
        raise cls(msg)

    def _died(self) -> None:
        try:
            code = self._proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            code = self._proc.wait()
        how = f"killed by {signal_name(-code)}" if code < 0 else f"exit status {code}"
        at = f" at t={self._t:.9g} s" if self._t == self._t else ""
        self._close()
        self._outstanding.clear()  # no reply of a dead worker will ever be read
        self._dead = SlaveDied(f"slave {self.name!r}: its worker process died while {self._doing}{at} ({how})",
                               slave=self.name, time=self._t, exitcode=code)
        raise self._dead

    def _abandon(self) -> None:
        """A second signal while waiting: kill the worker and end the run as interrupted."""
        self._proc.kill()
        self._proc.wait()
        self._close()
        s = deferral.pending or signal.SIGINT
        self._dead = SlaveDied(f"slave {self.name!r}: its worker was abandoned while {self._doing}",
                               slave=self.name, time=self._t, exitcode=-signal.SIGKILL)
        raise Interrupted(f"slave {self.name!r} abandoned while {self._doing} after a repeated {signal_name(s)}",
                          signum=s)

    def _close(self) -> None:
        for fd in (self._wfd, self._rfd):
            if fd >= 0:
                try:
                    os.close(fd)
                except OSError:
                    pass
        self._wfd = self._rfd = -1

    def _writes_out(self) -> list[tuple[int, Any]]:
        w = list(self._pending.items()) + list(self._dpending.items())
        self._pending.clear()
        self._dpending.clear()
        return w

    def _access(self) -> None:
        """Tell the worker about readers and writers made since the last time."""
        known = (len(self._reads), len(self._writes), len(self._treads), len(self._twrites))
        if self._sent_access != known:
            self._request(("access", list(self._reads), self._writes, self._treads, self._twrites),
                          "preparing its variables", wait=False)
            self._sent_access = known

    # -- metadata (the master-side slave's) ---------------------------------------------
    @property
    def can_get_set_state(self) -> bool:
        """Whether the wrapped slave can get and set its state."""
        return self.inner.can_get_set_state

    def no_feedthrough(self, scalars: Sequence[str]) -> bool:
        """As the wrapped slave says."""
        return self.inner.no_feedthrough(scalars)

    def direct_inputs(self, scalar: str) -> frozenset[str] | None:
        """As the wrapped slave says."""
        return self.inner.direct_inputs(scalar)

    def reopen_spec(self) -> tuple[str, tuple] | None:
        """The wrapped slave's (an isolated slave is reopened as what it wraps)."""
        return self.inner.reopen_spec()

    # -- life cycle -------------------------------------------------------------------
    # set-up requests do not wait for their replies (the workers of a system instantiate their
    # FMUs at the same time); an error among them is raised by the next request that waits
    def setup(self, start_time: float, stop_time: float) -> None:
        """Send the set-up (the reply is read by the next request that waits)."""
        self._t = float(start_time)
        self._request(("setup", float(start_time), float(stop_time), self.tolerance), f"instantiating {self._what}",
                      wait=False)
        self._in_init = False

    def enter_initialization(self) -> None:
        """Send the inputs set so far and enter initialisation mode (not waiting), once."""
        if not self._in_init:
            self._access()
            self._request(("enter", self._writes_out()), "entering initialisation", wait=False)
            self._in_init = True

    def set_parameters(self, values: dict[str, Any]) -> None:
        """Send the parameters (not waiting: an error is raised by the next request that waits)."""
        if values:
            self._request(("params", dict(values)), "setting parameters", wait=False)

    def exit_initialization(self) -> None:
        """Leave initialisation mode in the worker and take the outputs read (waits)."""
        self._access()
        if not self._in_init:
            self.enter_initialization()
        self._set_out(self._request(("init", self._writes_out()), "initialising"))
        self._in_init = False  # left: outputs change by steps alone again

    def begin_step(self, t: float, h: float) -> None:
        """Send the step from ``t`` over ``h`` with the inputs set since the last request; do not wait.

        :meth:`finish_step`, or any later request that waits, reads the reply (the
        outputs, or the step's error).
        """
        self._t = t
        self._fresh = False
        self._access()
        self._request(("step", self._writes_out(), t, h), "stepping", wait=False, keep=self._set_out)

    def finish_step(self) -> None:
        """Wait for the step sent by :meth:`begin_step`: take its outputs or raise its error.

        Nothing to do when no request is outstanding. A worker that died while
        stepping raises :class:`SlaveDied` naming the slave and the step's time.
        """
        if self._outstanding or self._dead is not None:
            self._wait()

    def do_step(self, t: float, h: float) -> None:
        """The whole step: :meth:`begin_step`, then wait for its reply."""
        self.begin_step(t, h)
        self._wait()

    def _set_out(self, out: Any) -> None:
        self._out = np.asarray(out, dtype=float)
        self._fresh = True

    def _refresh(self) -> None:
        self._access()
        self._set_out(self._request(("get", self._writes_out()), "reading its variables"))

    def terminate(self) -> None:
        """Terminate the worker's slave and end the worker (killed when it does not answer)."""
        self.inner.terminate()  # never set up: frees nothing but what its constructor made
        proc = getattr(self, "_proc", None)
        if proc is None:
            return
        if self._wfd >= 0 and proc.poll() is None:
            # the replies still outstanding (an overlapped step the run did not collect) come
            # before the terminate reply: read them all, so the worker never writes to a closed pipe
            waiting = len(self._outstanding) + 1
            self._outstanding.clear()
            try:
                self._doing = "terminating"
                _send(self._wfd, ("terminate",))
                ready = [self._rfd]
                while waiting and ready:
                    ready, _, _ = select.select([self._rfd], [], [], self.terminate_timeout)
                    if ready:
                        _recv(self._rfd)
                        waiting -= 1
            except (OSError, EOFError):
                waiting = 0  # the worker is gone
            if waiting:
                proc.kill()
        self._close()
        try:
            proc.wait(timeout=self.terminate_timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        self._proc = None

    # -- values -------------------------------------------------------------------------
    # Each accessor is first made on the master-side slave, never called: its checks (names,
    # types) and their one-line errors are those of the slave in process.
    def reader(self, scalars: Sequence[str]) -> Callable[[], np.ndarray]:
        """A function returning ``scalars`` as a new float array, served from the last reply.

        A read that must see inputs set since (an input, a local, an output with
        direct feedthrough), or the first read after a new reader was made, asks
        the worker first.
        """
        if not scalars:
            return lambda: np.zeros(0)
        self.inner.reader(scalars)
        for s in scalars:
            if s not in self._read_index:
                self._read_index[s] = len(self._reads)
                self._reads.append(s)
                self._fresh = False
        idx = np.array([self._read_index[s] for s in scalars])
        # outputs without direct feedthrough do not change when inputs are set: no round trip
        cached = all(self.variables[s].causality == "output" for s in scalars) and self.no_feedthrough(scalars)

        def read() -> np.ndarray:
            if not self._fresh or (self._pending and not cached) or len(self._out) < len(self._reads):
                self._refresh()
            return self._out[idx]
        return read

    def initial_reader(self, scalars: Sequence[str]) -> Callable[[], np.ndarray]:
        """As :meth:`reader`; in Initialization Mode inputs set since are sent first (rule 10)."""
        return _following_inputs(self, self.reader(scalars))

    def transfer_reader(self, scalars: Sequence[str]) -> Callable[[], np.ndarray]:
        """As :meth:`reader` (the values live in the master: no FMU buffer to lend)."""
        return self.reader(scalars)

    def writer(self, scalars: Sequence[str]) -> Callable[[np.ndarray], None]:
        """A function keeping ``scalars``' values for the next request (a step, a read that needs them)."""
        self.inner.writer(scalars)
        i = len(self._writes)
        self._writes.append(list(scalars))
        pending = self._pending

        def write(a: np.ndarray) -> None:
            pending[i] = np.array(a, dtype=float)
        return write

    def derivative_writer(self, scalars: Sequence[str], order: int) -> Callable[[np.ndarray], None]:
        """A function keeping input derivatives for the next request, applied after the pending values."""
        self.inner.derivative_writer(scalars, order)
        i = len(self._writes)
        self._writes.append((int(order), list(scalars)))  # type: ignore[arg-type]  # a derivative writer
        pending = self._dpending

        def write(a: np.ndarray) -> None:
            pending[i] = np.array(a, dtype=float)
        return write

    def text_reader(self, scalars: Sequence[str]) -> Callable[[], list[str]]:
        """A function asking the worker for String variables ``scalars`` (after any pending inputs)."""
        self.inner.text_reader(scalars)
        i = len(self._treads)
        self._treads.append(list(scalars))

        def read() -> list[str]:
            self._access()
            if self._pending:
                self._refresh()
            return self._request(("tget", i), "reading text")
        return read

    def text_writer(self, scalars: Sequence[str]) -> Callable[[Sequence[str]], None]:
        """A function setting String inputs ``scalars`` in the worker (waits)."""
        self.inner.text_writer(scalars)
        i = len(self._twrites)
        self._twrites.append(list(scalars))

        def write(a: Sequence[str]) -> None:
            self._access()
            self._fresh = False
            self._request(("tset", i, [str(x) for x in a]), "setting text")
        return write

    # -- state --------------------------------------------------------------------------
    def get_state(self) -> Any:
        """The worker's slave's state (after any pending inputs); its errors come back as they are."""
        self._access()
        return self._request(("getstate", self._writes_out()), "saving its state")

    def set_state(self, state: Any) -> None:
        """Restore a state from :meth:`get_state` in the worker and take the outputs read."""
        self._access()
        self._pending.clear()
        self._dpending.clear()
        self._set_out(self._request(("setstate", state), "restoring its state"))


def isolated(slave: Slave, explicit: bool = False) -> Slave:
    """``slave`` moved into a worker process when it can be reopened there, else ``slave`` itself.

    FMU slaves of either FMI version are moved (:class:`IsolatedSlave`); an
    in-process slave (:class:`~cosim.slaves.inprocess.InProcessSlave`: a component
    object, the table source) always stays in the master, as does a slave already
    isolated.

    Parameters
    ----------
    slave : Slave
        A slave not yet set up.
    explicit : bool
        Isolation was asked for this member itself (its own ``isolate = true``), not
        for every FMU slave of the system. Another kind of slave that cannot be
        reopened (:meth:`~cosim.slaves.base.Slave.reopen_spec` None) is then refused
        with a one-line error instead of staying in the master.

    Returns
    -------
    Slave
        The isolated slave, or ``slave``.
    """
    if isinstance(slave, IsolatedSlave) or isinstance(slave, InProcessSlave):
        return slave
    if slave.reopen_spec() is not None:
        return IsolatedSlave(slave)
    if explicit:
        raise ComponentError(f"{slave.name}: isolate = true, but its slave ({type(slave).__name__}) cannot run in "
                             "a worker process: its reopen_spec() is None (give it one, or isolate = false)")
    return slave


def _following_inputs(slave: IsolatedSlave, read: Callable[[], np.ndarray]) -> Callable[[], np.ndarray]:
    """``read`` of an isolated slave that, in Initialization Mode, first sends the inputs set since the
    last request and reads the outputs again (there they follow the inputs)."""
    def read_initial() -> np.ndarray:
        if slave._in_init and slave._pending:
            slave._refresh()
        return read()
    return read_initial
