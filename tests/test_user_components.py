"""A user's own component package plugs into the generic master exactly as the application does.

The package lives outside this project, imports the component protocol
absolutely (``from components.base import ...``) and its own modules
relatively. Registered at run time, it runs in process and as an FMU built by
the generic adapter; the FMU carries its code and the protocol modules it
needs, so it runs after the package is gone from the import path.
"""

from __future__ import annotations

import sys
import textwrap
import zipfile

import numpy as np
import pytest

from cosim.registry import Registry, registry
from cosim.system.resolve import ComponentResolver, FMUFileResolver, ModelResolver
from cosim.system.system import System

GAIN = '''
"""A first-order lag y' = (k u - y) / tau, exact for held u (a user's component)."""
import math

from components.base import Component, Range, input_port, output_port, parameter

from .constants import DEFAULT_TAU


class Lag(Component):
    """First-order lag."""

    model_name = "UserLag"
    model_description = "first-order lag (user package)"

    def declare_ports(self):
        return [parameter("k", 2.0, "1", "gain", check=Range()),
                parameter("tau", DEFAULT_TAU, "s", "time constant", check=Range(0.0, None, lo_open=True)),
                input_port("u", "m", "input"),
                output_port("y", "m", "output")]

    def on_initialize(self, t0):
        self.state = {"y": 0.0}
        self["y"] = 0.0

    def on_step(self, t, h):
        a = math.exp(-h / self["tau"])
        self.state["y"] = a * self.state["y"] + (1.0 - a) * self["k"] * self["u"]
        self["y"] = self.state["y"]
'''


@pytest.fixture()
def user_package(tmp_path, monkeypatch):
    pkg = tmp_path / "site" / "userpkg"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text('"""A user package."""\n')
    (pkg / "constants.py").write_text("DEFAULT_TAU = 0.5\n")
    (pkg / "lag.py").write_text(textwrap.dedent(GAIN))
    (pkg / "unused.py").write_text("raise RuntimeError('never imported')\n")
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    yield pkg
    for name in [m for m in sys.modules if m == "userpkg" or m.startswith("userpkg.")]:
        del sys.modules[name]


def _system(reg: Registry) -> tuple[System, list]:
    s = System(stop_time=2.0, macro_step=0.01)
    s.add("src", model="CoupledMass", parameters={"x0": 0.1})
    s.add("lag", model="UserLag")
    s.add("m2", model="CoupledMass")
    s.connect("src.x", "lag.u").connect("src.x", "m2.x_other").connect("m2.x", "src.x_other")
    return s, [ComponentResolver(), FMUFileResolver(), ModelResolver(reg)]


def test_user_component_runs_in_process_and_as_fmu(user_package, tmp_path, monkeypatch):
    from fmus.adapter import code_files

    reg = Registry()
    reg.add_model("CoupledMass", "components.oscillator:CoupledMass")
    reg.add_model("UserLag", "userpkg.lag:Lag")
    monkeypatch.setenv("COSIM_FMU_CACHE", str(tmp_path / "cache"))
    runs = {}
    for master in ("inprocess", "fmu"):
        s, resolvers = _system(reg)
        with s.build(master=master, resolvers=resolvers) as ex:
            runs[master] = ex.run()
    np.testing.assert_array_equal(runs["fmu"].values, runs["inprocess"].values)
    # the lag of the source's position, by hand from the recorded input (exact ZOH recursion)
    r = runs["inprocess"]
    u, y = r.column("src.x"), r.column("lag.y")
    a = np.exp(-0.01 / 0.5)
    want = np.zeros_like(y)
    for i in range(1, len(y)):
        want[i] = a * want[i - 1] + (1 - a) * 2.0 * u[i - 1]
    np.testing.assert_allclose(y, want, rtol=0, atol=1e-15)
    # what the FMU carries: the user's two modules and the protocol it imports, nothing else
    files = {top: sorted(str(p.relative_to(root)) for p in fs) for top, (root, fs) in code_files(
        reg.component_class("UserLag")).items()}
    assert files == {"userpkg": ["__init__.py", "constants.py", "lag.py"],
                     "components": ["__init__.py", "base.py", "errors.py"]}


def test_user_fmu_is_self_contained(user_package, tmp_path):
    from fmus.adapter import build_fmu

    fmu = build_fmu("userpkg.lag:Lag", tmp_path / "out")
    with zipfile.ZipFile(fmu) as z:
        names = z.namelist()
        lag_src = next(z.read(n).decode() for n in names if n.endswith("/lag.py"))
    assert not any("unused.py" in n for n in names)
    assert "from components." not in lag_src and "from fmu_components_" in lag_src
    # the package leaves the import path: the FMU still runs on its own copies
    sys.path[:] = [p for p in sys.path if not p.endswith("site")]
    for name in [m for m in sys.modules if m == "userpkg" or m.startswith("userpkg.")]:
        del sys.modules[name]
    s = System(stop_time=1.0, macro_step=0.1)
    s.add("lag", fmu=fmu, parameters={"k": 3.0, "tau": 0.2})
    with s.build(master="fmu") as ex:
        r = ex.run()
    np.testing.assert_array_equal(r.column("lag.y"), np.zeros(11))  # u = 0: stays at rest


def test_registering_a_model_on_the_process_registry():
    before = set(registry.model_names())
    registry.add_model("ScriptMass", "components.oscillator:CoupledMass")
    try:
        assert registry.component_class("ScriptMass").__name__ == "CoupledMass"
        s = System(stop_time=0.01, macro_step=1e-3)
        s.add("m", model="ScriptMass", parameters={"x0": 0.2})
        with s.build() as ex:
            assert ex.run().column("m.x")[0] == 0.2
    finally:
        registry.models.pop("ScriptMass")
    assert set(registry.model_names()) == before
