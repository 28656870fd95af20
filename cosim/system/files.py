"""System files: reading a TOML system file safely and turning it into a :class:`~cosim.system.System`."""

from __future__ import annotations

import stat
import tomllib
from pathlib import Path
from typing import Any

from cosim.errors import ConfigurationError, one_line


__all__ = ["read_system_file", "system_from_toml", "MAX_SYSTEM_FILE_BYTES"]

#: A system file larger than this is refused before it is read (a system file is a few kB).
MAX_SYSTEM_FILE_BYTES = 16 * 2**20


def system_from_toml(cls: Any, path: str | Path) -> Any:
    """A system of class ``cls`` from a TOML system file (every problem of the file in one error).

    Parameters
    ----------
    cls : type
        :class:`~cosim.system.System` or a subclass.
    path : str or Path
        The file; relative ``fmu`` paths are taken from its folder.

    Raises
    ------
    ConfigurationError
        The file cannot be read, is not TOML, or has unknown tables or keys,
        or malformed members or connections.
    """
    path = Path(path)
    text = read_system_file(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigurationError([f"{path}: not valid TOML: {exc}"]) from None
    except RecursionError:  # arrays or inline tables nested thousands deep: Python's parser recursion
        raise ConfigurationError([f"{path}: arrays or tables nested too deep to read (a system file "
                                  "needs a few levels)"]) from None
    except ValueError as exc:  # an integer of thousands of digits (int's string conversion limit)
        raise ConfigurationError([f"{path}: a value cannot be read: {one_line(exc)}"]) from None
    problems = []
    known_top = {"system", "components", "connections", "algorithm", "step_control", "initialization", "groups"}
    for k in data:
        if k not in known_top:
            problems.append(f"{path.name}: unknown table [{k}]; expected {sorted(known_top)}")
    s = data.get("system", {})
    if not isinstance(s, dict):
        problems.append(f"{path.name}: 'system' must be a table [system], got {type(s).__name__}")
        s = {}
    s = dict(s)
    known_sys = {"name", "start_time", "stop_time", "macro_step", "algorithm", "order", "record", "record_every",
                 "tolerance",
                 "max_steps", "allow_algebraic_loops", "isolate", "parallel"}
    for k in list(s):
        if k not in known_sys:
            problems.append(f"[system]: unknown key {k!r}; keys are {sorted(known_sys)}")
            s.pop(k)
    for table in ("algorithm", "step_control", "initialization"):
        t = data.get(table)
        if t is not None and not isinstance(t, dict):
            problems.append(f"{path.name}: '{table}' must be a table [{table}], got {type(t).__name__}")
            data.pop(table)
    options = dict(data.get("algorithm", {}))
    name = options.pop("name", None)
    if name is not None:
        if "algorithm" in s and s["algorithm"] != name:
            problems.append(f"[algorithm] name = {name!r} but [system] algorithm = {s['algorithm']!r}: give one")
        s["algorithm"] = name
    if "step_control" in data:
        s.setdefault("algorithm", "step-control")
        s["step_control"] = data["step_control"]
    s["algorithm_options"] = options
    if "initialization" in data:
        s["initialization"] = dict(data["initialization"])
    system = cls(**s)
    system.base_dir = path.parent.resolve()
    system.source_text, system.source_path = text, path
    comps = data.get("components", {})
    if not isinstance(comps, dict):
        problems.append(f"{path.name}: 'components' must be tables [components.NAME]")
        comps = {}
    if not comps:
        problems.append(f"{path.name}: no [components.NAME] tables")
    known_comp = {"model", "fmu", "parameters", "step_multiple", "isolate", "interface", "solver"}
    for name, spec in comps.items():
        if not isinstance(spec, dict):
            problems.append(f"components.{name}: must be a table [components.{name}], got {type(spec).__name__}")
            continue
        bad = set(spec) - known_comp
        if bad:
            problems.append(f"[components.{name}]: unknown key(s) {sorted(bad)}; keys are {sorted(known_comp)}")
        params = spec.get("parameters", {})
        if not isinstance(params, dict):
            problems.append(f"[components.{name}]: 'parameters' must be a table, got {type(params).__name__}")
            params = {}
        fmu = spec.get("fmu")
        if fmu is not None:
            if not isinstance(fmu, str):
                problems.append(f"[components.{name}]: 'fmu' must be a file path string")
                continue
            fmu = Path(fmu)
            if not fmu.is_absolute():
                fmu = system.base_dir / fmu
        solver = spec.get("solver")
        if solver is not None and not isinstance(solver, dict):
            problems.append(f"[components.{name}]: 'solver' must be a table (method, rtol, atol, max_step), "
                            f"got {type(solver).__name__}")
            solver = None
        system.add(name, spec.get("model"), fmu, params, spec.get("step_multiple", 1),
                   isolate=spec.get("isolate"), interface=spec.get("interface"), solver=solver)
    conns = data.get("connections", [])
    if not isinstance(conns, list):
        problems.append(f"{path.name}: 'connections' must be an array of tables [[connections]]")
        conns = []
    for i, c in enumerate(conns):
        if not isinstance(c, dict) or not {"from", "to"} <= set(c) or set(c) - {"from", "to", "convert"}:
            got = sorted(c) if isinstance(c, dict) else type(c).__name__
            problems.append(f"connections[{i}]: expected a table with keys 'from' and 'to' "
                            f"(and optionally 'convert'), got {got}")
            continue
        system.connect(c["from"], c["to"], c.get("convert"))
    problems += _read_groups(system, data.get("groups", {}), path.name)
    if problems:
        raise ConfigurationError(problems, what=str(path))
    return system


def _read_groups(system: Any, groups: Any, file: str) -> list[str]:
    """The ``[groups.NAME]`` tables (``members``, optional ``solver``) into ``system.group`` (cosim.system.groups)."""
    if not isinstance(groups, dict):
        return [f"{file}: 'groups' must be tables [groups.NAME], got {type(groups).__name__}"]
    problems = []
    for name, g in groups.items():
        if not isinstance(g, dict):
            problems.append(f"groups.{name}: must be a table [groups.{name}] with 'members', got {type(g).__name__}")
            continue
        bad = set(g) - {"members", "solver"}
        members, solver = g.get("members"), g.get("solver")
        if bad:
            problems.append(f"[groups.{name}]: unknown key(s) {sorted(bad)}; keys are ['members', 'solver']")
        elif not (isinstance(members, list) and all(isinstance(m, str) for m in members)):
            problems.append(f"[groups.{name}]: 'members' must be an array of member names, got {members!r}")
        elif solver is not None and not isinstance(solver, dict):
            problems.append(f"[groups.{name}]: 'solver' must be a table (method, rtol, atol, max_step), "
                            f"got {type(solver).__name__}")
        else:
            system.group(name, members, solver)
    return problems


def read_system_file(path: Path) -> str:
    """The text of a system file; a :class:`ConfigurationError` naming it when it is not a readable,
    regular, UTF-8 file of at most :data:`MAX_SYSTEM_FILE_BYTES` (a FIFO or device is never opened)."""
    try:
        st = path.stat()
    except FileNotFoundError:
        raise ConfigurationError([f"system file not found: {path}"]) from None
    except OSError as exc:
        raise ConfigurationError([f"system file {path}: {exc.strerror or exc}"]) from None
    if stat.S_ISDIR(st.st_mode):
        raise ConfigurationError([f"system file {path} is a directory; give a .toml file"])
    if not stat.S_ISREG(st.st_mode):
        raise ConfigurationError([f"system file {path} is not a regular file (a FIFO, device or socket); "
                                  "give a .toml file"])
    if st.st_size > MAX_SYSTEM_FILE_BYTES:
        raise ConfigurationError([f"system file {path} is {st.st_size} bytes; a system file may have at most "
                                  f"{MAX_SYSTEM_FILE_BYTES} bytes"])
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_SYSTEM_FILE_BYTES + 1)
    except OSError as exc:
        raise ConfigurationError([f"system file {path}: cannot read it: {exc.strerror or exc}"]) from None
    if len(data) > MAX_SYSTEM_FILE_BYTES:
        raise ConfigurationError([f"system file {path} has more than {MAX_SYSTEM_FILE_BYTES} bytes"])
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigurationError([f"system file {path} is not UTF-8 text (byte {exc.start}: "
                                  f"{data[exc.start:exc.start + 1]!r}); TOML files are UTF-8"]) from None
