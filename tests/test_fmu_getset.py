"""The vectorised get/set of our FMUs (fmus/slave_template.py), driven through fmpy directly.

The template answers fmi2Get*/fmi2Set* for many value references with numpy
take/put over whole ports instead of pythonfmu's per-variable loop. Another
host may call them with any VR order, subsets and repeats, wrong types and
unknown VRs; here fmpy's own API does that on an FMU of a component with
every port kind (Real/Integer/Boolean/String, scalar and vector, parameter,
input, output), and the answers are compared with one-VR-at-a-time calls and
with the same component stepped in process (an independent path).
"""

from __future__ import annotations

import os
import sys
import textwrap
import zipfile
from ctypes import byref

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

MIXED = '''
"""A component with every port kind; outputs are simple functions of parameters and inputs."""
import numpy as np

from components.base import Component, input_port, output_port, parameter


class Mixed(Component):
    """Every port kind, for the get/set tests."""

    model_name = "GetSetMixed"

    def declare_ports(self):
        return [parameter("gain", [1.0, 2.0, 3.0], "1", "gains", size=3),
                parameter("offset", 0.5, "m", "offset"),
                parameter("count", 2, "", "an Integer parameter", type="Integer"),
                input_port("u", "m", "vector input", start=0.0, size=4),
                input_port("s", "m", "scalar input", start=0.25),
                input_port("k", "", "Integer inputs", start=0, type="Integer", size=3),
                input_port("flag", "", "Boolean inputs", start=False, type="Boolean", size=2),
                input_port("label", "", "a String input", start="a", type="String"),
                output_port("y", "m", "vector output", size=5),
                output_port("z", "m", "scalar output"),
                output_port("n", "", "Integer outputs", start=0, type="Integer", size=3),
                output_port("on", "", "a Boolean output", start=False, type="Boolean"),
                output_port("text", "", "a String output", start="", type="String")]

    def on_initialize(self, t0):
        self.state = {"t": t0}
        self._outputs()

    def on_step(self, t, h):
        self.state["t"] = t + h
        self._outputs()

    def _outputs(self):
        g, u = self["gain"], self["u"]
        self["y"] = np.array([g[0] * u[0], g[1] * u[1], g[2] * u[2], u[3] + self["offset"],
                              self.state["t"] + self["s"]])
        self["z"] = float(np.sum(u)) * self["count"]
        self["n"] = self["k"] * 2 + self["count"]
        self["on"] = bool(self["flag"][0] and not self["flag"][1])
        self["text"] = self["label"] + "!"
'''

_KEEP: list = []  # fmpy FMU objects of Python FMUs stay loaded until the interpreter exits


