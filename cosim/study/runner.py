"""The run process of a study worker: FMU-master runs on the main thread of a child process.

pythonfmu FMUs run Python inside the host process and cross into it at every
FMI call. Inside a Dask worker the co-simulation runs in a thread of the task
pool beside the worker's event loop and profiler, and an FMU run there was
measured 30-45 % slower than in a plain process (in-process runs were not).
Each worker therefore keeps one run process (a child started once and reused,
so the FMUs' modules and their modal data stay loaded between runs; Dask's
daemonic workers cannot use multiprocessing) in which the co-simulation runs
on the main thread. It also isolates the worker from an FMU that crashes: a
dead run process is a ``failed`` row saying how it died, and the next run
starts a new one.

The worker and its run process talk through the child's stdin and stdout
with length-prefixed pickles: a ``(system, point, keywords)`` tuple in, the
row of :func:`~cosim.study.runs.run_point` out, until the worker closes its end.
"""

from __future__ import annotations

import subprocess
import sys
from typing import Any, Mapping

from cosim.study.runs import run_point, worker_name
from cosim.study.spec import run_id

__all__ = ["run_point_isolated", "run_process", "stop_run_process"]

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
    if _RUNNER and _RUNNER[0].poll() is not None:
        _RUNNER.clear()
    if not _RUNNER:
        code = "from cosim.study.runner import _runner_main; _runner_main()"
        # stderr is the worker's: an unread pipe would block a chatty FMU
        _RUNNER.append(subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE,
                                        stdout=subprocess.PIPE))
    return _RUNNER[0]


def run_process() -> subprocess.Popen | None:
    """This process's run process, if one was started.

    Returns
    -------
    subprocess.Popen or None
    """
    return _RUNNER[0] if _RUNNER else None


def stop_run_process(timeout: float = 30.0) -> int | None:
    """End this process's run process (it leaves at the end of its input).

    Parameters
    ----------
    timeout : float
        Seconds to wait for it to leave.

    Returns
    -------
    int or None
        Its exit status, or ``None`` if there was none.

    Raises
    ------
    subprocess.TimeoutExpired
        It did not leave within ``timeout``.
    """
    if not _RUNNER:
        return None
    proc = _RUNNER.pop()
    proc.stdin.close()
    return proc.wait(timeout=timeout)


def _runner_main() -> None:
    """The run process: points in on stdin, rows out on stdout (pickles this package wrote), until EOF."""
    import os

    from cosim.slaves.base import exit_without_teardown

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
    """:func:`~cosim.study.runs.run_point` in this worker's own run process (the task of FMU-master studies).

    The run process is started on first use and reused (see
    :mod:`cosim.study.runner`); if it dies during the run, the row is
    ``failed`` with how it died, and the next run starts a new one.

    Parameters
    ----------
    system : System
        The study's system.
    point : mapping
        The run's values.
    **kw
        The keyword arguments of :func:`~cosim.study.runs.run_point`.

    Returns
    -------
    dict
        The run's row, its ``worker`` this process.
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
    row["worker"] = worker_name()
    return row
