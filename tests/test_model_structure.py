"""The FMUs' <ModelStructure>: outputs without direct feedthrough, InitialUnknowns with their knowns.

Two independent checks of the declarations (``Component.initial_dependencies``):

* the XML of every catalogued FMU, FMI 2.0 and 3.0, lists every output once with
  ``dependencies=""`` and every initial unknown with exactly the declared inputs and every
  parameter, by the right 1-based index (FMI 2.0) or value reference (FMI 3.0), read back by
  fmpy and resolved to the variables' names;
* black-box perturbation of each component: an input changed from several random points of
  its parameters and inputs changes only the initial outputs declared to depend on it
  (validation of the hand-written declarations against the component's behaviour).
"""

from __future__ import annotations

import sys
import textwrap
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from components.errors import ComponentError, CosimError
from cosim.registry import registry
from fmus.model_structure import input_dependencies

MODELS = ["CoupledMass", "Thermal", "Structure", "Attitude", "SlidingModeController", "PDController", "Orbit",
          "Wheels"]


def _base(name: str) -> str:
    return name.split("[")[0]


def _expected(comp) -> dict[str, set[str]]:
    """Output port -> the ports of its knowns in Initialization Mode (declared inputs and every parameter)."""
    params = {p.name for p in comp.ports_of("parameter")}
    return {o: set(ins) | params for o, ins in input_dependencies(comp).items()}


def _check(md, comp) -> None:
    variables = md.modelVariables
    outputs = [v for v in variables if v.causality == "output"]
    assert sorted(u.variable.name for u in md.outputs) == sorted(v.name for v in outputs)
    assert all(u.dependencies == [] for u in md.outputs)
    assert sorted(u.variable.name for u in md.initialUnknowns) == sorted(v.name for v in outputs)
    expected = _expected(comp)
    knowns_allowed = {v.name for v in variables if v.causality == "input" or v.initial == "exact"}
    for u in md.initialUnknowns:
        names = [v.name for v in u.dependencies]
        assert set(names) <= knowns_allowed, u.variable.name
        assert len(set(names)) == len(names)
        port = _base(u.variable.name)
        want = sorted(v.name for v in variables if _base(v.name) in expected[port])
        assert sorted(names) == want, u.variable.name


def _raw_keys(fmu, tag: str, attr: str) -> list[list[int]]:
    import xml.etree.ElementTree as ET

    root = ET.fromstring(zipfile.ZipFile(fmu).read("modelDescription.xml"))
    return [[int(k) for k in u.get("dependencies").split()] for u in root.iter(tag) if u.get(attr)]


@pytest.mark.parametrize("model", MODELS)
def test_fmi2_model_structure_lists_the_declared_knowns(model):
    from cosim.slaves.cache import fmu_for

    fmu = fmu_for(model)
    assert validate_fmu(str(fmu)) == []  # the FMI 2.0 schema and fmpy's rules
    comp = registry.component_class(model)()
    _check(read_model_description(str(fmu)), comp)
    for keys in _raw_keys(fmu, "Unknown", "index"):  # FMI 2.0: indices in ascending order
        assert keys == sorted(keys)


@pytest.mark.parametrize("model", ["CoupledMass", "Attitude", "Orbit"])
def test_fmi3_model_structure_lists_the_declared_knowns(model):
    from cosim.slaves.cache import fmu_for

    fmu = fmu_for(model, fmi=3)
    assert validate_fmu(str(fmu)) == []
    md = read_model_description(str(fmu))
    _check(md, registry.component_class(model)())
    assert not any(v.name == "time" for u in md.initialUnknowns for v in u.dependencies)


