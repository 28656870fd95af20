"""``cosim inspect FMU|SYSTEM``: what an FMU file (FMI 2.0 or 3.0) or a system file declares.

For an FMU (like ``fmpy info``): FMI version, model name, GUID / instantiation token,
generation tool and date, interfaces and co-simulation and model-exchange capabilities, the default
experiment, whether and how ``cosim run`` can run it, the port table the master sees,
and every variable with causality, variability, type (FMI 3: with its shape), unit
(``(none)``: no unit declared, which connects to any unit), start value, min/max and
description. For a system file: the times and steps, the members (model or FMU, step
multiple, steps taken, parameters) and every connection with the units at both ends.
Read from the model descriptions only: no FMU binary is loaded.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from components.base import split_element
from components.errors import CosimError

__all__ = ["describe_fmu", "describe_system"]

#: Co-simulation attributes shown, in this order (FMI 2.0 names first, FMI 3.0 ones after).
_CAPABILITIES = ("canHandleVariableCommunicationStepSize", "fixedInternalStepSize", "canInterpolateInputs",
                 "maxOutputDerivativeOrder", "canGetAndSetFMUstate", "canSerializeFMUstate",
                 "providesDirectionalDerivative", "providesAdjointDerivatives", "providesPerElementDependencies",
                 "canBeInstantiatedOnlyOncePerProcess", "needsExecutionTool", "canNotUseMemoryManagementFunctions",
                 "canRunAsynchronuously", "providesIntermediateUpdate", "mightReturnEarlyFromDoStep",
                 "canReturnEarlyAfterIntermediateUpdate", "hasEventMode", "providesEvaluateDiscreteStates")
_FMI2_ONLY = {"canNotUseMemoryManagementFunctions", "canRunAsynchronuously", "providesDirectionalDerivative"}
_FMI3_ONLY = {"fixedInternalStepSize", "providesAdjointDerivatives", "providesPerElementDependencies",
              "providesIntermediateUpdate", "mightReturnEarlyFromDoStep", "canReturnEarlyAfterIntermediateUpdate",
              "hasEventMode", "providesEvaluateDiscreteStates"}
_NUMERIC_UNIT_TYPES = {"Real", "Float32", "Float64"}


def _cell(x: Any, width: int = 60) -> str:
    text = "" if x is None else str(x)
    text = text.replace("|", "\\|").replace("\n", " ")
    return text if len(text) <= width else text[: width - 3] + "..."


def _capabilities(md: Any, iface: Any = None) -> tuple[list[str], list[str]]:
    cs = md.coSimulation if iface is None else iface
    fmi3 = str(md.fmiVersion).startswith("3.")
    yes, no = [], []
    for a in _CAPABILITIES:
        if (a in _FMI2_ONLY and fmi3) or (a in _FMI3_ONLY and not fmi3) or not hasattr(cs, a):
            continue
        v = getattr(cs, a)
        shown = a.replace("FMUstate", "FMUState") if fmi3 else a
        if isinstance(v, bool):
            (yes if v else no).append(shown)
        elif v not in (None, 0):
            yes.append(f"{shown}={v:g}" if isinstance(v, float) else f"{shown}={v}")
    return yes, no


def _runnable(path: Path) -> tuple[Any, str]:
    """The slave ``cosim run`` would make (ports only, no binary loaded), or the one-line reason it cannot."""
    from cosim.slaves.me import open_member

    try:
        return open_member(path.stem, path), ""
    except CosimError as exc:
        return None, str(exc)


def describe_fmu(path: str | Path) -> str:
    """A markdown description of an FMU file (see the module docstring).

    Raises
    ------
    CosimError
        If the file is missing or its model description cannot be read.
    """
    from fmpy import read_model_description

    path = Path(path)
    if not path.is_file():
        raise CosimError(f"inspect: no such FMU file: {path}")
    try:
        md = read_model_description(str(path), validate=False)
    except Exception as exc:
        raise CosimError(f"inspect: cannot read modelDescription.xml of {path}: {exc}") from None
    if md.fmiVersion == "1.0":
        from cosim.slaves.fmi1 import add_capabilities

        add_capabilities(md, path)
    fmi3 = str(md.fmiVersion).startswith("3.")
    kinds = [k for k, v in (("co-simulation", md.coSimulation), ("model exchange", md.modelExchange),
                            ("scheduled execution", getattr(md, "scheduledExecution", None))) if v is not None]
    out = [f"#### {md.modelName} ({path.name}, FMI {md.fmiVersion} {' + '.join(kinds) or 'no interface'})\n"]
    if md.description:
        out.append(f"{md.description}\n")
    de = md.defaultExperiment
    if de is not None:
        parts = [f"{k} {getattr(de, a)} s" if a != "tolerance" else f"{k} {getattr(de, a)}"
                 for k, a in (("start", "startTime"), ("stop", "stopTime"), ("step", "stepSize"),
                              ("tolerance", "tolerance")) if getattr(de, a) is not None]
        dexp = ", ".join(parts) or "(empty)"
    else:
        dexp = "(none)"
    rows = [("FMI version", md.fmiVersion), ("model name", md.modelName),
            ("instantiation token" if fmi3 else "GUID", md.guid),
            ("generation tool", md.generationTool or "-"), ("generated", md.generationDateAndTime or "-"),
            ("author / version / license", " / ".join(x or "-" for x in (md.author, md.version, md.license))),
            ("variable naming", md.variableNamingConvention or "flat"),
            ("interfaces", ", ".join(kinds) or "none"), ("default experiment", dexp)]
    if md.coSimulation is not None:
        yes, no = _capabilities(md)
        rows += [("model identifier (CS)", md.coSimulation.modelIdentifier),
                 ("capabilities", ", ".join(yes) or "(none)"), ("not declared / false", ", ".join(no) or "-")]
    if md.modelExchange is not None:
        yes, no = _capabilities(md, md.modelExchange)
        rows += [("model identifier (ME)", md.modelExchange.modelIdentifier),
                 ("model exchange", f"{md.numberOfContinuousStates} continuous states, "
                                    f"{md.numberOfEventIndicators} event indicators; integrated by the member "
                                    "(solver options: cosim.slaves.me_solver)"),
                 ("capabilities (ME)", ", ".join(yes) or "(none)"),
                 ("not declared / false (ME)", ", ".join(no) or "-")]
    slave, why = _runnable(path)
    rows.append(("cosim run", "supported" if slave is not None else f"not supported: {why}"))
    out.append("| | |\n|---|---|")
    out += [f"| {k} | {_cell(v, 600)} |" for k, v in rows]
    out.append("")
    undeclared = False
    if slave is not None:
        out.append("Ports (what systems connect, record and set; vector ports are FMI 2 `x[i]` scalars or "
                   "FMI 3 arrays):\n")
        out.append("| port | causality | type | size | unit | description |")
        out.append("|---|---|---|---|---|---|")
        for p in slave.ports.values():
            first = slave.variables[p.scalars[0]]
            size = "1" if p.size is None else str(p.size)
            unit = p.unit or "-"
            if not p.unit and p.type == "Real":
                unit, undeclared = "(none)", True
            out.append(f"| `{p.name}` | {p.causality} | {p.type} | {size} | {unit} | {_cell(first.description)} |")
        out.append("")
    out.append(f"Variables ({len(md.modelVariables)}):\n")
    out.append("| variable | causality | variability | type | unit | start | min | max | description |")
    out.append("|---|---|---|---|---|---|---|---|---|")
    for v in md.modelVariables:
        dt = v.declaredType
        typ = v.type
        if dt is not None and getattr(dt, "name", None):
            typ = f"{typ} ({dt.name})"
        shape = tuple(getattr(v, "shape", None) or ())
        if shape:
            typ += "[" + ",".join(str(s) for s in shape) + "]"
        unit = v.unit or (getattr(dt, "unit", None) if dt is not None else None)
        if not unit:
            if v.type in _NUMERIC_UNIT_TYPES:
                unit, undeclared = "(none)", True
            else:
                unit = "-"
        lo = v.min if v.min is not None else getattr(dt, "min", None)
        hi = v.max if v.max is not None else getattr(dt, "max", None)
        start = "-" if v.start is None else (repr(v.start) if v.type == "String" else v.start)
        out.append(f"| `{v.name}` | {v.causality} | {v.variability or '-'} | {typ} | {unit} | {_cell(start, 40)} | "
                   f"{'-' if lo is None else lo} | {'-' if hi is None else hi} | {_cell(v.description)} |")
    if undeclared:
        out.append("\n(none): no unit declared, which FMI does not read as dimensionless; "
                   "such a variable connects to any unit.")
    return "\n".join(out)


def describe_system(path: str | Path, fmu_dir: str | Path | None = None) -> str:
    """A markdown description of a system file: times and steps, members, connections with units.

    The members are resolved as ``cosim run --master inprocess`` would (registered models are
    not built as FMUs; FMU files are read, not loaded), so every check of the system applies.
    """
    from cosim.system.system import System

    system = System.from_toml(path)
    ex = system.build(master="inprocess", fmu_dir=fmu_dir)
    try:
        alg = system.algorithm if isinstance(system.algorithm, str) else type(system.algorithm).__name__
        out = [f"#### system {system.name} ({Path(path).name})\n",
               "| | |\n|---|---|",
               f"| algorithm | {alg} |",
               f"| start / stop time | {ex.grid.t0:g} s / {ex.grid.stop_time:g} s |",
               f"| base macro step | {ex.grid.h:g} s ({ex.grid.n_steps} base steps) |",
               f"| record | {system.record if isinstance(system.record, str) else ', '.join(system.record)} "
               f"(every {system.record_every} base step{'s' if system.record_every != 1 else ''}) |"]
        if system.times_note:
            out.append(f"| times | {_cell(system.times_note, 300)} |")
        out.append("\nMembers:\n")
        out.append("| member | kind | model / FMU | step multiple | steps | parameters |")
        out.append("|---|---|---|---|---|---|")
        group_of = {n: g.name for g in system.groups.values() for n in g.members}
        for name, spec in system.components.items():
            m = ex.members[group_of.get(name, name)]
            s = m.slave if name not in group_of else _unwrapped(m.slave).members[name]
            if spec.fmu is not None:
                from cosim.slaves.fmi3 import fmi_version

                kind, what = f"FMU (FMI {fmi_version(spec.fmu) or '?'})", str(spec.fmu)
                if name in group_of:
                    kind += f", model-exchange group {group_of[name]}"
            elif spec.model is not None:
                kind, what = "model", spec.model
            else:
                kind, what = "component", type(spec.instance).__name__
            mult = m.step_multiple
            n = -(-ex.grid.n_steps // mult)
            params = ", ".join(f"{k}={_cell(v, 30)}" for k, v in spec.parameters.items()) or "-"
            if s.model_name != what:  # an FMU file, or a model whose FMU is named otherwise: both
                what = f"{_cell(what, 80)} ({s.model_name})"
            out.append(f"| {name} | {kind} | {_cell(what, 120)} | {mult} | {n} of {mult * ex.grid.h:g} s | "
                       f"{_cell(params, 120)} |")
        out.append(f"\nConnections ({len(system.connections)}):\n")
        if system.connections:
            out.append("| source | unit | type | target | unit | type | size | conversion |")
            out.append("|---|---|---|---|---|---|---|---|")
            for c in system.connections:
                sp, tp = _port(ex, c.source), _port(ex, c.target)
                size = len(sp[2]) if sp else "?"
                out.append(f"| `{c.source}` | {sp[0] if sp else '?'} | {sp[1] if sp else '?'} | `{c.target}` | "
                           f"{tp[0] if tp else '?'} | {tp[1] if tp else '?'} | {size} | {c.convert or '-'} |")
            if any((_port(ex, c.source) or ("",))[0] == "(none)" or (_port(ex, c.target) or ("",))[0] == "(none)"
                   for c in system.connections):
                out.append("\n(none): no unit declared (FMI), compatible with any unit.")
        return "\n".join(out)
    finally:
        ex.terminate()


def _unwrapped(slave: Any) -> Any:
    """The slave an isolated slave runs in its worker (a group's members are known here), else ``slave``."""
    from cosim.slaves.isolation import IsolatedSlave

    return slave.inner if isinstance(slave, IsolatedSlave) else slave


def _port(ex: Any, ref: str) -> tuple[str, str, list[str]] | None:
    comp, _, rest = ref.partition(".")
    s = ex.slaves.get(comp)
    if s is None:  # a member of a model-exchange group
        s = next((g.members[comp] for g in map(_unwrapped, ex.slaves.values())
                  if getattr(g, "kind", "") == "model-exchange group" and comp in g.members), None)
    if s is None:
        return None
    port, idx = split_element(rest)
    pi = s.ports.get(port) or s.ports.get(rest)
    if pi is None:
        return None
    unit = pi.unit or ("(none)" if pi.type == "Real" else "-")
    scal = pi.scalars if idx is None or pi.name == rest else [pi.scalars[idx - 1]]
    return unit, pi.type, list(scal)
