"""Import: an SSP 1.0 archive read into a :class:`~cosim.system.system.System`.

:func:`read_ssp` opens the archive (:class:`~cosim.system.ssp.archive.SSPArchive`), parses and
validates the SSD, and builds the system step by step: the element tree
(:mod:`~cosim.system.ssp.elements`), each component's FMU (:mod:`~cosim.system.ssp.components`),
times and steps (:mod:`~cosim.system.ssp.experiment`), parameter values
(:mod:`~cosim.system.ssp.parameters`) and connections (:mod:`~cosim.system.ssp.connections`).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from cosim.system.ssp.archive import SSPArchive
from cosim.system.ssp.components import load_component
from cosim.system.ssp.connections import connections, merge_vectors
from cosim.system.ssp.elements import components, element_tree, flatten
from cosim.system.ssp.experiment import step_multiple, system_settings
from cosim.system.ssp.parameters import bound_value, bound_values
from cosim.system.ssp.schema import SSD_NAME, SSPError, parse_xml, q
from cosim.system.ssp.ssp2 import check, is_ssp2, problem_line
from cosim.system.ssp.units import base_unit

__all__ = ["read_ssp", "read_ssd", "build_system"]


def read_ssp(path: str | Path) -> Any:
    """Read an SSP 1.0 archive into a :class:`~cosim.system.system.System` (checked at ``build``).

    Parameters
    ----------
    path : path
        The ``.ssp`` file.

    Returns
    -------
    System
        Its members are the archive's FMUs (extracted into the content-addressed
        cache), with the parameter values of the bindings; connections between
        component connectors (through system connectors, flattened); times from the
        ``DefaultExperiment`` and our annotations.

    Raises
    ------
    SSPError
        One line naming the file and element.
    """
    with SSPArchive(Path(path)) as ssp:
        return build_system(ssp, read_ssd(ssp))


def read_ssd(ssp: SSPArchive) -> Any:
    """An archive's ``SystemStructure.ssd``, parsed and valid against the SSP 1.0 schema (an SSP 2.0
    file: checked as :mod:`~cosim.system.ssp.ssp2` says).

    Parameters
    ----------
    ssp : SSPArchive
        The open archive.

    Returns
    -------
    lxml element
        ``ssd:SystemStructureDescription``.

    Raises
    ------
    SSPError
        Not well-formed, a version other than 1.x or 2.0, an SSP 2.0 element this master refuses, or
        the first schema error.
    """
    root = parse_xml(ssp.read(SSD_NAME), f"{ssp.label}: {SSD_NAME}")
    version = root.get("version")
    if version is not None and not (re.fullmatch(r"1[.][0-9]+(-.*)?", version) or is_ssp2(root)):
        ssp.fail(f"{SSD_NAME}: version {version!r}; this master reads SSP 1.0 (version 1.x) and SSP 2.0 "
                 "(version 2.0)")
    problem = problem_line(check(root, f"{ssp.label}: {SSD_NAME}"))
    if problem:
        raise SSPError(problem)
    return root


def build_system(ssp: SSPArchive, root: Any) -> Any:
    """The :class:`~cosim.system.system.System` a valid SSD describes.

    Parameters
    ----------
    ssp : SSPArchive
        The open archive (its FMUs are extracted, its SSV files read).
    root : lxml element
        From :func:`read_ssd`.

    Returns
    -------
    System
        As :func:`read_ssp` says.
    """
    from cosim.system.system import System

    top_node = root.find(q("ssd", "System"))
    top = element_tree(ssp, top_node, (), True)
    comps = list(components(top))
    if not comps:
        ssp.fail(f"{SSD_NAME}: the system has no components")
    flat = flatten(ssp, comps)
    units = {u.get("name"): (u.sourceline, base_unit(u.find(q("ssc", "BaseUnit"))))
             for u in root.findall(f"{q('ssd', 'Units')}/{q('ssc', 'Unit')}")}
    for c in comps:
        load_component(ssp, c, units)

    name = re.sub(r"[^\w.-]", "_", root.get("name") or "system")
    system = System(name=name, **system_settings(ssp, root, top_node))
    system.base_dir = ssp.path.parent.resolve()

    values, sysvals = bound_values(ssp, top, {n: u for n, (_, u) in units.items()})
    multiples = {c.flat: step_multiple(ssp, c, system.macro_step) for c in comps}
    # connections (flattened through system connectors), then parameter propagation
    links, fed = connections(ssp, top, flat, sysvals)
    for (cflat, var), bound in fed.items():
        values[(cflat, var)] = bound_value(ssp, flat[cflat], var, *bound)
    for c in comps:
        params = {var: v for (cf, var), v in values.items() if cf == c.flat}
        system.add(c.flat, fmu=c.fmu, parameters=params, step_multiple=multiples[c.flat], interface=c.interface,
                   solver=c.solver)
    for src, dst, convert in merge_vectors(links, flat):
        system.connect(src, dst, convert)
    return system
