"""SIGINT, SIGTERM and SIGHUP during a run: noted at once, acted on between macro steps.

Our FMUs are pythonfmu FMUs: their Python code runs inside the master's
interpreter, called through ctypes. A Python signal handler runs in the main
thread between two bytecodes, wherever they are, so a handler that raises
(Python's default ``KeyboardInterrupt``) raises *inside the FMU's code* when
the signal lands during an FMI call: pythonfmu turns it into a fatal FMI
status (``fmi2DoStep failed with status 4``), a C++ exception whose clean-up
corrupts the interpreter (a segfault later), or swallows it. The same
happens during start-up (``fmi2Instantiate``, initialisation) and teardown
(``fmi2Terminate``).

So while a :func:`deferred` block is active the handlers only *note* the
signal (:attr:`Deferral.pending`); they never raise, however many signals
arrive. The run loop asks :meth:`Deferral.check` between macro steps, where
nothing foreign is on the stack, and ends the run there with
:class:`cosim.errors.Interrupted` (carrying the signal number), after which
the observers close their files. When the outermost block ends, a signal
nobody handled is delivered the ordinary way: ``KeyboardInterrupt`` for
SIGINT; SIGTERM and SIGHUP with their previous handler (by default they end
the process), so a script keeps Python's behaviour, only later and with its
results saved.

The ``cosim`` command holds the deferral for its whole life (:meth:`Deferral.hold`)
and turns a signal into one line and exit status ``128 + signum`` (130, 143,
129) itself. Only handlers still at their defaults are replaced, and only in
the main thread; elsewhere nothing changes.
"""

from __future__ import annotations

import signal
import threading
from contextlib import contextmanager
from typing import Any, Iterator

__all__ = ["Deferral", "deferral", "deferred", "HANDLED", "signal_name", "stopped_words"]

#: The signals a run ends cleanly on.
HANDLED: tuple[int, ...] = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, n))


def signal_name(signum: int) -> str:
    """``'SIGINT'`` for 2, and so on."""
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


def stopped_words(signum: int) -> str:
    """``'interrupted'`` for SIGINT, ``'stopped by SIGTERM'`` for the others (for messages)."""
    return "interrupted" if signum == signal.SIGINT else f"stopped by {signal_name(signum)}"


def _is_default(signum: int, handler: Any) -> bool:
    if signum == signal.SIGINT:
        return handler is signal.default_int_handler
    return handler == signal.SIG_DFL


class Deferral:
    """The process's signal deferral (use the module-level :data:`deferral`)."""

    def __init__(self) -> None:
        self.received: list[int] = []  # every signal noted, in order
        self._unhandled: list[int] = []
        self._depth = 0
        self._held = False
        self._old: dict[int, Any] = {}

    # ------------------------------------------------------------------ state
    @property
    def active(self) -> bool:
        """Whether our handlers are installed."""
        return bool(self._old)

    @property
    def held(self) -> bool:
        """Whether :meth:`hold` is in force."""
        return self._held

    @property
    def pending(self) -> int | None:
        """The first signal not yet acted on, or ``None``."""
        return self._unhandled[0] if self._unhandled else None

    @property
    def count(self) -> int:
        """How many signals arrived since the deferral was installed."""
        return len(self.received)

    def check(self, where: str = "") -> None:
        """Raise :class:`cosim.errors.Interrupted` if a signal is pending (it stays pending).

        Its message is ``interrupted`` (SIGINT) or ``stopped by SIGTERM``, then ``where``.
        """
        if self._unhandled:
            from cosim.errors import Interrupted

            s = self._unhandled[0]
            raise Interrupted(f"{stopped_words(s)} {where}".strip(), signum=s)

    def take(self) -> int | None:
        """The pending signal, now handled by the caller (it will not be delivered again)."""
        s = self.pending
        self._unhandled.clear()
        return s

    # ------------------------------------------------------------------ handlers
    def _handle(self, signum: int, frame: Any) -> None:
        # never raise here: this may run inside an FMU's Python code
        self.received.append(signum)
        if signum not in self._unhandled:
            self._unhandled.append(signum)

    def _install(self) -> None:
        if self._old or threading.current_thread() is not threading.main_thread():
            return
        for s in HANDLED:
            old = signal.getsignal(s)
            if _is_default(s, old):
                self._old[s] = old
                signal.signal(s, self._handle)
        self.received.clear()

    def _uninstall(self, deliver: bool) -> None:
        old, self._old = self._old, {}
        for s, h in old.items():
            signal.signal(s, h)
        pending, self._unhandled = list(self._unhandled), []
        if deliver and pending:
            s = pending[0]
            if s == signal.SIGINT:
                raise KeyboardInterrupt
            signal.raise_signal(s)  # the previous (default) handler: the process ends by it

    def enter(self) -> None:
        """Start a deferred block (nests; nothing outside the main thread, where signals never land)."""
        if threading.current_thread() is not threading.main_thread():
            return
        if self._depth == 0 and not self._held:
            self._install()
        self._depth += 1

    def exit(self, deliver: bool = True) -> None:
        """End a deferred block; the outermost delivers a signal nobody took (see module docstring)."""
        if threading.current_thread() is not threading.main_thread():
            return
        self._depth -= 1
        if self._depth == 0 and not self._held:
            self._uninstall(deliver)

    def hold(self) -> None:
        """Install the handlers until :meth:`release` (the ``cosim`` command, from its first line)."""
        self._held = True
        self._install()

    def ignore_from_now(self) -> None:
        """Ignore the handled signals (``SIG_IGN``) for the rest of the process; nothing pending is delivered.

        For a process whose work is done and saved (the ``cosim`` command before it exits):
        Python's finalisation puts the default handler back in place of a Python one, so a
        late signal would end the process by it, but leaves an ignored signal ignored.
        Only the signals whose handlers are ours (:attr:`active`) change.
        """
        old, self._old = self._old, {}
        self._held, self._unhandled = False, []
        for s in old:
            signal.signal(s, signal.SIG_IGN)

    def release(self, deliver: bool = True) -> None:
        """Undo :meth:`hold`; a pending signal is delivered (``deliver``) or dropped."""
        self._held = False
        if self._depth == 0:
            self._uninstall(deliver)


#: The process-wide deferral.
deferral = Deferral()


@contextmanager
def deferred() -> Iterator[Deferral]:
    """A block in which SIGINT/SIGTERM/SIGHUP are only noted (see module docstring)."""
    deferral.enter()
    ok = False
    try:
        yield deferral
        ok = True
    finally:
        deferral.exit(deliver=ok)
