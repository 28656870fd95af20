"""Export: a system written as an SSP 1.0 archive (``cosim export-ssp``).

Its FMUs (ours built into the cache as for ``--master fmu``) go under ``resources/``, every
parameter value the master would set into one parameter set named after the system: as
``resources/<system>.ssv`` bound on the system (names qualified by component, ``mass1.m``:
OMSimulator's form), and, with the same name, each component's values as
``resources/<component>.ssv`` bound on the component (FMI scalar names), which is what ECOS
and libcosim read (neither reads a system's bindings; ECOS applies one named set, libcosim
a component's first); start and stop time into the ``DefaultExperiment``; what SSP 1.0 cannot say
(macro step, algorithm, stepping order, recording, per-component step multiples, explicit
conversions) into annotations of type :data:`~cosim.system.ssp.schema.ANNOTATION_TYPE`, and the
base step and step multiples also into the Open Simulation Platform's annotations, where libcosim
reads them. The archive is reproducible (fixed dates, no time stamp).
"""

from __future__ import annotations

import hashlib
import os
import re
import zipfile
from pathlib import Path
from typing import Any, Callable

from cosim.system.ssp.schema import ANNOTATION_TYPE, COSIM_NS, FMU_MIME, NS, OSP_NS, OSP_TYPE, SSD_NAME, SSPError, \
    format_double, q
from cosim.system.ssp.ssp2 import check
from cosim.system.ssp.units import unit_elements

__all__ = ["write_ssp", "param_scalars", "exportable"]

_FIXED_DATE = (1980, 1, 1, 0, 0, 0)  # reproducible archives


def param_scalars(slave: Any, key: str, val: Any) -> list[tuple[str, Any]]:
    """The scalars one parameter entry sets, as :meth:`FMUSlave.set_parameters` sets them.

    Parameters
    ----------
    slave : Slave
        The member's slave (its ``variables`` and ``ports``).
    key : str
        The parameter's name: a scalar or a port.
    val : object
        Its value (a port's: a sequence, or one value for every element).

    Returns
    -------
    list of tuple
        ``(scalar, value)`` pairs.
    """
    if key in slave.variables and key not in slave.ports or key in slave.ports and not slave.ports[key].size:
        return [(key, val)]
    if key in slave.ports:
        names = list(slave.ports[key].scalars)
        vals = list(val) if isinstance(val, (list, tuple)) else [val] * len(names)
        if len(vals) != len(names):
            raise SSPError(f"{slave.name}: parameter {key} = {val!r}: expected {len(names)} values")
        return list(zip(names, vals))
    return [(key, val)]


def exportable(comp: str, scalar: str, typ: str, x: Any) -> Any:
    """A parameter value as its SSV type holds it, or a one-line error.

    Parameters
    ----------
    comp, scalar : str
        The component and scalar, for the message.
    typ : str
        The FMU variable's type.
    x : object
        The value (numpy scalars become Python ones).

    Returns
    -------
    object
        ``x``, checked.
    """
    import numpy as np

    if isinstance(x, np.generic):
        x = x.item()
    ok = {"Real": isinstance(x, (int, float)) and not isinstance(x, bool),
          "Integer": isinstance(x, int) and not isinstance(x, bool) or isinstance(x, float) and x.is_integer(),
          "Enumeration": isinstance(x, int) and not isinstance(x, bool),
          "Boolean": isinstance(x, bool) or x in (0, 1),
          "String": isinstance(x, str)}.get(typ, False)
    if not ok:
        raise SSPError(f"{comp}: parameter {scalar} = {x!r}: expected {'an' if typ[0] in 'IE' else 'a'} {typ}")
    return x


