"""``python -m cosim``: the same as the ``cosim`` command."""

from .signals import deferral

deferral.hold()  # before the heavy imports: a Ctrl-C now is noted, not raised in an import (cosim.signals)

from .cli import console_main  # noqa: E402

console_main()
