"""Systems: members, parameters and connections, built in Python or read from TOML or SSP files."""

from cosim.system.system import MASTERS, MAX_SYSTEM_FILE_BYTES, ComponentSpec, Connection, System, algebraic_loops

__all__ = ["System", "ComponentSpec", "Connection", "MASTERS", "MAX_SYSTEM_FILE_BYTES", "algebraic_loops"]
