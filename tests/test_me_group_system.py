"""Model-exchange groups named in a system (cosim.system.groups) and system files written back (cosim.system.tomlout).

The two linear model-exchange FMUs of tests/test_model_exchange_group.py (tests/data/cfmu_me,
compiled here), connected both ways: as a ``[groups.plant]`` of a system file they run as the
group built in Python (bit for bit: the same code), and the group matches the monolithic
4-state solution by the matrix exponential (an independent solution) at any macro step, where
the same file without the group (separate members, inputs held over the step) is first order.
A system written with ``System.to_toml`` reads back as the same system; TOML values written by
:func:`cosim.system.tomlout.toml_value` read back as themselves (property-based).
"""

from __future__ import annotations

import math
import pickle
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from cosim import System
from cosim.errors import ArgumentTypeError, ConfigurationError
from cosim.slaves.me import FMU2MESlave
from cosim.slaves.me_group import MEGroupSlave
from cosim.system.tomlout import toml_value
from tests.test_model_exchange import _compile
from tests.test_model_exchange_group import PA, PB, _monolithic

SOLVER = {"method": "BDF", "rtol": 1e-10, "atol": 1e-12}


@pytest.fixture(scope="module")
def linear(tmp_path_factory) -> Path:
    return _compile(tmp_path_factory.mktemp("cfmu_me_sys"), 2, "linear")


def _toml(linear: Path, h: float = 0.2, group: bool = True, extra: str = "") -> str:
    text = f"""
[system]
name = "pair"
stop_time = 2.0
macro_step = {h!r}
isolate = false
allow_algebraic_loops = true
"""
    for name, p in (("a", PA), ("b", PB)):
        text += f'\n[components.{name}]\nfmu = "{linear}"\nsolver = {toml_value(SOLVER)}\n' \
                f"[components.{name}.parameters]\n" + "".join(f"{k} = {v!r}\n" for k, v in p.items())
    if group:
        text += '\n[groups.plant]\nmembers = ["a", "b"]\n'
    text += '\n[[connections]]\nfrom = "a.y"\nto = "b.u"\n\n[[connections]]\nfrom = "b.y"\nto = "a.u"\n'
    return text + extra


def _file(tmp_path: Path, text: str, name: str = "pair.toml") -> Path:
    f = tmp_path / name
    f.write_text(text)
    return f


def _run(system: System):
    with system.build("fmu") as ex:
        return ex.run()


def test_a_group_of_a_system_file_runs_as_the_group_built_in_python_bit_for_bit(linear, tmp_path):
    from_file = _run(System.from_toml(_file(tmp_path, _toml(linear))))
    s = System(stop_time=2.0, macro_step=0.2, isolate=False, name="pair")
    s.add("plant", component=MEGroupSlave("plant", {"a": FMU2MESlave("a", linear), "b": FMU2MESlave("b", linear)},
                                          [("a.y", "b.u"), ("b.y", "a.u")], SOLVER),
          parameters={**{f"a.{k}": v for k, v in PA.items()}, **{f"b.{k}": v for k, v in PB.items()}})
    built = _run(s)
    assert from_file.columns == built.columns and "plant.a.y" in from_file.columns
    np.testing.assert_array_equal(from_file.values, built.values)


def test_the_grouped_file_is_exact_inside_the_step_where_separate_members_are_first_order(linear, tmp_path):
    grouped = _run(System.from_toml(_file(tmp_path, _toml(linear, h=0.2))))
    exact = _monolithic(grouped.time)
    group_error = np.max(np.abs(np.column_stack([grouped.column("plant.a.y"), grouped.column("plant.b.y")])
                                - exact[:, [0, 2]]))
    assert group_error < 1e-8
    errors = []
    for h in (0.02, 0.01):
        r = _run(System.from_toml(_file(tmp_path, _toml(linear, h=h, group=False))))
        errors.append(float(np.max(np.abs(r.column("a.y") - _monolithic(r.time)[:, 0]))))
    assert 0.9 < math.log2(errors[0] / errors[1]) < 1.1, errors
    assert errors[1] > 1e4 * group_error  # at a 20 times smaller step


def test_outer_connections_order_record_and_set_name_the_members(linear, tmp_path):
    extra = f"""
[components.c]
fmu = "{linear}"
[components.c.parameters]
b = 1.0
x1_0 = 0.0

[[connections]]
from = "a.y"
to = "c.u"
"""
    text = _toml(linear, extra=extra).replace('isolate = false', 'isolate = false\norder = ["a", "c", "b"]\n'
                                                                    'record = ["a.y", "c.y"]')
    f = _file(tmp_path, text)
    s = System.from_toml(f)
    s.components["a"].parameters["x1_0"] = 0.5  # as `cosim run --set a.x1_0=0.5` sets it
    r = _run(s)
    assert r.columns == ["plant.a.y", "c.y"]
    assert r.column("plant.a.y")[0] == 0.5 and np.ptp(r.column("c.y")) > 0.1


