"""A system written as a system file: :func:`system_toml` (``System.to_toml``).

The inverse of :mod:`cosim.system.files`: reading the text back gives the same system
(settings, members, groups, connections). Only the values given are written: the times a
system leaves to a single FMU's DefaultExperiment stay unset, a key at its default is left
out. A member's ``fmu`` path is written relative to the file's folder (absolute without
one); other parameter values are written as they are. A system holding what a file cannot
say (a component object, an algorithm object) is refused in one line.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import os
import re
from pathlib import Path
from typing import Any

import numpy as np

from cosim.errors import ConfigurationError

__all__ = ["system_toml", "toml_value", "toml_key"]

_BARE = re.compile(r"^[A-Za-z0-9_-]+$")
_ESCAPES = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f", "\r": "\\r"}


def toml_key(key: str) -> str:
    """A key as TOML writes it: bare when it can be, else a quoted string (``"x[1]"``, ``"body.m"``)."""
    return key if _BARE.match(key) else _string(key)


def _string(s: str) -> str:
    return '"' + "".join(_ESCAPES.get(c, f"\\u{ord(c):04X}" if ord(c) < 0x20 or ord(c) == 0x7F else c)
                         for c in s) + '"'


def toml_value(v: Any, where: str = "value") -> str:
    """A value as TOML text: a string, boolean, integer, float (``inf``, ``nan``), array or inline table.

    Raises
    ------
    ConfigurationError
        A value TOML has no form for (``where`` names it).
    """
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, (str, Path)):
        return _string(str(v))
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, numbers.Integral):
        return str(int(v))
    if isinstance(v, numbers.Real):
        x = float(v)
        return ("nan" if math.isnan(x) else "inf" if x > 0 else "-inf") if not math.isfinite(x) else repr(x)
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(toml_value(x, where) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{toml_key(str(k))} = {toml_value(x, where)}" for k, x in v.items()) + "}"
    raise ConfigurationError([f"{where}: a {type(v).__name__} ({v!r}) cannot be written to a system file"])


def _settings(system: Any) -> list[str]:
    from cosim.core.timegrid import DEFAULT_MAX_STEPS

    if not isinstance(system.algorithm, str):
        raise ConfigurationError([f"{system.name}: the algorithm is a {type(system.algorithm).__name__} object; "
                                  "a system file names a registered algorithm"])
    given = {k: v for k, v in system._times.items() if v is not None}
    defaults = {"record": "outputs", "record_every": 1, "max_steps": DEFAULT_MAX_STEPS,
                "allow_algebraic_loops": False, "isolate": None, "parallel": False, "order": None, "tolerance": None}
    lines = ["[system]", f"name = {toml_value(system.name)}", *(f"{k} = {toml_value(v)}" for k, v in given.items()),
             f"algorithm = {toml_value(system.algorithm)}"]
    lines += [f"{k} = {toml_value(getattr(system, k), k)}" for k, d in defaults.items() if getattr(system, k) != d]
    init = system.initialization
    if init is not None and dataclasses.is_dataclass(init):
        init = dataclasses.asdict(init)  # type: ignore[arg-type]
    for table, values in (("algorithm", system.algorithm_options), ("step_control", system.step_control),
                          ("initialization", init)):
        if values is not None and (values or table != "algorithm"):
            lines += ["", f"[{table}]", *(f"{toml_key(k)} = {toml_value(v, f'[{table}] {k}')}"
                                          for k, v in dict(values).items())]
    return lines


def _member(spec: Any, base: Path | None) -> list[str]:
    where = f"[components.{spec.name}]"
    if spec.instance is not None:
        raise ConfigurationError([f"{spec.name}: a component object cannot be written to a system file; "
                                  "give it as a registered model or an FMU file"])
    lines = ["", f"[components.{toml_key(spec.name)}]"]
    if spec.model is not None:
        lines.append(f"model = {toml_value(spec.model)}")
    if spec.fmu is not None:
        fmu = Path(spec.fmu).absolute()
        lines.append(f"fmu = {toml_value(os.path.relpath(fmu, base) if base is not None else str(fmu))}")
    for key in ("step_multiple", "isolate", "interface", "solver"):
        v = getattr(spec, key)
        if v is not None and not (key == "step_multiple" and v == 1):
            lines.append(f"{key} = {toml_value(v, f'{where} {key}')}")
    if spec.parameters:
        lines += [f"[components.{toml_key(spec.name)}.parameters]",
                  *(f"{toml_key(k)} = {toml_value(v, f'{where} parameter {k}')}" for k, v in spec.parameters.items())]
    return lines


def system_toml(system: Any, base: Path | None = None) -> str:
    """The text of a system file for ``system`` (module docstring).

    Parameters
    ----------
    system : System
        The system.
    base : Path, optional
        The folder the file goes into: ``fmu`` paths are written relative to it.

    Returns
    -------
    str
        TOML that :meth:`~cosim.system.System.from_toml` reads back into the same system.

    Raises
    ------
    ConfigurationError
        A component or algorithm object, or a value TOML has no form for (one line naming it).
    """
    lines = _settings(system)
    for spec in system.components.values():
        lines += _member(spec, base)
    for g in system.groups.values():
        lines += ["", f"[groups.{toml_key(g.name)}]", f"members = {toml_value(g.members)}"]
        if g.solver is not None:
            lines.append(f"solver = {toml_value(g.solver, f'[groups.{g.name}] solver')}")
    for c in system.connections:
        lines += ["", "[[connections]]", f"from = {toml_value(c.source)}", f"to = {toml_value(c.target)}"]
        if c.convert is not None:
            lines.append(f"convert = {toml_value(c.convert)}")
    return "\n".join(lines) + "\n"