@pytest.fixture(scope="module")
def mixed_fmu(tmp_path_factory):
    site = tmp_path_factory.mktemp("site")
    pkg = site / "getsetpkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text('"""Test package."""\n')
    (pkg / "mixed.py").write_text(textwrap.dedent(MIXED))
    sys.path.insert(0, str(site))
    try:
        from fmus.adapter import build_fmu

        fmu = build_fmu("getsetpkg.mixed:Mixed", tmp_path_factory.mktemp("getset_fmu"))
        from getsetpkg.mixed import Mixed
    finally:
        sys.path.remove(str(site))
    return fmu, Mixed


class Instance:
    """An fmpy FMU2Slave of the FMU with a logger that keeps the messages."""

    def __init__(self, fmu_path, name="m"):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import (FMU2Slave, calloc, fmi2CallbackAllocateMemoryTYPE,
                               fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                               fmi2CallbackLoggerTYPE, free)
        from fmpy.logging import addLoggerProxy

        self.md = read_model_description(str(fmu_path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.var = {v.name: v for v in self.md.modelVariables}
        self.messages: list[tuple[int, str]] = []
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(self._log)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(cb))
        self.cb = cb
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=extract(str(fmu_path)),
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=cb, loggingOn=True)
        _KEEP.append(self)

    def _log(self, component, instance, status, category, message):
        self.messages.append((status, message.decode() if isinstance(message, bytes) else str(message)))

    def errors(self):
        return [m for s, m in self.messages if s >= 3]

    def names(self, causality=None, typ=None):
        return [v.name for v in self.md.modelVariables
                if (causality is None or v.causality in causality) and (typ is None or v.type == typ)]


def _drive(inst, component, steps=3):
    """The same parameters, inputs and steps on the FMU (through fmpy) and on the component."""
    f, vr = inst.fmu, inst.vr
    f.setupExperiment(startTime=0.0)
    params = {"gain[1]": 0.5, "gain[3]": -2.0, "offset": 1.25}
    f.setReal([vr[n] for n in params], list(params.values()))
    f.setInteger([vr["count"]], [3])
    f.enterInitializationMode()
    u = [0.1, -0.2, 0.3, 0.4]
    f.setReal([vr[f"u[{i}]"] for i in (4, 2, 1, 3)], [u[3], u[1], u[0], u[2]])  # any order
    f.setInteger([vr["k[3]"], vr["k[1]"]], [7, -4])
    f.setBoolean([vr["flag[1]"]], [True])
    f.exitInitializationMode()
    component.set("gain", [0.5, 2.0, -2.0])
    component.set("offset", 1.25)
    component.set("count", 3)
    component.initialize(0.0)
    component.set("u", u)
    component.set("k", [-4, 0, 7])
    component.set("flag", [True, False])
    for j in range(steps):
        f.doStep(currentCommunicationPoint=0.1 * j, communicationStepSize=0.1)
        component.step(0.1 * j, 0.1)


def _component_value(component, name):
    base, _, rest = name.partition("[")
    v = component.get(base)
    return v[int(rest[:-1]) - 1] if rest else v


@pytest.fixture(scope="module")
def driven(mixed_fmu):
    fmu, cls = mixed_fmu
    inst = Instance(fmu)
    comp = cls()
    _drive(inst, comp)
    # the component's own values are the reference: the FMU's, one VR per call, equal them
    single = {}
    for name in inst.names():
        v = inst.var[name]
        get = {"Real": inst.fmu.getReal, "Integer": inst.fmu.getInteger,
               "Boolean": inst.fmu.getBoolean, "String": inst.fmu.getString}[v.type]
        single[name] = get([v.valueReference])[0]
    assert inst.errors() == []
    return inst, comp, single


def test_one_vr_at_a_time_equals_the_component_in_process(driven):
    inst, comp, single = driven
    for name, x in single.items():
        want = _component_value(comp, name)
        if inst.var[name].type == "String":
            assert x.decode() == want, name
        else:
            assert x == want, name  # bit for bit


_CI = os.environ.get("CI") == "true" and not os.environ.get("HYPOTHESIS_RANDOM")
FAST = settings(max_examples=80, deadline=None, database=None, derandomize=_CI)


@FAST
@given(data=st.data())
def test_any_subset_order_and_repeats_equal_one_by_one(driven, data):
    inst, _, single = driven
    for typ, get in (("Real", inst.fmu.getReal), ("Integer", inst.fmu.getInteger),
                     ("Boolean", inst.fmu.getBoolean)):
        names = data.draw(st.lists(st.sampled_from(inst.names(typ=typ)), max_size=30), label=typ)
        got = get([inst.vr[n] for n in names])
        assert got == [single[n] for n in names]
    assert inst.errors() == []


@FAST
@given(data=st.data())
def test_set_any_subset_then_read_back(mixed_fmu, data):
    """Inputs set in any order with repeats (the last value wins) read back as set; the others keep theirs."""
    fmu, _ = mixed_fmu
    inst = _instances(fmu)
    names = inst.names(causality=("input",), typ="Real")
    before = dict(zip(names, inst.fmu.getReal([inst.vr[n] for n in names])))
    chosen = data.draw(st.lists(st.sampled_from(names), min_size=1, max_size=12))
    values = data.draw(st.lists(st.floats(allow_nan=False, width=64), min_size=len(chosen), max_size=len(chosen)))
    inst.fmu.setReal([inst.vr[n] for n in chosen], values)
    want = dict(before)
    want.update(zip(chosen, values))  # later pairs overwrite earlier ones
    assert inst.fmu.getReal([inst.vr[n] for n in names]) == [want[n] for n in names]
    assert inst.errors() == []


_POOL: dict = {}


def _instances(fmu):
    """One initialised instance reused by the hypothesis examples (instances are not freed)."""
    if fmu not in _POOL:
        inst = Instance(fmu, "pool")
        inst.fmu.setupExperiment(startTime=0.0)
        inst.fmu.enterInitializationMode()
        inst.fmu.exitInitializationMode()
        _POOL[fmu] = inst
    return _POOL[fmu]


def test_a_parameter_vector_set_element_wise_keeps_the_others(mixed_fmu):
    fmu, _ = mixed_fmu
    inst = Instance(fmu, "params")
    f, vr = inst.fmu, inst.vr
    f.setupExperiment(startTime=0.0)
    f.setReal([vr["gain[2]"], vr["gain[2]"]], [9.0, 4.0])
    assert f.getReal([vr["gain[3]"], vr["gain[1]"], vr["gain[2]"]]) == [3.0, 1.0, 4.0]
    assert inst.errors() == []


def test_bad_value_references_are_errors_naming_them(mixed_fmu):
    from fmpy.fmi1 import FMICallException

    fmu, _ = mixed_fmu
    inst = Instance(fmu, "bad")
    f, vr = inst.fmu, inst.vr
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.exitInitializationMode()
    n = len(inst.md.modelVariables)
    # our own binary returns the error status of the call (pythonfmu's returned OK, NaN values)
    native = zipfile.ZipFile(fmu).namelist().count("resources/cosim_native.txt") == 1

    def call(fn, *args):
        if not native:
            return fn(*args)
        with pytest.raises(FMICallException, match="status 3"):
            fn(*args)

    got = call(f.getReal, [vr["u[1]"], n + 5])
    assert native or np.isnan(got[1])
    assert any(f"unknown value reference {n + 5}" in m for m in inst.errors())
    inst.messages.clear()
    call(f.getInteger, [vr["u[2]"]])
    assert any("u[2]" in m and "is Real, not Integer" in m for m in inst.errors())
    inst.messages.clear()
    call(f.setReal, [vr["y[2]"]], [1.0])  # an output
    assert any("y[2]" in m and "is an output and cannot be set" in m for m in inst.errors())
    with pytest.raises(FMICallException):  # and the FMU fails from then on
        f.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.1)


def test_outputs_read_in_initialization_mode_follow_the_inputs_set(mixed_fmu):
    fmu, cls = mixed_fmu
    inst = Instance(fmu, "init")
    f, vr = inst.fmu, inst.vr
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.setReal([vr["u[1]"], vr["s"]], [2.0, 0.75])
    y = f.getReal([vr[f"y[{i}]"] for i in range(1, 6)])
    comp = cls()
    comp.initialize(0.0)
    comp.set("u", [2.0, 0, 0, 0])
    comp.set("s", 0.75)
    comp.initialize(0.0)
    assert y == list(comp.get("y"))


def test_master_errors_name_the_slave_the_call_and_the_status(c_fmu, mixed_fmu):
    """The master's raw get/set path: a bad status, an error the FMU logged, a slave not instantiated."""
    from cosim.errors import FMUError
    from cosim.slaves.fmi2 import FMUSlave

    lag = FMUSlave("lag", c_fmu)
    write = lag.writer(["y"])  # an output: the C FMU answers fmi2Error
    with pytest.raises(FMUError, match=r"slave 'lag': .*not instantiated"):
        write(np.array([1.0]))
    lag.setup(0.0, 1.0)
    lag.exit_initialization()
    with pytest.raises(FMUError, match=r"^slave 'lag': fmi2SetReal of y failed: fmi2SetReal failed with status 3 \(error\)"):
        write(np.array([1.0]))
    assert lag.reader(["u", "y"])().shape == (2,)  # the slave still answers
    lag.terminate()
    with pytest.raises(FMUError, match="not instantiated"):
        lag.reader(["y"])()

    fmu, _ = mixed_fmu
    m = FMUSlave("m", fmu)
    m.setup(0.0, 1.0)
    m.exit_initialization()
    # our own binary returns the error status; pythonfmu's returned OK with the error logged
    with pytest.raises(FMUError, match=r"^slave 'm': fmi2SetReal of y\[2\] failed: fmi2SetReal "
                                       r"(?:logged an error|failed with status 3 \(error\)): m: y\[2\] \(value reference \d+\) is an output and cannot be set"):
        m.writer(["y[2]"])(np.array([1.0]))
    m.terminate()


