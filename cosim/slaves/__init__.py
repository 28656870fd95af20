"""Slaves: what the master steps.

One slave interface (:class:`~cosim.slaves.base.Slave`, with the variable view
:class:`~cosim.slaves.base.VarInfo` / :class:`~cosim.slaves.base.PortInfo`) and its
implementations, one module each:

* :mod:`cosim.slaves.inprocess`: :class:`InProcessSlave`, a component object called directly;
* :mod:`cosim.slaves.fmu`: :class:`FMUBase`, what FMI 2.0 and FMI 3.0 FMU slaves share
  (checks, the FMU's log and the error rule, life cycle, state), and the process-wide
  rules for FMU libraries (:func:`exit_without_teardown`);
* :mod:`cosim.slaves.fmi2`: :class:`FMUSlave`, FMI 2.0 co-simulation (hot path in
  :mod:`cosim.slaves.fastfmi`);
* :mod:`cosim.slaves.fmi3`: :class:`FMU3Slave`, FMI 3.0 co-simulation, and
  :func:`open_fmu`, which picks the class of an FMU file;
* :mod:`cosim.slaves.isolation`: :class:`IsolatedSlave`, any slave that can be reopened
  (an FMU slave of either version) run in a worker process of its own;
* :mod:`cosim.slaves.table_source`, :mod:`cosim.slaves.archive`, :mod:`cosim.slaves.cache`:
  the table source, FMU archive checks, the FMU cache.
"""

from cosim.slaves.base import PortInfo, Slave, VarInfo, group_ports
from cosim.slaves.fmi2 import FMUSlave
from cosim.slaves.fmi3 import FMU3Slave, open_fmu
from cosim.slaves.fmu import FMUBase, exit_without_teardown, fmus_loaded, start_value
from cosim.slaves.inprocess import InProcessSlave

__all__ = ["VarInfo", "PortInfo", "Slave", "group_ports", "InProcessSlave", "FMUBase", "FMUSlave", "FMU3Slave",
           "open_fmu", "start_value", "exit_without_teardown", "fmus_loaded"]
