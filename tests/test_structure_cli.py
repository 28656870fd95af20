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
    assert sum(ln.startswith("| ") and ln[2].isdigit() for ln in lines) == 6
