"""A CSV table drives an FMU's inputs (model = "Table", in process under any master)."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.errors import CosimError
from cosim.system.system import System
from cosim.slaves.table_source import TableSource

CSV = "time,u,i\n0,0,1\n0.25,1,1\n0.25,2,3\n1,-1,4\n"


def test_hold_and_linear_interpolation(tmp_path):
    f = tmp_path / "in.csv"
    f.write_text(CSV)
    lin, hold = TableSource(file=str(f), interpolation="linear"), TableSource(file=str(f))
    assert list(lin.ports)[2:] == ["u", "i"]
    for c in (lin, hold):
        c.initialize(0.0)
    assert lin.value_at(0.125).tolist() == [0.5, 1.0]
    assert lin.value_at(0.25).tolist() == [2.0, 3.0]  # an event: the later row at its time
    assert lin.value_at(0.625).tolist() == [0.5, 3.5]
    assert hold.value_at(0.2).tolist() == [0.0, 1.0] and hold.value_at(0.25).tolist() == [2.0, 3.0]
    assert hold.value_at(5.0).tolist() == [-1.0, 4.0] and hold.value_at(-1.0).tolist() == [0.0, 1.0]


def test_bad_tables_are_one_line_errors(tmp_path):
    f = tmp_path / "bad.csv"
    for text, msg in (("time,a b\n0,1\n", "not an identifier"), ("time,a\n1,1\n0,2\n", "non-decreasing"),
                      ("time,a\n0,x\n", "not a number")):
        f.write_text(text)
        with pytest.raises(CosimError, match=msg):
            TableSource(instance_name="src", file=str(f))
    with pytest.raises(CosimError, match="src: cannot read the table"):
        TableSource(instance_name="src", file=str(tmp_path / "missing.csv"))


def test_table_drives_an_fmu_like_fmpys_input(types_fmu, tmp_path):
    """Under Jacobi the FMU steps from t_n with the table's value at t_n, as fmpy's input= does;
    this FMU's y = k u is direct feedthrough, recorded here with the inputs of its row's time."""
    from fmpy import simulate_fmu

    f = tmp_path / "in.csv"
    f.write_text(CSV)
    toml = tmp_path / "drive.toml"
    toml.write_text(f'[system]\nstop_time = 1.0\nmacro_step = 0.125\n'
                    '[components.lin]\nmodel = "Table"\nparameters = {{ file = "in.csv", interpolation = "linear" }}\n'
                    '[components.hold]\nmodel = "Table"\nparameters = {{ file = "in.csv" }}\n'
                    f'[components.m]\nfmu = "{types_fmu}"\n'
                    '[[connections]]\nfrom = "lin.u"\nto = "m.u"\n'
                    '[[connections]]\nfrom = "hold.i"\nto = "m.i_in"\nconvert = "integer"\n'.replace("{{", "{").replace("}}", "}"))
    for master in ("fmu", "inprocess"):
        with System.from_toml(toml).build(master) as ex:
            r = ex.run()
        lin = TableSource(file=str(f), interpolation="linear")
        hold = TableSource(file=str(f))
        np.testing.assert_array_equal(r.column("m.y"), [2.0 * lin.value_at(t)[0] for t in r.time])
        ref = simulate_fmu(str(types_fmu), stop_time=1.0, output_interval=0.125,
                           input=np.array([(0, 0, 1), (0.25, 1, 1), (0.25, 2, 3), (1, -1, 4)],
                                          dtype=[("time", float), ("u", float), ("i_in", np.int32)]))
        # fmpy records after the step with the step's inputs: its row n + 1 is our row n for y
        np.testing.assert_allclose(ref["y"][1:], r.column("m.y")[:-1], rtol=0, atol=1e-15)
        # count = steps + n + i_in: the held Integer column arrives at the same steps as fmpy's
        np.testing.assert_array_equal(ref["count"][1:], r.column("m.count")[:-1] + 1)
        assert r.column("m.count")[-1] == 8 + 3 + hold.value_at(1.0)[1]
