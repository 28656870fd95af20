"""The ``cosim`` command line (``cosim.cli.main``), ``cosim inspect`` and the port tables."""
