"""Port tables generated from the components' declarations (README, docs)."""

from __future__ import annotations

from typing import Sequence

from components.catalog import CATALOG, load_class

__all__ = ["ports_markdown"]


def ports_markdown(models: Sequence[str] | None = None) -> str:
    """A markdown table per component: port, causality, type, size, unit, description."""
    out = []
    for model in models or list(CATALOG):
        try:
            c = load_class(model)()
        except ImportError:
            continue
        out.append(f"#### {model}\n")
        out.append(f"{c.model_description}\n")
        out.append("| port | causality | type | size | unit | description |")
        out.append("|---|---|---|---|---|---|")
        for p in c.ports.values():
            kind = "structural parameter" if p.structural else p.causality
            size = "1" if p.size is None else str(p.size)
            out.append(f"| `{p.name}` | {kind} | {p.type} | {size} | {p.unit or '-'} | {p.description} |")
        out.append("")
    return "\n".join(out)