def test_cosim_run_set_reaches_a_grouped_member(linear, tmp_path):
    from cosim.cli.main import main

    f = _file(tmp_path, _toml(linear))
    out = tmp_path / "out.csv"
    assert main(["run", str(f), "--set", "a.x1_0=0.25", "--csv", str(out), "--quiet"]) == 0
    header = out.read_text().splitlines()[0].split(",")
    first = out.read_text().splitlines()[1].split(",")
    assert float(first[header.index("plant.a.y")]) == 0.25


def test_an_isolated_and_a_pickled_group_run_as_the_group_in_process(linear, tmp_path):
    text = _toml(linear, h=0.5)
    here = _run(System.from_toml(_file(tmp_path, text)))
    iso = System.from_toml(_file(tmp_path, text.replace("isolate = false", "isolate = true"), "iso.toml"))
    with iso.build("fmu") as ex:
        assert type(ex.members["plant"].slave).__name__ == "IsolatedSlave"
        r = ex.run()
    np.testing.assert_array_equal(r.values, here.values)
    again = pickle.loads(pickle.dumps(System.from_toml(_file(tmp_path, text))))  # as a study sends it to a worker
    np.testing.assert_array_equal(_run(again).values, here.values)


def test_a_grouped_system_round_trips_through_to_toml(linear, tmp_path):
    s = System.from_toml(_file(tmp_path, _toml(linear, extra='\n[algorithm]\n')))
    s.groups["plant"].solver = dict(SOLVER)
    for m in ("a", "b"):
        s.components[m].solver = None
    s.components["a"].parameters["note"] = 'quote " and \\ and é'
    s.connections[0] = type(s.connections[0])("a.y", "b.u", None)
    (tmp_path / "sub").mkdir()
    text = s.to_toml(tmp_path / "sub" / "out.toml")
    back = System.from_toml(tmp_path / "sub" / "out.toml")
    assert 'fmu = "../' in text
    assert back.groups == s.groups and back.connections == s.connections
    for name, spec in s.components.items():
        got = back.components[name]
        assert Path(got.fmu).resolve() == Path(spec.fmu).resolve()
        assert (got.parameters, got.solver, got.step_multiple, got.isolate) == \
            (spec.parameters, spec.solver, spec.step_multiple, spec.isolate)
    for key in ("name", "start_time", "stop_time", "macro_step", "algorithm", "isolate", "allow_algebraic_loops",
                "record", "order", "max_steps", "algorithm_options"):
        assert getattr(back, key) == getattr(s, key), key
    assert back.to_toml(tmp_path / "sub" / "again.toml") == text


def test_to_toml_refuses_what_a_file_cannot_say(linear):
    from cosim import Jacobi

    s = System(stop_time=1.0).add("m", fmu=linear)
    s.add("g", component=MEGroupSlave("g", {"a": FMU2MESlave("a", linear), "b": FMU2MESlave("b", linear)}))
    with pytest.raises(ConfigurationError, match=r"^g: a component object cannot be written to a system file"):
        s.to_toml()
    with pytest.raises(ConfigurationError, match=r"algorithm is a Jacobi object"):
        System(algorithm=Jacobi()).add("m", fmu=linear).to_toml()
    with pytest.raises(ConfigurationError, match=r"\[components\.m\] parameter k: a object"):
        System().add("m", fmu=linear, parameters={"k": object()}).to_toml()


_SCALARS = (st.booleans() | st.integers(-2**63, 2**63 - 1) | st.floats(allow_nan=False) | st.text(max_size=20))


@settings(max_examples=200, deadline=None)
@given(st.recursive(_SCALARS, lambda c: st.lists(c, max_size=4)
                    | st.dictionaries(st.text(min_size=1, max_size=8), c, max_size=3), max_leaves=12))
def test_a_written_toml_value_reads_back_as_itself(v):
    assert tomllib.loads(f"v = {toml_value(v)}")["v"] == v


def test_nan_and_infinity_are_written_as_toml_reads_them():
    got = tomllib.loads(f"v = {toml_value([math.nan, math.inf, -math.inf, np.float64(0.1), np.int64(3)])}")["v"]
    assert math.isnan(got[0]) and got[1:] == [math.inf, -math.inf, 0.1, 3]


# -- hostile groups: one line each, naming the group --------------------------------------------

def _grouped(linear: Path, c_fmu: Path, members: list[str], **kw) -> System:
    s = System(stop_time=1.0, macro_step=0.5, isolate=False)
    for name in ("a", "b", "d"):
        s.add(name, fmu=linear, solver=kw.pop(f"solver_{name}", None), step_multiple=kw.pop(f"step_{name}", 1),
              interface=kw.pop(f"interface_{name}", None))
    s.add("cs", fmu=c_fmu)
    s.group("plant", members, kw.pop("solver", None))
    for g, ms in kw.pop("more", {}).items():
        s.group(g, ms)
    for a, b in kw.pop("connect", []):
        s.connect(a, b)
    return s