def write_ssp(system: Any, out: str | Path, fmu_dir: str | Path | None = None,
              version: str = "1.0") -> dict[str, int]:
    """Write ``system`` as an SSP 1.0 archive (or SSP 2.0 on request).

    Parameters
    ----------
    system : System
        Every member must run as an FMU (a registered model with an FMU, or an FMU file).
    out : path
        The ``.ssp`` file to write (replaced atomically).
    fmu_dir : path, optional
        Prebuilt FMUs, as for ``cosim run --fmu-dir``.
    version : {"1.0", "2.0"}
        The SSP version of the SSD and the SSV files. SSP 2.0 keeps 1.0's namespaces and
        elements (``ssc:Real`` stays valid in 2.0): the files are the same but for their
        ``version``, checked as :func:`cosim.system.ssp.ssp2.check` says.

    Returns
    -------
    dict
        Counts: ``components``, ``fmus``, ``connections``, ``parameters``.
    """
    from lxml import etree

    from cosim.slaves.fmi2 import FMUSlave

    if version not in ("1.0", "2.0"):
        raise SSPError(f"{system.name}: SSP version {version!r}; export writes SSP '1.0' or '2.0'")
    if getattr(system, "groups", None):
        raise SSPError(f"{system.name}: model-exchange group(s) {sorted(system.groups)}: SSP has no such "
                       "grouping; write the members ungrouped (each a model-exchange component) or use a system "
                       "file (System.to_toml)")
    out = Path(out)
    ex = system.build(master="fmu", fmu_dir=fmu_dir)  # every check of the system, FMUs built
    try:
        # any slave of an FMU file (FMUSlave, or another kind with a path and variables)
        inproc = [n for n, m in ex.members.items()
                  if not (isinstance(m.slave, FMUSlave) or getattr(m.slave, "path", None) is not None
                          and Path(m.slave.path).is_file() and hasattr(m.slave, "variables"))]
        if inproc:
            raise SSPError(f"{system.name}: component(s) {inproc} run in process only (no FMU); "
                           "an SSP archive holds FMUs")
        if not isinstance(system.algorithm, str):
            raise SSPError(f"{system.name}: algorithm {system.algorithm!r} is an object; SSP export stores "
                           "a registered algorithm name")
        return _write(system, ex, out, etree, version)
    finally:
        for m in ex.members.values():
            m.slave.terminate()


def _fmu_files(ex: Any) -> tuple[dict[str, str], dict[str, Path], dict[str, Any]]:
    """One archive entry per distinct FMU content: each member's entry, each entry's file, and
    the FMUs' unit definitions (the first of each name)."""
    from fmpy import read_model_description

    files: dict[str, str] = {}  # sha -> arcname
    sources: dict[str, str] = {}
    paths: dict[str, Path] = {}
    unit_defs: dict[str, Any] = {}
    for name, m in ex.members.items():
        p = Path(m.slave.path)
        sha = hashlib.sha256(p.read_bytes()).hexdigest()
        if sha not in files:
            stem = re.sub(r"[^\w.+-]", "_", m.slave.model_name or p.stem)
            arc, i = f"resources/{stem}.fmu", 2
            while arc in files.values():
                arc, i = f"resources/{stem}_{i}.fmu", i + 1
            files[sha] = arc
            paths[arc] = p
            md = read_model_description(str(p), validate=False)
            _no_array_ports(name, p, md)
            for u in md.unitDefinitions or []:
                unit_defs.setdefault(u.name, u)
        sources[name] = files[sha]
    return sources, paths, unit_defs


def _no_array_ports(name: str, path: Path, md: Any) -> None:
    """A one-line SSPError when an FMI 3 FMU's parameters, inputs or outputs are arrays.

    SSP 1.0 connectors and parameters name FMU variables, which are scalars: an array ``x``
    has no variable ``x[1]`` to connect or set (FMI 3 FMUs of ours are scalars unless built
    with arrays).
    """
    arrays = [v.name for v in md.modelVariables if getattr(v, "shape", None)
              and v.causality in ("parameter", "structuralParameter", "input", "output")]
    if arrays:
        raise SSPError(f"{name}: {path.name} declares FMI 3 array variable(s) {', '.join(arrays[:3])}"
                       f"{' ...' if len(arrays) > 3 else ''}; SSP 1.0 connectors and parameters are scalar "
                       "variables (build the FMU with scalars: cosim build --fmi 3 without --fmi3-arrays)")


