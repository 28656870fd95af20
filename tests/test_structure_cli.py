"""`cosim modal` and `cosim reproduce --only modal` (the structure's part)."""

import argparse
import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from components.errors import ParameterError
from hooptruss import modal_cli
from hooptruss.reproduce import modal as rep_modal


def _args(*argv):
    p = argparse.ArgumentParser()
    modal_cli.add_arguments(p)
    return p.parse_args(list(argv))


def test_modal_json(capsys):
    assert modal_cli.main(_args("--json")) == 0
    out = json.loads(capsys.readouterr().out)
    f = np.array(out["frequencies_hz"])
    assert f.size == 6 and np.all(np.diff(f) > 0)
    assert_allclose(f, rep_modal.PAPER_HZ, rtol=0.015)
    assert_allclose(out["mass_kg"], 13.639, atol=1e-3)
    assert len(out["labels"]) == 6 and "relative_error" in out


def test_modal_table_and_other_geometry(capsys):
    assert modal_cli.main(_args("--bays", "6", "--bay-width", "1.5", "--height", "1", "--modes", "3")) == 0
    text = capsys.readouterr().out
    assert "6 bays" in text and "Table 2" not in text
    assert len([ln for ln in text.splitlines() if ln.strip()[:1].isdigit()]) == 3
    assert modal_cli.main(_args()) == 0
    assert "Table 2" in capsys.readouterr().out


@pytest.mark.parametrize("argv, match", [
    (("--bays", "2"), r"--bays = 2: expected an integer >= 3"),
    (("--bay-width", "0"), r"--bay-width = 0.0: expected a length > 0"),
    (("--height", "-1"), r"--height = -1.0"),
    (("--modes", "0"), r"--modes = 0: expected an integer in 1\.\.180"),
    (("--bays", "3", "--modes", "25"), r"--modes = 25: expected an integer in 1\.\.24"),
])
def test_modal_bad_input(argv, match):
    with pytest.raises(ParameterError, match=match):
        modal_cli.main(_args(*argv))


def test_reproduce_modal():
    res = rep_modal.run("modal")
    for k in ("frequencies_hz", "paper_hz", "relative_error", "mass_kg", "labels"):
        assert k in res
    assert np.abs(res["relative_error"]).max() < 0.015
    assert_allclose(np.array(res["frequencies_hz"]) / res["paper_hz"] - 1, res["relative_error"])
    json.dumps(res)  # JSON-serialisable
    lines = rep_modal.report("modal", res)
    table2 = lines[:lines.index("", 2)]                     # the first table: Table 2
    assert sum(ln.startswith("| ") and ln[2].isdigit() for ln in table2) == 6
    # the convergence study renders one row per number of modes
    assert sum(ln.startswith(f"| {n} | ") for ln in lines for n in rep_modal.CONVERGENCE_MODES) \
        >= len(rep_modal.CONVERGENCE_MODES)


# --------------------------------------------------------------------------- cosim modal --spacecraft
def _cosim(argv, capsys):
    from cosim.cli.main import main

    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_modal_spacecraft_json_against_the_full_fe(capsys):
    from hooptruss.spacecraft_fe import free_free_modes, spacecraft_model

    code, out, _ = _cosim(["modal", "--spacecraft", "--modes", "30", "--json"], capsys)
    assert code == 0
    res = json.loads(out)
    assert set(res) == {"reduced_frequencies_hz", "full_frequencies_hz", "n_modes", "mass_kg", "inertia_kg_m2"}
    red, full = np.array(res["reduced_frequencies_hz"]), np.array(res["full_frequencies_hz"])
    assert res["n_modes"] == 30 and red.size == full.size == 30
    assert np.all(np.diff(red) > 0) and np.all(np.diff(full) > 0)
    # the reduced model converges to the full FE with recoil: first six within 0.5 %
    assert np.abs(red[:6] / full[:6] - 1).max() < 5e-3
    # a Ritz projection: never below the full model's frequencies
    assert np.all(red >= full * (1 - 1e-9))
    # the full frequencies are the free-free FE's, computed here independently (and at more modes)
    ff = free_free_modes(40, spacecraft_model())
    assert_allclose(full, ff.frequencies_hz[:30], rtol=1e-9)
    # mass properties: the hub (100 kg) plus the antenna, inertia about the mass centre, symmetric
    assert_allclose(res["mass_kg"], 100.0 + modal_cli.analyse()["mass_kg"], rtol=1e-12)
    J = np.array(res["inertia_kg_m2"])
    assert J.shape == (3, 3) and np.allclose(J, J.T) and np.all(np.linalg.eigvalsh(J) > 0)


def test_modal_spacecraft_table_shows_what_recoil_fixes(capsys):
    code, out, _ = _cosim(["modal", "--spacecraft", "--modes", "10"], capsys)
    assert code == 0
    rows = [ln.split() for ln in out.splitlines() if ln.strip()[:1].isdigit()]
    assert len(rows) == 10
    err_recoil = [abs(float(r[3].rstrip("%"))) for r in rows]
    err_pinned = [abs(float(r[5].rstrip("%"))) for r in rows]
    assert max(err_pinned[:6]) > 10.0 and max(err_recoil[:4]) < 1.0


def test_modal_spacecraft_other_geometry_agrees_with_its_full_fe(capsys):
    code, out, _ = _cosim(["modal", "--spacecraft", "--bays", "6", "--modes", "60", "--json"], capsys)
    assert code == 0
    res = json.loads(out)
    assert_allclose(res["reduced_frequencies_hz"][:6], res["full_frequencies_hz"][:6], rtol=1e-3)


@pytest.mark.parametrize("argv, match", [
    (["--modes", "0"], r"--modes = 0: expected an integer in 1\.\.180"),
    (["--modes", "181"], r"--modes = 181: expected an integer in 1\.\.180"),
    (["--bays", "2"], r"--bays = 2: expected an integer >= 3"),
    (["--elements-per-beam", "0"], r"--elements-per-beam = 0"),
])
def test_modal_spacecraft_bad_input_one_line_exit_2(argv, match, capsys):
    import re

    code, out, err = _cosim(["modal", "--spacecraft", *argv, "--json"], capsys)
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and re.search(match, err), err


def test_modal_rrd_writes_one_animated_entity_per_mode(tmp_path, capsys, monkeypatch):
    from cosim.cli.main import main
    from cosim.observers.rrd import read_entities

    monkeypatch.setenv("RERUN", "on")
    rrd = tmp_path / "modes.rrd"
    assert main(["modal", "--modes", "3", "--rrd", str(rrd)]) == 0
    assert f"wrote {rrd}" in capsys.readouterr().out
    entities = set(read_entities(rrd))
    assert {f"/modes/mode{k}/beams" for k in (1, 2, 3)} <= entities
    assert "/modes/mode4/beams" not in entities
    assert main(["modal", "--rrd", str(tmp_path)]) == 2   # a folder: one line, exit 2
    assert "is a folder" in capsys.readouterr().err
