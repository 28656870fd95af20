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

The worker and its run process talk through two pipes with the framed pickles
of :mod:`cosim.util.pipes` (the child is started by
:func:`~cosim.util.pipes.start_worker`): a ``(system, point, keywords)`` tuple
in, the row of :func:`~cosim.study.runs.run_point` out, until the worker closes
its end.
"""

from __future__ import annotations

import os
import subprocess
import sys
from typing import Any, Mapping

from cosim.study.runs import run_point, worker_name
from cosim.study.spec import run_id
from cosim.util.pipes import Worker, recv, send, start_worker

__all__ = ["run_point_isolated", "run_process", "stop_run_process"]

_RUNNER: list[Worker] = []  # this worker's run process, started on first use
_RUNNER_CODE = ("import sys; from cosim.study.runner import _runner_main; "
                "_runner_main(int(sys.argv[1]), int(sys.argv[2]))")


def _close(worker: Worker) -> None:
    for fd in (worker.wfd, worker.rfd):
        try:
            os.close(fd)
        except OSError:
            pass


def _runner() -> Worker:
    if _RUNNER and _RUNNER[0].proc.poll() is not None:
        _close(_RUNNER.pop())
    if not _RUNNER:
        # stdout and stderr are the worker's: an unread pipe would block a chatty FMU
        _RUNNER.append(start_worker(_RUNNER_CODE))
    return _RUNNER[0]


def run_process() -> subprocess.Popen | None:
    """This process's run process, if one was started.

    Returns
    -------
    subprocess.Popen or None
    """
    return _RUNNER[0].proc if _RUNNER else None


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
    worker = _RUNNER.pop()
    os.close(worker.wfd)
    try:
        return worker.proc.wait(timeout=timeout)
    finally:
        os.close(worker.rfd)


def _runner_main(rfd: int, wfd: int) -> None:
    """The run process: points in on ``rfd``, rows out on ``wfd`` (pickles this package wrote), until EOF."""
    from cosim.slaves.fmu import exit_without_teardown

    sys.stdout = sys.stderr  # what a model prints goes to the worker's stderr, as it always did
    while True:
        try:
            system, point, kw = recv(rfd)
        except EOFError:
            break
        send(wfd, run_point(system, point, **kw))
    exit_without_teardown(0)  # pythonfmu's binary can abort at exit (a use-after-free)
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

    worker = _runner()
    try:
        send(worker.wfd, (system, dict(point), kw))
        row = recv(worker.rfd)
    except (EOFError, BrokenPipeError, OSError):
        code = worker.proc.wait()
        _RUNNER.clear()
        _close(worker)
        how = f"signal {_signal.Signals(-code).name}" if code < 0 else f"exit status {code}"
        row = {"run_id": run_id(point), "index": kw.get("index", 0), **point,
               **{m.name: float("nan") for m in kw.get("metrics", ())}, "status": "failed",
               "error": f"the run's process died ({how}); see the worker's log", "wall_s": float("nan")}
    row["worker"] = worker_name()
    return row