def _parameter_sets(ex: Any, unit_defs: dict[str, Any], E: Callable, S: Callable,
                    set_name: str, version: str = "1.0") -> tuple[dict[str, Any], Any, int]:
    """Every value set on the FMUs, as scalars, in one parameter set named ``set_name``.

    Returns the ``ssv:ParameterSet`` of each component that has values (bare variable names,
    bound on the component: what ECOS and libcosim read), the same values as one set of the
    system (names qualified by component, ``mass1.m``, bound on the system: OMSimulator's
    form), or None when there are none; and the number of values.
    """
    def new_set() -> tuple[Any, Any]:
        pset = E(q("ssv", "ParameterSet"), nsmap={"ssv": NS["ssv"], "ssc": NS["ssc"]})
        pset.set("version", version)
        pset.set("name", set_name)
        return pset, S(pset, q("ssv", "Parameters"))

    ssvs: dict[str, Any] = {}  # component -> ParameterSet
    system_set, system_list = new_set()
    system_units: set[str] = set()
    n_params = 0
    for name, m in ex.members.items():
        s = m.slave
        pset, plist = new_set()
        ssv_units: set[str] = set()
        for key, val in m.parameters.items():
            for scalar, x in param_scalars(s, key, val):
                v = s.variables[scalar]
                x = exportable(name, scalar, v.type, x)
                for where, qualified in ((plist, scalar), (system_list, f"{name}.{scalar}")):
                    _value(S(where, q("ssv", "Parameter"), name=qualified), name, scalar, v, x, ssv_units, S)
                n_params += 1
        if len(plist):
            unit_elements(S(pset, q("ssv", "Units")), ssv_units, unit_defs, S)
            ssvs[name] = pset
            system_units |= ssv_units
    if not len(system_list):
        return ssvs, None, n_params
    unit_elements(S(system_set, q("ssv", "Units")), system_units, unit_defs, S)
    return ssvs, system_set, n_params


def _value(p: Any, name: str, scalar: str, v: Any, x: Any, units: set[str], S: Callable) -> None:
    """The typed value element of parameter ``p`` (``scalar`` of component ``name``, FMU variable ``v``)."""
    if v.type == "Real":
        e = S(p, q("ssv", "Real"), value=format_double(x))
        if v.unit:
            e.set("unit", v.unit)
            units.add(v.unit)
    elif v.type in ("Integer", "Enumeration"):
        if not -2**31 <= int(x) < 2**31:
            raise SSPError(f"{name}: parameter {scalar} = {x!r} does not fit an SSP Integer (xs:int)")
        S(p, q("ssv", "Integer"), value=str(int(x)))
    elif v.type == "Boolean":
        S(p, q("ssv", "Boolean"), value="true" if x else "false")
    else:
        S(p, q("ssv", "String"), value=str(x))


def _system_file(system: Any, members: Any) -> str:
    """The archive name of the system's parameter set: ``resources/<system>.ssv``, unless a
    component's set has that name."""
    stem = system.name
    while stem in members:
        stem += "_system"
    return f"resources/{stem}.ssv"