@pytest.mark.parametrize("members, kw, message", [
    (["a", "cs"], {}, r"group 'plant': member 'cs' \(Lag\.fmu\) is a co-simulation FMU only"),
    (["a", "b"], {"interface_b": "co-simulation"}, r"group 'plant': member 'b' has interface = 'co-simulation'"),
    (["a", "zz"], {}, r"group 'plant': no member 'zz'; the members are: a, b, d, cs"),
    (["a", "b"], {"more": {"other": ["b", "d"]}}, r"group 'other': member 'b' is in group 'plant' too"),
    (["a", "a"], {}, r"group 'plant': member 'a' is listed twice"),
    (["a"], {}, r"group 'plant': a group of 1 \(a\) integrates nothing together"),
    (["a", "b"], {"solver_a": {"method": "BDF"}, "solver_b": {"method": "Radau"}},
     r"group 'plant': the members' solver tables differ \(a: \{'method': 'BDF'\}; b: \{'method': 'Radau'\}\)"),
    (["a", "b"], {"solver": {"method": "BDF"}, "solver_b": {"method": "Radau"}},
     r"group 'plant': member 'b' has solver \{'method': 'Radau'\}, the group \{'method': 'BDF'\}"),
    (["a", "b"], {"step_b": 2}, r"group 'plant': the members' step_multiple differ \(a = 1, b = 2\)"),
    (["a", "b"], {"connect": [("a.y", "b.u[1]")]}, r"group 'plant': inner connection a\.y -> b\.u\[1\]: connect whole"),
    (["a", "b"], {"solver": {"method": "Euler"}}, r"group 'plant': .*Euler"),
])
def test_a_bad_group_is_one_line_naming_it(linear, c_fmu, members, kw, message):
    with pytest.raises(ConfigurationError, match=message) as e:
        _grouped(linear, c_fmu, members, **kw).build("fmu")
    assert "\n" not in str(e.value)


def test_a_group_of_a_model_or_named_as_a_member_is_refused(linear):
    s = System(stop_time=1.0).add("a", fmu=linear).add("osc", model="Oscillator").group("a", ["a", "osc"])
    with pytest.raises(ConfigurationError) as e:
        s.build("inprocess")
    assert "group 'a': 'a' is a member's name too" in str(e.value)
    assert "group 'a': member 'osc' is the model 'Oscillator'; a group holds model-exchange FMU files" in str(e.value)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("args, message", [
    ((1, ["a", "b"]), r"System\.group: name must be a group name string, got int 1"),
    (("g", "ab"), r"System\.group\('g'\): members must be a list of member names, got 'ab'"),
    (("g", ["a", 2]), r"members must be a list of member names"),
    (("g", ["a", "b"], "BDF"), r"solver must be a table of solver options, got 'BDF'"),
])
def test_system_group_refuses_wrong_types(args, message):
    with pytest.raises(ArgumentTypeError, match=message):
        System().group(*args)


@pytest.mark.parametrize("table, message", [
    ('[groups.plant]\nmembers = "a"\n', r"\[groups\.plant\]: 'members' must be an array of member names, got 'a'"),
    ('[groups.plant]\nmembers = ["a", "b"]\nsolver = 3\n', r"\[groups\.plant\]: 'solver' must be a table"),
    ('[groups.plant]\nmembers = ["a", "b"]\nmethod = "BDF"\n', r"\[groups\.plant\]: unknown key\(s\) \['method'\]"),
    ('groups = 3\n', r"'groups' must be tables \[groups\.NAME\], got int"),
    ('[groups]\nplant = 3\n', r"groups\.plant: must be a table \[groups\.plant\]"),
])
def test_a_bad_groups_table_is_one_line(linear, tmp_path, table, message):
    text = _toml(linear, group=False)
    text = table + text if table.startswith("groups =") else text + "\n" + table
    with pytest.raises(ConfigurationError, match=message) as e:
        System.from_toml(_file(tmp_path, text))
    assert "\n" not in str(e.value)


def test_export_ssp_refuses_a_grouped_system_in_one_line(linear, tmp_path):
    from cosim.system.ssp import write_ssp
    from cosim.system.ssp.schema import SSPError

    s = System.from_toml(_file(tmp_path, _toml(linear)))
    with pytest.raises(SSPError, match=r"^pair: model-exchange group\(s\) \['plant'\]: SSP has no such grouping; "
                                       r"write the members ungrouped") as e:
        write_ssp(s, tmp_path / "pair.ssp")
    assert "\n" not in str(e.value)


def test_cosim_inspect_lists_grouped_members_and_their_ports(linear, tmp_path, capsys):
    from cosim.cli.main import main

    assert main(["inspect", str(_file(tmp_path, _toml(linear)))]) == 0
    out = capsys.readouterr().out
    assert "| a | FMU (FMI 2.0), model-exchange group plant |" in out
    assert "| `a.y` | (none) | Real | `b.u` | (none) | Real | 1 | - |" in out
