"""Where a study runs: a Dask ``LocalCluster`` on this machine or the scheduler of a remote one.

Each run is one task on a ``dask.distributed`` cluster (a ``LocalCluster`` of
single-threaded worker processes on 127.0.0.1 by default,
:func:`local_cluster`), one co-simulation per worker process at a time.
:func:`connect` reaches a remote scheduler; :func:`ship_fmus` sends the FMUs
the client built to every worker once (``Client.scatter(broadcast=True)``).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping

from cosim.errors import one_line
from cosim.study.spec import StudyError

if TYPE_CHECKING:
    from distributed import Client, LocalCluster

__all__ = ["local_cluster", "connect", "dashboard_link", "ship_fmus"]


def local_cluster(workers: int | None = None, **kwargs: Any) -> LocalCluster:
    """A ``LocalCluster`` of single-threaded worker processes on 127.0.0.1 (use as a context manager).

    The dashboard is on a free port of 127.0.0.1 (when bokeh is installed).

    Parameters
    ----------
    workers : int, optional
        Number of worker processes (default: the number of CPUs).
    **kwargs
        More arguments of :class:`distributed.LocalCluster` (they win over the defaults).

    Returns
    -------
    distributed.LocalCluster
    """
    import logging

    from distributed import LocalCluster

    opts = dict(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                host="127.0.0.1", dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR)
    opts.update(kwargs)
    return LocalCluster(**opts)


def connect(address: str, timeout: float = 10.0) -> Client:
    """A ``Client`` of the scheduler at ``address``.

    Parameters
    ----------
    address : str
        The scheduler, e.g. ``tcp://host:8786``.
    timeout : float
        Seconds to wait for it.

    Returns
    -------
    distributed.Client

    Raises
    ------
    StudyError
        The scheduler cannot be reached (one line).
    """
    from distributed import Client

    try:
        return Client(address, timeout=timeout)
    except Exception as exc:
        raise StudyError(f"cannot reach the Dask scheduler at {address}: {one_line(exc, with_type=True)}") from None


def dashboard_link(client: Any) -> str | None:
    """The dashboard address of ``client``'s cluster, if it serves one.

    Parameters
    ----------
    client : distributed.Client

    Returns
    -------
    str or None
    """
    try:
        info = client.scheduler_info()
        if "dashboard" not in info.get("services", {}):
            return None
        return client.dashboard_link
    except Exception:
        return None


def ship_fmus(client: Any, fmus: Mapping[str, tuple[str, str, Path]]) -> dict[str, tuple[str, str, Any]]:
    """Send the bytes of every FMU to every worker of ``client``, once per distinct file.

    Parameters
    ----------
    client : distributed.Client
    fmus : mapping
        Key to ``(sha256, file name, path)``, as
        :func:`~cosim.study.runs.prepare_fmus` returns.

    Returns
    -------
    dict
        Key to ``(sha256, file name, future of the bytes)``, for
        :func:`~cosim.study.runs.run_point` on the workers.
    """
    shipped: dict[str, tuple[str, str, Any]] = {}
    blobs: dict[str, Any] = {}
    for key, (sha, name, path) in fmus.items():
        if sha not in blobs:
            blobs[sha] = client.scatter(path.read_bytes(), broadcast=True, hash=False)
        shipped[key] = (sha, name, blobs[sha])
    return shipped
