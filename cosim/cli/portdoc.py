"""Port tables generated from the registered components' declarations (docs/components.md) and of FMU files."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Sequence

from cosim.registry import registry

__all__ = ["ports_markdown", "fmu_markdown", "sync_port_tables", "PORTS_DOC"]


def ports_markdown(models: Sequence[str] | None = None) -> str:
    """A markdown table per registered model: port, causality, type, size, unit, description."""
    out = []
    for model in models or registry.model_names(fmu=True):
        entry = registry.model(model)
        c = entry.load()()
        out.append(f"#### {entry.name}\n")
        out.append(f"{c.model_description}\n")
        out.append("| port | causality | type | size | unit | description |")
        out.append("|---|---|---|---|---|---|")
        for p in c.ports.values():
            kind = "structural parameter" if p.structural else p.causality
            size = "1" if p.size is None else str(p.size)
            out.append(f"| `{p.name}` | {kind} | {p.type} | {size} | {p.unit or '-'} | {p.description} |")
        out.append("")
    return "\n".join(out)


def fmu_markdown(path: Path) -> str:
    """Model name, FMI version and the port table of an FMU file (from its model description)."""
    from cosim.slaves.fmi2 import FMUSlave

    s = FMUSlave(path.stem, path)
    md = s.md
    out = [f"#### {s.model_name} ({path.name}, FMI {md.fmiVersion} co-simulation)\n"]
    if md.description:
        out.append(f"{md.description}\n")
    out.append("| port | causality | type | size | unit | description |")
    out.append("|---|---|---|---|---|---|")
    undeclared = False
    for p in s.ports.values():
        first = s.variables[p.scalars[0]]
        size = "1" if p.size is None else str(p.size)
        unit = p.unit or "-"
        if not p.unit and p.type == "Real":
            unit, undeclared = "(none)", True
        out.append(f"| `{p.name}` | {p.causality} | {p.type} | {size} | {unit} | {first.description} |")
    if undeclared:
        out.append("\n(none): no unit declared, which FMI does not read as dimensionless; "
                   "such a variable connects to any unit.")
    return "\n".join(out)


_BLOCK = re.compile(r"(<!-- ports:begin[^\n]*-->\n).*?(<!-- ports:end -->)", re.S)


#: The page that holds the generated port tables (``cosim ports --update-docs`` keeps it current).
PORTS_DOC = Path(__file__).resolve().parents[2] / "docs" / "components.md"


def sync_port_tables(path: str | Path = PORTS_DOC, write: bool = True) -> bool:
    """Regenerate the port tables between the ``ports:begin/end`` markers of a markdown file.

    Parameters
    ----------
    path : str or Path
        The file (default :data:`PORTS_DOC`, docs/components.md).
    write : bool
        Rewrite the file when its tables are not current (``False``: only check).

    Returns
    -------
    bool
        True when the file already was current.

    Raises
    ------
    ValueError
        The file has no ``ports:begin`` / ``ports:end`` markers.
    """
    path = Path(path)
    text = path.read_text()
    if not _BLOCK.search(text):
        raise ValueError(f"{path} has no <!-- ports:begin --> ... <!-- ports:end --> block")
    new = _BLOCK.sub(lambda m: m.group(1) + ports_markdown() + "\n" + m.group(2), text)
    if write and new != text:
        path.write_text(new)
    return new == text
