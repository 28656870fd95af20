"""What ``cosim run`` and ``cosim sweep`` tell a person at a terminal while they work.

The progress bar is an observer (:class:`cosim.observers.base.ProgressBar`); the FMU
builds of a first run are announced here: one line per build on stderr, from the
``cosim.slaves.cache`` logger. Like the bar, the lines appear on a terminal only, so
scripts, pipes and tests see the same stderr as before (errors only, one line each).
"""

from __future__ import annotations

import logging
import sys
from typing import TextIO

__all__ = ["announce_builds"]

_HANDLER_NAME = "cosim-build-notice"


def announce_builds(stream: TextIO | None = None, force: bool = False) -> bool:
    """Print one line per FMU build (``cosim: building Thermal.fmu ...``) on ``stream``.

    Parameters
    ----------
    stream : text stream, optional
        Where the lines go (default ``sys.stderr`` at the time of the call).
    force : bool
        Announce even when ``stream`` is not a terminal.

    Returns
    -------
    bool
        Whether builds are announced (a terminal, or ``force``). Calling it again
        replaces the earlier handler, so a line is never printed twice.
    """
    stream = sys.stderr if stream is None else stream
    logger = logging.getLogger("cosim.slaves.cache")
    for h in list(logger.handlers):
        if h.get_name() == _HANDLER_NAME:
            logger.removeHandler(h)
    if not (force or (hasattr(stream, "isatty") and stream.isatty())):
        return False
    handler = logging.StreamHandler(stream)
    handler.set_name(_HANDLER_NAME)
    handler.setFormatter(logging.Formatter("cosim: %(message)s"))
    logger.addHandler(handler)
    logger.setLevel(logging.INFO)
    logger.propagate = False
    return True