def test_an_fmi2_step_that_logs_an_error_but_returns_ok_fails(c_fmu):
    """The error rule (cosim.slaves.fmu) for steps too: fmi2OK with an error logged during the
    step is a failed step, its message the FMU's; a step that logged only a warning is fine."""
    from cosim.errors import SlaveStepError
    from cosim.slaves.fmi2 import FMUSlave

    lag = FMUSlave("lag", c_fmu)
    lag.setup(0.0, 1.0)
    lag.exit_initialization()
    real_step = lag._raw.doStep

    def step_logging(level: int, text: bytes):
        def do_step(component, t, h, no_set_prior):
            lag._logger(component, b"lag", level, b"logStatusError", text)  # as the FMU's logger callback would
            return real_step(component, t, h, no_set_prior)
        return do_step

    try:
        lag._raw.doStep = step_logging(1, b"lag: just a warning")
        lag.do_step(0.0, 0.1)
        lag._raw.doStep = step_logging(3, b"lag: went wrong, said OK")
        with pytest.raises(SlaveStepError, match=r"^slave 'lag': step at t=0\.1 s failed: lag: went wrong, said OK$") as e:
            lag.do_step(0.1, 0.1)
        assert e.value.slave == "lag" and e.value.time == 0.1
        lag._raw.doStep = real_step
        assert lag.reader(["y"])().shape == (1,)  # the logged error is not the next call's
    finally:
        lag.terminate()


