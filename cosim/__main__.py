"""``python -m cosim``: the same as the ``cosim`` command."""

from cosim.core.signals import deferral

deferral.hold()  # before the heavy imports: a Ctrl-C now is noted, not raised in an import (cosim.core.signals)

from cosim.cli.main import console_main  # noqa: E402

console_main()