def _components(top: Any, system: Any, ex: Any, sources: dict[str, str], ssvs: dict[str, Any],
                S: Callable) -> set[str]:
    """The ``ssd:Elements``: one component per member with its input/output connectors, its
    parameter binding and its step annotations; returns the units the connectors use."""
    elements = S(top, q("ssd", "Elements"))
    used_units: set[str] = set()
    for name, m in ex.members.items():
        s = m.slave
        spec = system.components[name]
        me = _interface(spec) == "model-exchange"
        c = S(elements, q("ssd", "Component"), name=name, type=FMU_MIME, source=sources[name],
              implementation="ModelExchange" if me else "CoSimulation")
        conns = [v for v in s.variables.values() if v.causality in ("input", "output")]
        if conns:
            cs = S(c, q("ssd", "Connectors"))
            for v in conns:
                cn = S(cs, q("ssd", "Connector"), name=v.name, kind=v.causality)
                if v.type in ("Real", "Integer", "Boolean", "String"):
                    te = S(cn, q("ssc", v.type))
                    if v.type == "Real" and v.unit:
                        te.set("unit", v.unit)
                        used_units.add(v.unit)
        if name in ssvs:
            S(S(c, q("ssd", "ParameterBindings")), q("ssd", "ParameterBinding"), source=f"resources/{name}.ssv")
        anns = S(c, q("ssd", "Annotations"))
        ann = S(anns, q("ssc", "Annotation"), type=ANNOTATION_TYPE)
        # libcosim's per-simulator step: a step size hint in seconds (m base steps)
        osp = S(anns, q("ssc", "Annotation"), type=OSP_TYPE)
        S(osp, f"{{{OSP_NS}}}StepSizeHint",
          value=format_double(m.step_multiple * system.macro_step))
        comp = S(ann, f"{{{COSIM_NS}}}Component")
        comp.set("stepMultiple", str(m.step_multiple))
        if spec.model is not None:
            comp.set("model", spec.model)
        if me and spec.solver:
            S(comp, f"{{{COSIM_NS}}}Solver", **{k: format_double(v) if isinstance(v, float) else str(v)
                                                for k, v in spec.solver.items()})
    return used_units


def _interface(spec: Any) -> str:
    """The interface a member runs: its ``interface``, else co-simulation when its FMU has it."""
    if spec.interface is not None:
        return str(spec.interface)
    if spec.fmu is None:
        return "co-simulation"
    from cosim.slaves.me import default_interface, interfaces

    return default_interface(interfaces(spec.fmu))


def _connections(top: Any, ex: Any, S: Callable) -> int:
    """The ``ssd:Connections``, scalar by scalar (SSP connectors are scalars); returns how many."""
    n_conn = 0
    if ex.links:
        cons = S(top, q("ssd", "Connections"))
        for link in ex.links:
            for a, b in zip(link.source_scalars, link.target_scalars):
                c = S(cons, q("ssd", "Connection"), startElement=link.source, startConnector=a,
                      endElement=link.target, endConnector=b)
                if link.convert is not None:
                    ann = S(S(c, q("ssd", "Annotations")), q("ssc", "Annotation"), type=ANNOTATION_TYPE)
                    S(ann, f"{{{COSIM_NS}}}Connection", convert=link.convert)
                n_conn += 1
    return n_conn


def _settings(top: Any, system: Any, S: Callable) -> None:
    """What SSP 1.0 cannot say, the master's settings, as our annotation on the top system."""
    ann = S(S(top, q("ssd", "Annotations")), q("ssc", "Annotation"), type=ANNOTATION_TYPE)
    st = S(ann, f"{{{COSIM_NS}}}System")
    st.set("macroStep", format_double(system.macro_step))
    st.set("algorithm", system.algorithm)
    st.set("recordEvery", str(system.record_every))
    if system.tolerance is not None:
        st.set("tolerance", format_double(system.tolerance))
    rec = system.record
    st.set("record", rec if isinstance(rec, str) else "list")
    for o in system.order or []:
        S(st, f"{{{COSIM_NS}}}Order", component=o)
    if not isinstance(rec, str):
        for r in rec:
            S(st, f"{{{COSIM_NS}}}Record", name=r)


