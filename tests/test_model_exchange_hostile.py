"""Hostile model-exchange settings: one-line errors naming the member.

A bad ``interface`` value; ``interface`` or ``solver`` on a member that is not an FMU file
(a registered ``model`` or a component object: refused, not ignored); an FMU that declares
both interfaces runs as co-simulation by default and as model exchange on request. The FMU
is compiled here from C (tests/data/cfmu_me/me.c, the bouncing ball).
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest

from components.oscillator import CoupledMass
from cosim import System
from cosim.errors import ConfigurationError
from cosim.slaves.fmi2 import FMUSlave
from cosim.slaves.me import FMU2MESlave, interfaces, open_member
from tests.test_model_exchange import _bounce_times, _compile


@pytest.fixture(scope="module")
def ball(tmp_path_factory) -> Path:
    return _compile(tmp_path_factory.mktemp("cfmu_me_h"), 1, "ball")


@pytest.fixture(scope="module")
def both(ball, tmp_path_factory) -> Path:
    """The ball with a <CoSimulation> element beside its <ModelExchange> (the binary is ME only)."""
    out = tmp_path_factory.mktemp("cfmu_me_both") / "both.fmu"
    with zipfile.ZipFile(ball) as src, zipfile.ZipFile(out, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = data.replace(b"<ModelExchange ", b'<CoSimulation modelIdentifier="ball"/>\n  <ModelExchange ')
            dst.writestr(item, data)
    return out


def _build(s: System):
    with s.build("fmu") as ex:
        return ex.run()


@pytest.mark.parametrize("bad", ["ME", "", "model_exchange", 1])
def test_a_bad_interface_value_is_one_line_naming_the_member(ball, bad):
    s = System(stop_time=0.1, macro_step=0.1, isolate=False).add("b", fmu=ball, interface=bad)
    with pytest.raises(ConfigurationError, match=r"b: interface = .*; expected one of 'co-simulation', "
                                                 r"'model-exchange'") as e:
        _build(s)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("keys, said", [({"interface": "model-exchange"}, "'interface' is"),
                                        ({"solver": {"method": "BDF"}}, "'solver' is"),
                                        ({"interface": "co-simulation", "solver": {}}, "'interface' and 'solver' are")])
@pytest.mark.parametrize("master", ["inprocess", "fmu"])
def test_interface_or_solver_on_a_model_member_is_refused_in_one_line(keys, said, master):
    s = System(stop_time=0.1, macro_step=0.1, isolate=False).add("m1", model="CoupledMass", **keys)
    with pytest.raises(ConfigurationError, match=rf"m1: {said} for members given as an FMU file \('fmu'\); "
                                                 r"this member is the model 'CoupledMass'") as e:
        with s.build(master) as ex:
            ex.run()
    assert "\n" not in str(e.value)


def test_interface_on_a_component_object_is_refused_in_one_line():
    s = System(stop_time=0.1, macro_step=0.1).add("m1", component=CoupledMass(), interface="model-exchange")
    with pytest.raises(ConfigurationError, match=r"m1: 'interface' is for members given as an FMU file \('fmu'\); "
                                                 r"this member is a component object"):
        _build(s)


def test_the_system_file_refuses_solver_on_a_model_member(tmp_path):
    toml = tmp_path / "m.toml"
    toml.write_text('[system]\nstop_time = 0.1\nmacro_step = 0.1\n[components.m1]\nmodel = "CoupledMass"\n'
                    '[components.m1.solver]\nmethod = "BDF"\n')
    with pytest.raises(ConfigurationError, match=r"m1: 'solver' is for members given as an FMU file"):
        with System.from_toml(toml).build("inprocess") as ex:
            ex.run()


def test_an_fmu_with_both_interfaces_runs_as_model_exchange_on_request(both):
    assert interfaces(both) == {"co-simulation", "model-exchange"}
    assert type(open_member("b", both)) is FMUSlave  # co-simulation by default
    assert isinstance(open_member("b", both, "model-exchange"), FMU2MESlave)
    s = System(stop_time=1.0, macro_step=0.01, isolate=False)
    s.add("b", fmu=both, interface="model-exchange", solver={"method": "Radau", "rtol": 1e-9})
    r = _build(s)
    at = np.flatnonzero(np.diff(r.column("b.bounces"))) + 1
    np.testing.assert_allclose(r.column("b.t_bounce")[at], _bounce_times(9.81, 0.8, 1.0, 1), rtol=0, atol=1e-6)
    with pytest.raises(ConfigurationError, match=r"b: solver options are for model-exchange members; both\.fmu "
                                                 r"runs as co-simulation"):
        _build(System(stop_time=0.1, macro_step=0.1, isolate=False).add("b", fmu=both, solver={"method": "BDF"}))
