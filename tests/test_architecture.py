"""The layering, checked on the source: dependencies point one way and there are no import cycles.

The layout (README, "Layout"): app (hooptruss) -> cosim -> (fmus, the component protocol); app ->
components. The generic master may use only the component protocol (ports,
units, errors) of ``components``, never a physics model nor the application.
Every import counts, also one inside a function. The one-way rules leave out
``if TYPE_CHECKING:`` blocks (annotations); the cycle check counts them too: a
type-only cycle is still two modules that cannot be understood apart. Module
and class sizes are bounded (:data:`MAX_MODULE_LINES`, :data:`MAX_CLASS_LINES`).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("components", "cosim", "fmus", "hooptruss")
PROTOCOL = {"components", "components.base", "components.errors", "components.units"}


def _module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _is_type_checking(node: ast.If) -> bool:
    t = node.test
    return (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or \
        (isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING")


def _imports(path: Path, type_only: bool = False) -> set[str]:
    """Modules of our packages that ``path`` imports (resolved, relative ones too); ``type_only``:
    the imports inside ``if TYPE_CHECKING:`` blocks too."""
    name = _module_name(path)
    is_pkg = path.name == "__init__.py"
    here = name.split(".") if is_pkg else name.split(".")[:-1]
    tree = ast.parse(path.read_text(), filename=str(path))
    skip: set[int] = set()
    for node in ast.walk(tree):
        if not type_only and isinstance(node, ast.If) and _is_type_checking(node):
            for sub in ast.walk(node):
                skip.add(id(sub))
    out: set[str] = set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[: len(here) - node.level + 1] if node.level > 1 else list(here)
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            cands = [mod] + [f"{mod}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            cands = [a.name for a in node.names]
        else:
            continue
        for c in cands:
            if c.split(".")[0] in PACKAGES and _exists(c):
                out.add(c)
    return out


def _exists(mod: str) -> bool:
    p = ROOT.joinpath(*mod.split("."))
    return (p / "__init__.py").exists() or p.with_suffix(".py").exists()


def _graph(type_only: bool = False) -> dict[str, set[str]]:
    g = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            if "__pycache__" in path.parts:
                continue
            g[_module_name(path)] = _imports(path, type_only)
    return g


GRAPH = _graph()
#: every import, those for annotations only too
FULL_GRAPH = _graph(type_only=True)
MAX_MODULE_LINES = 700
MAX_CLASS_LINES = 400


def _top(m: str) -> str:
    return m.split(".")[0]


def test_the_graph_is_read():
    assert "cosim.system.system" in GRAPH and "hooptruss.paper" in GRAPH
    assert "cosim.system.system" in GRAPH["hooptruss.paper"]
    assert "components.base" in GRAPH["cosim.slaves.base"]


@pytest.mark.parametrize("layer", ["cosim", "fmus"])
def test_the_master_and_the_adapter_use_only_the_component_protocol(layer):
    bad = {m: sorted(d for d in deps if _top(d) == "components" and d not in PROTOCOL)
           for m, deps in GRAPH.items() if _top(m) == layer}
    assert {m: d for m, d in bad.items() if d} == {}


@pytest.mark.parametrize("layer,forbidden", [("cosim", {"hooptruss"}), ("fmus", {"cosim", "hooptruss"}),
                                             ("components", {"cosim", "fmus", "hooptruss"})])
def test_dependencies_point_one_way(layer, forbidden):
    bad = {m: sorted(d for d in deps if _top(d) in forbidden) for m, deps in GRAPH.items() if _top(m) == layer}
    assert {m: d for m, d in bad.items() if d} == {}


def test_no_import_cycles():
    """No cycle among our modules, counting the imports made for annotations only."""
    # package-level edges through __init__ count as the package itself
    state: dict[str, int] = {}
    cycles: list[list[str]] = []

    def visit(m: str, stack: list[str]) -> None:
        state[m] = 1
        stack.append(m)
        for d in sorted(FULL_GRAPH.get(m, ())):
            if d == m or m.startswith(d + "."):  # a module importing its own package's __init__
                continue
            if state.get(d) == 1:
                cycles.append(stack[stack.index(d):] + [d])
            elif d not in state:
                visit(d, stack)
        stack.pop()
        state[m] = 2

    for m in sorted(FULL_GRAPH):
        if m not in state:
            visit(m, [])
    assert cycles == []


def test_no_private_names_imported_across_modules():
    found = []
    for pkg in PACKAGES + ("tests", "benchmarks", "examples"):
        for path in sorted((ROOT / pkg).rglob("*.py")):
            tree = ast.parse(path.read_text())
            for node in ast.walk(tree):
                if isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] in PACKAGES:
                    found += [f"{path.relative_to(ROOT)}: {node.module}.{a.name}" for a in node.names
                              if a.name.startswith("_") and not a.name.startswith("__")]
    assert found == []


def test_fmus_carry_only_what_their_component_imports():
    from components.oscillator import CoupledMass
    from components.structure.component import StructureModal
    from fmus.adapter import code_files

    (root, files), = code_files(CoupledMass).values()
    assert sorted(str(p.relative_to(root)) for p in files) == ["__init__.py", "base.py", "errors.py",
                                                               "oscillator.py"]
    (root, files), = code_files(StructureModal).values()
    names = {str(p.relative_to(root)) for p in files}
    assert {"structure/component.py", "structure/coupling.py", "structure/__init__.py"} <= names
    assert not names & {"thermal.py", "attitude.py", "controller.py", "oscillator.py"}


def _sizes() -> tuple[dict[str, int], dict[str, int]]:
    modules, classes = {}, {}
    for path in sorted((ROOT / "cosim").rglob("*.py")):
        text = path.read_text()
        rel = str(path.relative_to(ROOT))
        modules[rel] = len(text.splitlines())
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.ClassDef):
                classes[f"{rel}:{node.name}"] = node.end_lineno - node.lineno + 1
    return modules, classes


def test_the_master_has_no_module_over_700_lines_and_no_class_over_400():
    modules, classes = _sizes()
    assert len(modules) > 20 and classes["cosim/core/execution.py:Execution"] > 100  # the files are read
    assert {m: n for m, n in modules.items() if n > MAX_MODULE_LINES} == {}
    assert {c: n for c, n in classes.items() if n > MAX_CLASS_LINES} == {}


def test_the_public_api_is_at_the_top():
    import cosim

    from cosim import GaussSeidel, Jacobi, RunResult, System  # noqa: F401

    assert {"System", "RunResult", "Jacobi", "GaussSeidel", "Observer", "CosimError",
            "ConfigurationError"} <= set(cosim.__all__)
    for name in cosim.__all__:
        assert getattr(cosim, name).__doc__, name
