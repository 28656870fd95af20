"""Every public module, class, function and method of components, cosim and fmus has a docstring.

The rule: the public API is documented by numpydoc-style docstrings. This test enforces only that
every public object has a non-empty docstring, not its sections.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil


SKIP = ("fmus.slave_template", "fmus.slave_template3", "cosim.__main__")


def _public_objects():
    for pkg in ("components", "cosim", "fmus"):
        root = importlib.import_module(pkg)
        yield pkg, root
        for info in pkgutil.walk_packages(root.__path__, pkg + "."):
            if info.name.endswith(SKIP):
                continue
            mod = importlib.import_module(info.name)
            yield info.name, mod
            names = getattr(mod, "__all__", None) or [
                n for n, o in vars(mod).items()
                if not n.startswith("_") and (inspect.isfunction(o) or inspect.isclass(o))
                and getattr(o, "__module__", "") == mod.__name__]
            for n in names:
                obj = getattr(mod, n)
                if inspect.isfunction(obj) or inspect.isclass(obj):
                    yield f"{info.name}.{n}", obj
                if inspect.isclass(obj) and obj.__module__ == mod.__name__:
                    for an, a in vars(obj).items():
                        if not an.startswith("_") and inspect.isfunction(a):
                            # inspect.getdoc follows the MRO: an override of a documented method is documented
                            yield f"{info.name}.{n}.{an}", getattr(obj, an)


def test_public_api_has_docstrings():
    missing = [name for name, obj in _public_objects() if not (inspect.getdoc(obj) or "").strip()]
    assert not missing, "missing docstrings: " + ", ".join(missing)


def test_all_lists_only_existing_names():
    bad = []
    for name, obj in _public_objects():
        if inspect.ismodule(obj):
            bad += [f"{name}.{n}" for n in getattr(obj, "__all__", []) if not hasattr(obj, n)]
    assert not bad, bad
