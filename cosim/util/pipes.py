"""Pickled messages over pipes to a worker process, and the launcher of such a worker.

One protocol for every worker process of the master (the isolated FMU slaves
of :mod:`cosim.slaves.isolation` and the run process of a study worker,
:mod:`cosim.study.runner`): each message is an 8-byte little-endian length
(``"<Q"``, so no size limit in practice) followed by that many bytes of
pickle. Both ends are this package, so the pickles are trusted. The functions
work on raw file descriptors (no buffering: a message is written by as few
``write`` calls as the pipe takes, and read exactly).

A closed pipe reads as :class:`EOFError`: at a message boundary (the other
end finished) or inside a message (it died while writing). Writing to a pipe
whose reader is gone raises :class:`BrokenPipeError`.

:func:`start_worker` starts ``python -c CODE RFD WFD ARGS...`` with two new
pipes whose child ends it passes by number; the worker reads its requests
from ``RFD`` and writes its replies to ``WFD``::

    worker = start_worker("import sys; from mypkg import serve; serve(int(sys.argv[1]), int(sys.argv[2]))")
    send(worker.wfd, ("add", 1, 2))
    reply = recv(worker.rfd)
"""

from __future__ import annotations

import os
import pickle
import struct
import subprocess
import sys
from typing import Any, Mapping, NamedTuple

__all__ = ["HEADER", "send", "recv", "read_exact", "Worker", "start_worker"]

#: The length header of every message: 8 bytes, little-endian unsigned.
HEADER = struct.Struct("<Q")


def send(fd: int, obj: Any) -> None:
    """Write one message: ``obj`` pickled, after its length.

    Parameters
    ----------
    fd : int
        File descriptor of the writing end of a pipe.
    obj : object
        Anything picklable.

    Raises
    ------
    BrokenPipeError
        The reading end is closed (the other process is gone).
    """
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    view = memoryview(HEADER.pack(len(data)) + data)
    while view:
        n = os.write(fd, view)
        view = view[n:]


def read_exact(fd: int, n: int) -> bytes | bytearray:
    """Read exactly ``n`` bytes from ``fd``.

    Parameters
    ----------
    fd : int
        File descriptor of the reading end of a pipe.
    n : int
        Number of bytes.

    Returns
    -------
    bytes or bytearray

    Raises
    ------
    EOFError
        The pipe closed before ``n`` bytes came.
    """
    if n <= 1 << 20:  # one small message: usually a single read
        first = os.read(fd, n)
        if len(first) == n:
            return first
        if not first:
            raise EOFError(f"the pipe (fd {fd}) was closed by the other end (0 of {n} bytes read)")
        buf = bytearray(n)
        buf[:len(first)] = first
        got = len(first)
    else:  # a large one straight into its buffer
        buf = bytearray(n)
        got = 0
    view = memoryview(buf)
    while got < n:
        k = os.readv(fd, [view[got:]])
        if not k:
            raise EOFError(f"the pipe (fd {fd}) was closed by the other end ({got} of {n} bytes read)")
        got += k
    return buf


def recv(fd: int) -> Any:
    """Read one message written by :func:`send` and return the object.

    Parameters
    ----------
    fd : int
        File descriptor of the reading end of a pipe.

    Returns
    -------
    object

    Raises
    ------
    EOFError
        The pipe closed: at a message boundary (the writer finished or died
        between messages) or inside a message (it died while writing).
    """
    (n,) = HEADER.unpack(read_exact(fd, HEADER.size))
    return pickle.loads(read_exact(fd, n))


class Worker(NamedTuple):
    """A started worker process and the parent's ends of its two pipes.

    Attributes
    ----------
    proc : subprocess.Popen
        The process.
    wfd : int
        Where the parent writes the worker's requests.
    rfd : int
        Where the parent reads the worker's replies.
    """

    proc: subprocess.Popen
    wfd: int
    rfd: int


def start_worker(code: str, *args: str, env: Mapping[str, str] | None = None,
                 start_new_session: bool = False) -> Worker:
    """Start ``python -c code RFD WFD *args`` connected by two new pipes.

    The child gets the reading end of the request pipe as ``sys.argv[1]``
    and the writing end of the reply pipe as ``sys.argv[2]`` (inherited file
    descriptors; no other descriptor is inherited), then ``args``. Its stdin
    is ``/dev/null``, its stdout and stderr are this process's. The parent
    keeps the other two ends and closes them when the worker is done (closing
    ``wfd`` is the worker's EOF).

    Parameters
    ----------
    code : str
        Python source run by the child's interpreter (``sys.executable``).
    *args : str
        More command-line arguments of the child.
    env : mapping, optional
        The child's environment (default: this process's).
    start_new_session : bool
        Run the child in a session of its own (a Ctrl-C on the terminal then
        does not reach it).

    Returns
    -------
    Worker

    Raises
    ------
    OSError
        The process could not be started (no descriptor stays open).
    """
    c2w_r, c2w_w = os.pipe()
    w2c_r, w2c_w = os.pipe()
    try:
        proc = subprocess.Popen([sys.executable, "-c", code, str(c2w_r), str(w2c_w), *args], pass_fds=(c2w_r, w2c_w),
                                stdin=subprocess.DEVNULL, env=env, start_new_session=start_new_session)
    except BaseException:
        for fd in (c2w_r, c2w_w, w2c_r, w2c_w):
            os.close(fd)
        raise
    os.close(c2w_r)
    os.close(w2c_w)
    return Worker(proc, c2w_w, w2c_r)