def test_the_oscillator_structure_by_hand(tmp_path):
    """CoupledMass: x on x0, v on v0... by index; only F_coupling lists the input x_other (index 7)."""
    from components.oscillator import CoupledMass
    from fmus.adapter import build_fmu

    fmu = build_fmu(CoupledMass, tmp_path)
    import xml.etree.ElementTree as ET

    root = ET.fromstring(zipfile.ZipFile(fmu).read("modelDescription.xml"))
    names = [sv.get("name") for sv in root.iter("ScalarVariable")]
    assert names[6] == "x_other"
    iu = {names[int(u.get("index")) - 1]: u.get("dependencies") for u in root.find("ModelStructure/InitialUnknowns")}
    assert iu == {"x": "1 2 3 4 5 6", "v": "1 2 3 4 5 6", "F_coupling": "1 2 3 4 5 6 7"}
    assert [u.get("dependencies") for u in root.find("ModelStructure/Outputs")] == ["", "", ""]


def test_fmi3_arrays_name_the_array_variables(tmp_path):
    """With FMI 3 arrays, an output array depends on the input array's one value reference."""
    from components.orbit import Orbit
    from fmus.adapter import build_fmu

    fmu = build_fmu(Orbit, tmp_path, fmi=3, arrays=True)
    assert validate_fmu(str(fmu)) == []
    md = read_model_description(str(fmu))
    deps = {u.variable.name: {v.name for v in u.dependencies} for u in md.initialUnknowns}
    params = {p.name for p in Orbit().ports_of("parameter")}
    assert deps["r_body"] == params | {"q"} and deps["u"] == params


USER = '''
"""A user's component with an algebraic initial output (tests only)."""
from components.base import Component, input_port, output_port, parameter


class Gain(Component):
    """y = a u, z = b; undeclared: every output on every input."""

    model_name = "Gain"

    def declare_ports(self):
        return [parameter("a", 2.0, "1", "gain"), parameter("b", 1.0, "1", "offset"),
                input_port("u", "1", "input"), input_port("w", "1", "unused input"),
                output_port("y", "1", "a u"), output_port("z", "1", "b")]

    def on_initialize(self, t0):
        self["y"] = self["a"] * self["u"]
        self["z"] = self["b"]

    def on_step(self, t, h):
        self.on_initialize(t)


class DeclaredGain(Gain):
    """The same, declared: y on u only, z on no input."""

    model_name = "DeclaredGain"
    initial_dependencies = {"y": ("u",)}
'''


@pytest.fixture
def gain(tmp_path, monkeypatch):
    (tmp_path / "gainpkg").mkdir()
    (tmp_path / "gainpkg" / "__init__.py").write_text('"""Test package."""\n')
    (tmp_path / "gainpkg" / "gain.py").write_text(textwrap.dedent(USER))
    monkeypatch.syspath_prepend(str(tmp_path))
    import gainpkg.gain

    yield gainpkg.gain.Gain
    for name in [m for m in sys.modules if m.split(".")[0] == "gainpkg"]:
        del sys.modules[name]


def test_an_undeclared_component_depends_on_every_input_and_a_declared_one_on_its_own(gain, tmp_path):
    from fmus.adapter import build_fmu

    md = read_model_description(str(build_fmu(gain, tmp_path / "all")))
    assert {u.variable.name: [v.name for v in u.dependencies] for u in md.initialUnknowns} == \
        {"y": ["a", "b", "u", "w"], "z": ["a", "b", "u", "w"]}
    declared = sys.modules[gain.__module__].DeclaredGain
    md = read_model_description(str(build_fmu(declared, tmp_path / "declared", fmi=3)))
    assert {u.variable.name: [v.name for v in u.dependencies] for u in md.initialUnknowns} == \
        {"y": ["a", "b", "u"], "z": ["a", "b"]}


