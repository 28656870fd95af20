"""SSP 1.0 archives: import (``cosim run system.ssp``) and export (``cosim export-ssp``).

The implementation lives in :mod:`cosim.system.ssp.reader`; this package exports its public names.
"""

from cosim.system.ssp.reader import (ANNOTATION_TYPE, COSIM_NS, MAX_ENTRIES, MAX_RATIO, MAX_TOTAL_BYTES,
                                     MAX_XML_BYTES, NS, OMS_TYPE, OSP_NS, OSP_TYPE, SSPError, archive_path,
                                     format_double, identifier, read_ssp, schema_dir, ssd_text, validate,
                                     write_ssp)

__all__ = ["SSPError", "read_ssp", "ssd_text", "write_ssp", "validate", "schema_dir", "identifier",
           "archive_path", "format_double", "ANNOTATION_TYPE",
           "COSIM_NS", "OSP_NS", "OSP_TYPE", "OMS_TYPE", "NS", "MAX_ENTRIES", "MAX_TOTAL_BYTES", "MAX_RATIO", "MAX_XML_BYTES"]
