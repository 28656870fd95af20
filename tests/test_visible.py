"""The recording describes itself and lays out per quantity; CLI options; figures."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cosim.cli.main import main
from cosim.observers.rrd import read_entities, read_scalars

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "examples" / "paper" / "paper.toml"


def _text(batches) -> str:
    for b in batches:
        if "TextDocument:text" in b.schema.names:
            return str(b.column("TextDocument:text").to_pylist()[0])
    return ""


@pytest.fixture(scope="module")
def paper_rrd(tmp_path_factory):
    p = tmp_path_factory.mktemp("rrd") / "paper.rrd"
    assert main(["run", str(PAPER), "--master", "inprocess", "--stop-time", "0.05", "--quiet", "--rrd", str(p)]) == 0
    return p


def test_recording_has_per_quantity_entities_and_description(paper_rrd):
    ents = read_entities(paper_rrd)
    for e in ("/panels/attitude/roll", "/panels/rate/pitch", "/panels/torque/y", "/panels/torque_limit/limit",
              "/panels/eta", "/thermal_classes/T_mean", "/thermal_classes/T_pert", "/panels/node5", "/panels/node9",
              "/panels/node25", "/legend", "/description/system", "/description/parameters",
              "/description/units", "/description/execution", "/attitude/euler", "/thermal/T_mean"):
        assert e in ents, e
    assert "[components.thermal]" in _text(ents["/description/system"])
    assert "| thermal | beta0_deg | 60.0 |" in _text(ents["/description/parameters"])
    units = _text(ents["/description/units"])
    assert "| /attitude/euler | 3 | rad |" in units and "| /thermal/T_mean | 64 | K |" in units
    sc = read_scalars(paper_rrd)
    t, roll = sc["panels/attitude/roll"]
    _, raw = sc["attitude/euler"]
    assert np.allclose(roll[:, 0], 1e12 * np.degrees(raw[:, 0]))  # pico-degrees after 0.05 s: tests/test_layouts.py
    _, lim = sc["panels/torque_limit/limit"]
    assert np.allclose(lim, [30.0, -30.0])  # mN m


def test_series_names_carry_units(paper_rrd):
    ents = read_entities(paper_rrd)

    def names(e):
        for b in ents[e]:
            if "SeriesLines:names" in b.schema.names:
                return b.column("SeriesLines:names").to_pylist()[0]
        return None

    assert names("/attitude/euler")[0] == "euler[1] (rad)"
    assert names("/thermal_classes/T_mean")[0] == "horizontal mean (K)"
    assert names("/panels/attitude/roll") == ["roll (pdeg)"]
    assert names("/panels/node9")[2] == "node 9 z (pm)"  # 0.05 s into the flux shock


def test_generic_blueprint_one_view_per_port_hides_large_vectors():
    from cosim.observers.rerun import MAX_SERIES_IN_VIEW, RerunRecorder
    from cosim.system.system import System

    s = System.from_toml(PAPER)
    ex = s.build(master="inprocess")
    r = RerunRecorder(path="unused.rrd")
    r.ports = [("thermal", "T_mean", "thermal/T_mean", 64, "K"), ("attitude", "euler", "attitude/euler", 3, "rad")]
    views = r.default_views()
    assert list(views) == ["attitude"] and len(views["attitude"]) == 1
    assert MAX_SERIES_IN_VIEW < 64
    ex.terminate()


def test_version(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out.startswith("cosim ")


def test_set_record_and_default_csv(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code = main(["run", str(PAPER), "--master", "inprocess", "--stop-time", "0.02", "--set", "thermal.T0=300",
                 "--set", "thermal.mode=geometric", "--record", "thermal.T_mean,attitude.euler"])
    assert code == 0
    out = capsys.readouterr().out
    assert "wrote paper.csv (the default" in out
    header = (tmp_path / "paper.csv").read_text().splitlines()[0].split(",")
    assert header[:2] == ["time", "thermal.T_mean[1]"] and "attitude.euler[3]" in header and len(header) == 68
    first = (tmp_path / "paper.csv").read_text().splitlines()[1].split(",")
    assert float(first[1]) == pytest.approx(300.0, abs=0.5)


@pytest.mark.parametrize("bad, msg", [("thermal.T0", "expected COMPONENT.PARAMETER=VALUE"),
                                      ("nope.T0=1", "no component 'nope'"),
                                      ("thermal.T0=[1,", "is not a TOML")])
def test_malformed_set_is_one_line(bad, msg, capsys):
    assert main(["run", str(PAPER), "--set", bad]) == 2
    err = capsys.readouterr().err
    assert msg in err and err.count("\n") == 1 and "Traceback" not in err


def test_plot(tmp_path, capsys):
    csv = tmp_path / "r.csv"
    csv.write_text("time,a.x[1],a.x[2],b.y\n0.0,1.0,2.0,3.0\n1.0,2.0,3.0,4.0\n")
    assert main(["plot", str(csv), "a.x", "b.y", "--out", str(tmp_path / "f.png")]) == 0
    assert (tmp_path / "f.png").read_bytes()[:4] == b"\x89PNG"
    assert main(["plot", str(csv), "a.nope"]) == 2
    assert "no column a.nope in" in capsys.readouterr().err
    assert main(["plot", str(tmp_path / "missing.csv"), "a.x"]) == 2
    assert "no such file" in capsys.readouterr().err
    assert main(["plot", str(tmp_path), "a.x"]) == 2
    assert "is a directory" in capsys.readouterr().err


def test_figures_written_and_deterministic(tmp_path):
    from hooptruss.figures import SERIES_FIGURES, compute_series, plot_all

    series = compute_series(thermal_stop=200.0, attitude_stop=0.5, figure14_stop=12.0)
    a = plot_all(series, tmp_path / "a")
    b = plot_all(series, tmp_path / "b")
    assert sorted(p.name for ps in a.values() for p in ps) == sorted(p.name for ps in b.values() for p in ps) \
        == sorted(SERIES_FIGURES)
    for name in SERIES_FIGURES:
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name


def test_report_embeds_figures_only_when_given():
    import json

    from hooptruss.reproduce.driver import DEFAULT_JSON, render_markdown

    results = json.loads(DEFAULT_JSON.read_text())
    plain = render_markdown(results)
    assert "![" not in plain
    with_figs = render_markdown(results, {"thermal": ["figures/fig08_mean_temperature.png"]})
    assert "![Figure 8: average temperature of each beam class (K)](figures/fig08_mean_temperature.png)" in with_figs


def test_mode_view(tmp_path):
    from hooptruss.mode_view import log_modes

    out = log_modes(tmp_path / "m.rrd", 3, frames=4)
    assert len(out["frequencies_hz"]) == 3
    ents = read_entities(tmp_path / "m.rrd")
    assert {"/modes/mode1/beams", "/modes/mode3/undeformed", "/modes_table"} <= set(ents)