@pytest.mark.parametrize("bad,match", [
    ({"nope": ()}, r"Gain: Gain.initial_dependencies: 'nope' is not an output port; outputs are: y, z"),
    ({"y": ("a",)}, r"Gain.initial_dependencies\['y'\]: 'a' is not an input port; inputs are: u, w"),
    ({"y": "u"}, r"Gain.initial_dependencies\['y'\]: expected a sequence of input names, got the text 'u'"),
    ({"y": 5}, r"Gain.initial_dependencies\['y'\]: expected a sequence of input names, got int"),
    ({"y": (float("nan"),)}, r"Gain.initial_dependencies\['y'\]: nan is not an input port"),
    (["y"], r"Gain.initial_dependencies: expected a mapping of output names to input names \(or None\), got list"),
])
def test_a_wrong_declaration_is_one_line_at_build(gain, tmp_path, bad, match):
    from fmus.adapter import build_fmu

    gain.initial_dependencies = bad
    try:
        with pytest.raises(ComponentError, match=match):
            build_fmu(gain, tmp_path)
    finally:
        del gain.initial_dependencies
    assert not list(tmp_path.glob("*.fmu"))


# -- validation of the declarations by perturbation -------------------------------------------

def _outputs(c) -> dict[str, np.ndarray]:
    return {p.name: np.array(c.get(p.name), dtype=object if p.type == "String" else float)
            for p in c.ports_of("output")}


def _jitter(c, p, rng, scale: float) -> None:
    v = c.get(p.name)
    if p.type == "Real":
        a = np.asarray(v, dtype=float)
        new = a * (1.0 + scale * rng.uniform(-1, 1, a.shape)) + 0.3 * scale * rng.uniform(-1, 1, a.shape)
        c.set(p.name, new if p.size else float(new))
    elif p.type == "Boolean":
        c.set(p.name, ~np.asarray(v) if p.size else (not v))


def _options(cls) -> list[dict]:
    """Parameter sets covering each option of a Choice parameter once (the rest at their start)."""
    from components.base import Choice

    out: list[dict] = [{}]
    for p in cls().ports_of("parameter"):
        if isinstance(p.check, Choice) and not p.structural:
            out += [{p.name: o} for o in p.check.options if o != p.start]
    return out


def _observed(cls, n_points: int = 3, seed: int = 0) -> dict[str, set[str]]:
    """Output -> the inputs whose change (from random points) changed its initial value."""
    rng = np.random.default_rng(seed)
    seen: dict[str, set[str]] = {p.name: set() for p in cls().ports_of("output")}
    inputs = cls().ports_of("input")
    for option in _options(cls):
        for k in range(n_points):
            try:
                c0 = cls(**option)
                if k:
                    for p in c0.ports.values():
                        if p.causality != "output" and not p.structural and p.type == "Real":
                            try:
                                _jitter(c0, p, rng, 0.2)
                            except CosimError:
                                pass  # out of its range: keep the value
                point = {p.name: c0.get(p.name) for p in c0.ports.values() if p.causality != "output"}
                c0.initialize(0.0)
            except CosimError:
                continue  # an option that needs other data, or a point out of range
            ref = _outputs(c0)
            for p in inputs:
                c = cls(**{k_: v for k_, v in point.items() if k_ not in cls.structural_defaults})
                _jitter(c, p, rng, 0.1)
                try:
                    c.initialize(0.0)
                except CosimError:
                    continue
                for o, v in _outputs(c).items():
                    if not np.array_equal(v, ref[o], equal_nan=v.dtype != object):
                        seen[o].add(p.name)
    return seen


@pytest.mark.parametrize("model", MODELS + ["SlewCommand"])
def test_no_initial_output_changes_with_an_input_it_is_not_declared_to_depend_on(model):
    from components.guidance import SlewCommand

    cls = SlewCommand if model == "SlewCommand" else registry.component_class(model)
    declared = {o: set(ins) for o, ins in input_dependencies(cls()).items()}
    observed = _observed(cls)
    assert {o: sorted(v - declared[o]) for o, v in observed.items() if v - declared[o]} == {}


def test_the_oscillator_declaration_is_exact():
    from components.oscillator import CoupledMass

    assert _observed(CoupledMass) == {"x": set(), "v": set(), "F_coupling": {"x_other"}}
