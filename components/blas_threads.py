"""BLAS thread control for the dense linear algebra of the structural model.

The modal eigensolve, the Rayleigh-Ritz clean-up and the static-correction maps
spend their time in BLAS/LAPACK (OpenBLAS under numpy and scipy). On a small
machine that is busy with other work, OpenBLAS's worker threads fight for the
cores and the same solve takes 2-7 times longer with two threads than with one
(``benchmarks/bench_modal.py --threads``). Inside those computations the
number of BLAS threads is therefore limited, with
`threadpoolctl <https://github.com/joblib/threadpoolctl>`_ when it is
installed (``pip install threadpoolctl``, the ``fast`` extra); without it
nothing changes and BLAS keeps its own setting (the FMUs need only numpy and
scipy).

Setting: the environment variable ``COSIM_BLAS_THREADS``

* unset: 1 thread inside the structural solves (the default);
* a positive integer ``N``: ``N`` threads;
* ``0``: no limit (BLAS's own setting, e.g. ``OPENBLAS_NUM_THREADS``).

The limit holds only inside the ``with blas_threads():`` blocks and is restored
on exit; no environment variable is ever written.
"""

from __future__ import annotations

import contextlib
import os
from typing import Iterator

from .errors import ParameterError

__all__ = ["ENV", "blas_thread_limit", "blas_threads"]

#: Environment variable holding the BLAS thread limit of the structural solves.
ENV = "COSIM_BLAS_THREADS"

_depth = 0  # nesting of blas_threads blocks: only the outermost one sets the limit


def blas_thread_limit() -> int | None:
    """The limit ``COSIM_BLAS_THREADS`` asks for: a thread count, or ``None`` for no limit.

    Raises
    ------
    ParameterError
        If the variable is set to something other than a non-negative integer.
    """
    raw = os.environ.get(ENV, "").strip()
    if raw == "":
        return 1
    try:
        n = int(raw)
    except ValueError:
        n = -1
    if n < 0:
        raise ParameterError(f"{ENV} = {raw!r}: expected a non-negative integer (BLAS threads in the "
                             "structural solves; 0 = no limit)")
    return None if n == 0 else n


@contextlib.contextmanager
def blas_threads(limit: int | None | str = "env") -> Iterator[None]:
    """Limit the BLAS threads inside the block (no-op without threadpoolctl).

    Parameters
    ----------
    limit : int, None or 'env'
        Thread count, ``None`` for no limit, ``'env'`` (default) for
        :func:`blas_thread_limit`.

    Notes
    -----
    Nested blocks keep the outermost limit (threadpoolctl's library scan costs
    about a millisecond, so it is done once).
    """
    global _depth
    n = blas_thread_limit() if limit == "env" else limit
    if _depth > 0 or n is None:
        _depth += 1
        try:
            yield
        finally:
            _depth -= 1
        return
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # optional: BLAS keeps its own setting
        ctx: contextlib.AbstractContextManager = contextlib.nullcontext()
    else:
        ctx = threadpool_limits(limits=int(n), user_api="blas")
    _depth += 1
    try:
        with ctx:
            yield
    finally:
        _depth -= 1