def _default_experiment(root: Any, system: Any, S: Callable) -> None:
    """Start and stop time, and the base step where libcosim (and OSP tools) look for it."""
    de = S(root, q("ssd", "DefaultExperiment"), startTime=format_double(system.start_time),
           stopTime=format_double(system.stop_time))
    osp = S(S(de, q("ssd", "Annotations")), q("ssc", "Annotation"), type=OSP_TYPE)
    S(S(osp, f"{{{OSP_NS}}}Algorithm"), f"{{{OSP_NS}}}FixedStepAlgorithm",
      baseStepSize=format_double(system.macro_step))


def _write(system: Any, ex: Any, out: Path, etree: Any, version: str = "1.0") -> dict[str, int]:
    E = etree.Element
    S = etree.SubElement
    # every namespace declared on the root: libcosim's parser (Boost property tree) sees an
    # xmlns attribute on osp:Algorithm as one more child and stops there
    nsmap = {"ssd": NS["ssd"], "ssc": NS["ssc"], "ssv": NS["ssv"], "osp": OSP_NS, "cosim": COSIM_NS}
    root = E(q("ssd", "SystemStructureDescription"), nsmap=nsmap)
    root.set("version", version)
    root.set("name", system.name)
    root.set("generationTool", "hooptruss-cosim")
    top = S(root, q("ssd", "System"), name=system.name)

    sources, paths, unit_defs = _fmu_files(ex)
    ssvs, system_set, n_params = _parameter_sets(ex, unit_defs, E, S, system.name, version)
    files_out = {f"resources/{n}.ssv": t for n, t in ssvs.items()}
    if system_set is not None:  # bound on the system: before its Elements (SSD schema order)
        files_out[_system_file(system, ssvs)] = system_set
        S(S(top, q("ssd", "ParameterBindings")), q("ssd", "ParameterBinding"), source=_system_file(system, ssvs))
    used_units = _components(top, system, ex, sources, ssvs, S)
    n_conn = _connections(top, ex, S)
    _settings(top, system, S)
    unit_elements(S(root, q("ssd", "Units")), used_units, unit_defs, S)
    _default_experiment(root, system, S)

    for tree, what in [(root, SSD_NAME)] + [(t, a) for a, t in files_out.items()]:
        problems = check(tree, what)  # SSP 1.0: its schema; 2.0: ssp2's checks
        if problems:  # a bug of ours: never write an invalid archive
            raise SSPError(f"export of {system.name}: {problems[0]}")
    ssd = etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)
    _pack(out, ssd, {a: etree.tostring(t, xml_declaration=True, encoding="UTF-8", pretty_print=True)
                     for a, t in files_out.items()}, paths)
    return {"components": len(ex.members), "fmus": len(paths), "connections": n_conn, "parameters": n_params}


def _pack(out: Path, ssd: bytes, ssvs: dict[str, bytes], fmus: dict[str, Path]) -> None:
    """Write the archive: to a temporary name, then renamed (nothing is left behind on failure)."""
    if out.is_dir():
        raise SSPError(f"export-ssp: {out} is a directory; give the .ssp file to write")
    tmp = out.with_name(f".{out.name}.{os.getpid()}.part")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        with zipfile.ZipFile(tmp, "w") as z:
            def put(arc: str, data: bytes, compress: int) -> None:
                info = zipfile.ZipInfo(arc, date_time=_FIXED_DATE)
                info.compress_type = compress
                info.external_attr = 0o644 << 16
                z.writestr(info, data)
            put(SSD_NAME, ssd, zipfile.ZIP_DEFLATED)
            for arc, data in ssvs.items():
                put(arc, data, zipfile.ZIP_DEFLATED)
            for arc, p in fmus.items():
                put(arc, p.read_bytes(), zipfile.ZIP_STORED)  # an FMU is a zip already
        os.replace(tmp, out)
    except OSError as exc:
        raise SSPError(f"export-ssp: cannot write {out}: {exc.strerror or exc}") from None
    finally:
        if tmp.exists():
            tmp.unlink()
