"""``python -m cosim``: the same as the ``cosim`` command."""

from .cli import console_main

console_main()
