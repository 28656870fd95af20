"""SSP 1.0 and 2.0 archives: import (``cosim run system.ssp``) and export (``cosim export-ssp``,
``--ssp 2`` for SSP 2.0: :mod:`~cosim.system.ssp.ssp2`).

An SSP (System Structure and Parameterization, Modelica Association, 1.0) archive is
a zip holding ``SystemStructure.ssd`` (the system: components, connectors,
connections, parameter bindings, units, default experiment), the component FMUs
(usually under ``resources/``) and parameter sets (``.ssv``).

* :func:`read_ssp` reads an archive into the same :class:`~cosim.system.system.System` the
  TOML reader builds, so every check of the system (names, causality, types, units,
  one source per input, start values) is the system's own, at
  :meth:`~cosim.system.system.System.build`. Here are only the SSP-specific ones: the archive
  (no ``..``, absolute or symlink entries; bounded size and compression ratio), the
  SSD, SSV, SSM and SSB against the SSP 1.0 XML schemas that fmpy ships, and the SSD's
  references (components, connectors, connector kinds and types, parameter names).
  Nested systems are flattened (component ``B.C`` becomes ``B_C``); names that are
  not identifiers (``"Lag 1"``) become identifiers (``Lag_1``). Parameter mappings
  (inline or ``.ssm``) and unit conversions of bound values are applied
  (:mod:`~cosim.system.ssp.mapping`). Signal dictionaries (inline or ``.ssb``) are resolved
  into the direct connections they stand for (:mod:`~cosim.system.ssp.dictionary`; export writes
  direct connections). What is not supported (connection transformations, connector unit
  conversions, model-exchange or non-FMU components) is refused with one line naming the element.
* :func:`write_ssp` writes a system as an archive: its FMUs (ours built into the
  cache as for ``--master fmu``) under ``resources/``, every parameter value the
  master would set in ``resources/<component>.ssv`` bound on its component (FMI scalar
  names), start and stop time as the ``DefaultExperiment``; what SSP 1.0 cannot say
  (macro step, algorithm, stepping order, recording, per-component step multiples,
  explicit conversions) goes into annotations of type :data:`ANNOTATION_TYPE`, which
  :func:`read_ssp` reads back: export then import gives the same run, bit for bit. The
  base step and the step multiples are also written as the Open Simulation Platform's
  annotations (:data:`OSP_TYPE`), where libcosim reads them; :func:`read_ssp` falls back
  to those when ours are absent.

FMUs taken out of an archive are stored by content hash under
``$COSIM_FMU_CACHE/ssp/`` (written to a temporary name, then renamed: a failure
leaves nothing behind), so nothing is extracted twice and no temporary folder
outlives a run.

The package, by concern: :mod:`~cosim.system.ssp.schema` (namespaces, names, the error
class, XML parsing and the schemas), :mod:`~cosim.system.ssp.archive` (opening an archive
safely, with the rules of :mod:`cosim.util.zipsafe`, and the FMU cache),
:mod:`~cosim.system.ssp.units`, the reader (:mod:`~cosim.system.ssp.reader` with
:mod:`~cosim.system.ssp.elements`, :mod:`~cosim.system.ssp.components`,
:mod:`~cosim.system.ssp.parameters`, :mod:`~cosim.system.ssp.connections`, :mod:`~cosim.system.ssp.dictionary`,
:mod:`~cosim.system.ssp.experiment`) and the writer (:mod:`~cosim.system.ssp.writer`).
"""

from cosim.system.ssp.archive import MAX_ENTRIES, MAX_RATIO, MAX_TOTAL_BYTES, MAX_XML_BYTES, archive_path, ssd_text
from cosim.system.ssp.elements import identifier
from cosim.system.ssp.reader import read_ssp
from cosim.system.ssp.schema import (ANNOTATION_TYPE, COSIM_NS, NS, OMS_TYPE, OSP_NS, OSP_TYPE, SSPError,
                                     format_double, schema_dir, validate)
from cosim.system.ssp.writer import write_ssp

__all__ = ["SSPError", "read_ssp", "ssd_text", "write_ssp", "validate", "schema_dir", "identifier",
           "archive_path", "format_double", "ANNOTATION_TYPE",
           "COSIM_NS", "OSP_NS", "OSP_TYPE", "OMS_TYPE", "NS", "MAX_ENTRIES", "MAX_TOTAL_BYTES", "MAX_RATIO",
           "MAX_XML_BYTES"]
