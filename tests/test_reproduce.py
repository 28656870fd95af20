"""`cosim reproduce`: JSON keys, the markdown report as a function of the JSON, committed report current."""

from __future__ import annotations

import json

import pytest

from cosim.cli.main import main as cosim_main
from hooptruss.reproduce import SECTIONS
from hooptruss.reproduce.driver import DEFAULT_JSON, DEFAULT_REPORT, render_markdown, run_sections


@pytest.fixture(scope="module")
def fast_results():
    return run_sections(["modal", "vibration"], echo=False)


def test_sections_have_their_keys(fast_results):
    m = fast_results["modal"]
    assert len(m["frequencies_hz"]) == 6 and m["frequencies_hz"] == sorted(m["frequencies_hz"])
    assert set(m) >= {"frequencies_hz", "paper_hz", "relative_error", "mass_kg"}
    v = fast_results["vibration"]
    assert set(v["nodes"]) == {"5", "9", "25"}
    assert set(v) >= {"nodes", "nodes_steel", "paper", "alpha_T_matching_paper_node9_z", "transient"}


def test_markdown_holds_the_json_numbers(fast_results):
    md = render_markdown(fast_results)
    for f in fast_results["modal"]["frequencies_hz"]:
        assert f"{f:.4f}" in md
    for node in ("5", "9", "25"):
        for x in fast_results["vibration"]["nodes"][node]["displacement_m"]:
            assert f"{x:+.3g}" in md
    assert render_markdown(json.loads(json.dumps(fast_results))) == md  # a pure function of the JSON


def test_vibration_physics(fast_results):
    v = fast_results["vibration"]
    steel = v["nodes_steel"]["9"]["displacement_m"]
    table4 = v["nodes"]["9"]["displacement_m"]
    for a, b in zip(steel, table4):  # linear in alpha_T
        assert a == pytest.approx(b * 1.2e-5 / 1e-8, rel=1e-9)
    # the paper: deformation dominates the vibration it excites
    assert all(r < 0.2 for r in v["transient"]["vibration_to_deformation_ratio"].values())
    # the paper's -0.3 m needs an expansion coefficient far beyond steel's
    assert v["alpha_T_matching_paper_node9_z"] > 10 * 1.2e-5


def test_unknown_section_is_one_line(capsys):
    assert cosim_main(["reproduce", "--only", "modal", "nope"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("cosim: error: unknown section(s) ['nope']; sections are: modal, thermal") and "\n" not in err


def test_committed_report_is_rendered_from_committed_json():
    """docs/reproduction.md is exactly what its JSON renders to (regenerate with `cosim reproduce`)."""
    assert DEFAULT_JSON.exists() and DEFAULT_REPORT.exists(), "run `cosim reproduce` and commit docs/reproduction.*"
    results = json.loads(DEFAULT_JSON.read_text())
    assert set(results) - {"_meta"} == set(SECTIONS)
    from hooptruss.figures import FIGURES
    from hooptruss.reproduce.driver import committed_figures

    figures = committed_figures()
    assert sum(len(v) for v in figures.values()) == len(FIGURES)  # every paper figure is there
    assert DEFAULT_REPORT.read_text() == render_markdown(results, figures)
    for paths in figures.values():
        for p in paths:
            assert f"]({p})" in DEFAULT_REPORT.read_text()   # and embedded


@pytest.mark.slow
def test_full_reproduce_writes_every_section(tmp_path, capsys):
    js, md = tmp_path / "r.json", tmp_path / "r.md"
    assert cosim_main(["reproduce", "--json", str(js), "--report", str(md)]) == 0
    results = json.loads(js.read_text())
    assert set(results) - {"_meta"} == set(SECTIONS)
    assert md.read_text() == render_markdown(results)
