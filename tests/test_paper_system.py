"""The paper's four-FMU system: file = script, FMU = in-process, recording contents, FMUs under fmpy."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cosim.cli.main import main as cosim_main
from hooptruss.paper import paper_system
from cosim.observers.rrd import read_entities, read_scalars
from cosim.system.system import System

ROOT = Path(__file__).resolve().parent.parent
PAPER_TOML = ROOT / "examples" / "paper" / "paper.toml"


def test_toml_is_the_script_system():
    a = System.from_toml(PAPER_TOML)
    b = paper_system(record_every=10)
    for attr in ("start_time", "stop_time", "macro_step", "algorithm", "order", "record_every"):
        assert getattr(a, attr) == getattr(b, attr), attr
    assert list(a.components) == list(b.components)
    for name, spec in b.components.items():
        other = a.components[name]
        assert (other.model, other.step_multiple, other.parameters) == (spec.model, spec.step_multiple, spec.parameters), name
    assert a.connections == b.connections


@pytest.fixture(scope="module")
def both_masters():
    out = {}
    for master in ("inprocess", "fmu"):
        with paper_system(stop_time=0.6).build(master) as ex:
            out[master] = ex.run()
    return out


def test_fmu_and_inprocess_agree_on_every_signal(both_masters):
    a, b = both_masters["inprocess"], both_masters["fmu"]
    assert a.columns == b.columns and len(a.columns) > 400
    np.testing.assert_array_equal(a.time, b.time)
    np.testing.assert_allclose(b.values, a.values, rtol=0, atol=1e-12)
    assert a.calls == {"thermal": 60, "structure": 600, "attitude": 600, "controller": 600}


def test_recording_has_every_coupled_signal_and_the_3d_truss(tmp_path, capsys):
    rrd = tmp_path / "p.rrd"
    assert cosim_main(["run", str(PAPER_TOML), "--master", "inprocess", "--stop-time", "0.5",
                       "--rrd", str(rrd), "--quiet"]) == 0
    sc = read_scalars(rrd)
    wanted = {
        "thermal_classes/T_mean": 4, "thermal_classes/T_pert": 4, "thermal/T_mean": 64,
        "structure/eta": 3, "structure/eta_dot": 3, "structure/D": 3,
        "attitude/euler": 3, "attitude/w": 3, "attitude/w_dot": 3, "attitude/q": 4,
        "controller/w_cmd": 3, "controller/s_w": 3, "controller/s_n": 3, "controller/Tc": 3,
    }
    for entity, width in wanted.items():
        assert entity in sc, entity
        t, v = sc[entity]
        assert v.shape == (51, width), (entity, v.shape)
        assert t[-1] == 500_000_000
    # temperatures per class: the class means of the per-beam signal
    t_beams = sc["thermal/T_mean"][1]
    assert sc["thermal_classes/T_mean"][1][-1, 1] == pytest.approx(t_beams[-1, 32:48].mean(), rel=1e-12)
    ent = read_entities(rrd)
    nodes = [b for b in ent["/world/spacecraft/truss/nodes"] if b.num_rows]
    positions = nodes[-1].column("Points3D:positions").to_pylist()[-1]
    assert len(positions) == 32  # the model's node count
    beams = [b for b in ent["/world/spacecraft/truss/beams"] if b.num_rows][-1]
    assert len(beams.column("LineStrips3D:strips").to_pylist()[-1]) == 64
    assert "/world/spacecraft/hub" in ent


def test_each_fmu_runs_alone_under_fmpy_with_inputs_from_csv(tmp_path):
    """fmpy.simulate_fmu drives each FMU alone from the inputs the co-simulation gave it."""
    from cosim.slaves.cache import fmu_for

    from .conftest import simulate_in_subprocess

    s = paper_system(stop_time=0.2, algorithm="jacobi")
    inputs = {"thermal": ["sun_dir"], "structure": ["T_mean", "T_y", "T_z", "w", "w_dot"],
              "attitude": ["Tc", "D", "eta_dot", "theta_res"], "controller": ["euler", "w"]}
    outputs = {"thermal": ["T_mean"], "structure": ["eta", "D"], "attitude": ["euler", "w"],
               "controller": ["Tc", "s_n"]}
    s.record = [f"{c}.{p}" for c in inputs for p in inputs[c] + outputs[c]]
    with s.build("inprocess") as ex:
        r = ex.run()
    for comp in inputs:
        spec = s.components[comp]
        step = spec.step_multiple * s.macro_step
        rows = np.arange(0, len(r.time), spec.step_multiple)
        in_cols = [c for c in r.columns if c.split(".")[0] == comp and c.split(".")[1].split("[")[0] in inputs[comp]]
        # Jacobi: the input held over [t_n, t_n+1] is what was moved at t_n, i.e. recorded at row n
        table = np.zeros(len(rows), dtype=[("time", float)] + [(c.split(".", 1)[1], float) for c in in_cols])
        table["time"] = r.time[rows]
        for c in in_cols:
            table[c.split(".", 1)[1]] = r.column(c)[rows]
        csv_path = tmp_path / f"{comp}_inputs.csv"
        np.savetxt(csv_path, np.column_stack([table[n] for n in table.dtype.names]), delimiter=",",
                   header=",".join(table.dtype.names), comments="")
        fmu = fmu_for(spec.model)
        params = {k: v for k, v in spec.parameters.items() if not isinstance(v, (list, tuple))}
        out_cols = [c for c in r.columns if c.split(".")[0] == comp and c.split(".")[1].split("[")[0] in outputs[comp]]
        assert in_cols and out_cols, comp   # else the comparison loop below would check nothing
        res = simulate_in_subprocess(fmu, tmp_path, csv_path, start_time=0.0, stop_time=0.2, step_size=step,
                                     output_interval=step, start_values=params,
                                     output=[c.split(".", 1)[1] for c in out_cols])
        for c in out_cols:
            np.testing.assert_allclose(res[c.split(".", 1)[1]], r.column(c)[rows], rtol=1e-9, atol=1e-15,
                                       err_msg=f"{comp}: {c}")


def test_spacecraft_parameters_reach_every_component_and_must_agree():
    from cosim.errors import ConfigurationError

    s = paper_system(spacecraft={"bay_width": 2.5, "height": 2.5, "hub_mass": 150.0})
    assert s.components["thermal"].parameters["bay_width"] == 2.5
    assert "hub_mass" not in s.components["thermal"].parameters
    assert s.components["structure"].parameters["hub_mass"] == 150.0
    assert s.components["attitude"].parameters["height"] == 2.5
    with pytest.raises(ConfigurationError, match=r"bay_width differs between components: thermal 2.0, structure 3.0"):
        paper_system(thermal={"bay_width": 2.0}, structure={"bay_width": 3.0})
    with pytest.raises(ConfigurationError, match=r"unknown parameter\(s\) \['bays'\]"):
        paper_system(spacecraft={"bays": 12})