def test_the_cached_calls_follow_a_restored_state(mixed_fmu):
    """A VR list moved once is moved by a cached closure from then on; after fmi2SetFMUstate
    (which replaces the component's port dict) the same lists read and write the restored values."""
    fmu, _ = mixed_fmu
    inst = Instance(fmu, "restore")
    f, vr = inst.fmu, inst.vr
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.exitInitializationMode()
    u = [vr[f"u[{i}]"] for i in (1, 2, 3, 4)]
    mixed = [vr["u[3]"], vr["s"], vr["u[1]"]]  # several segments, a scalar port among them
    y = [vr[f"y[{i}]"] for i in range(1, 6)]
    f.setReal(u, [1.0, 2.0, 3.0, 4.0])
    f.setReal(mixed, [30.0, 0.5, 10.0])  # second list: both now cached
    f.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.1)
    y_then = f.getReal(y)
    assert f.getReal(mixed) == [30.0, 0.5, 10.0]
    state = f.deSerializeFMUstate(f.serializeFMUstate(f.getFMUstate()))
    f.setReal(u, [-1.0, -2.0, -3.0, -4.0])
    f.setReal(mixed, [7.0, 8.0, 9.0])
    f.doStep(currentCommunicationPoint=0.1, communicationStepSize=0.1)
    assert f.getReal(mixed) == [7.0, 8.0, 9.0]
    assert f.getReal(y) != y_then
    f.setFMUstate(state)
    assert f.getReal(y) == y_then
    assert f.getReal(u) == [10.0, 2.0, 30.0, 4.0]
    assert f.getReal(mixed) == [30.0, 0.5, 10.0]
    f.setReal(mixed, [5.0, 6.0, 7.0])  # writes into the restored dict, read back through it
    assert f.getReal(u) == [7.0, 2.0, 5.0, 4.0]
    assert f.getReal([vr["s"]]) == [6.0]
    assert inst.errors() == []
