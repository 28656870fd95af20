"""Slaves: what the master steps.

One slave interface (:class:`~cosim.slaves.base.Slave`) with its implementations: the
in-process slave (a component object called directly), FMU slaves (FMI 2.0 and 3.0
co-simulation), the table source, and isolation in a worker process as a wrapper.
"""

from cosim.slaves.base import FMUSlave, InProcessSlave, PortInfo, Slave, VarInfo, group_ports, start_value

__all__ = ["VarInfo", "PortInfo", "Slave", "InProcessSlave", "FMUSlave", "group_ports", "start_value"]
