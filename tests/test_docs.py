"""Documentation kept current: the port tables (docs/components.md), the README's quick start, links and size, CLI help."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from cosim.cli.main import main
from cosim.cli.portdoc import PORTS_DOC, sync_port_tables

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()


def test_port_tables_in_docs_components_are_current():
    assert PORTS_DOC == ROOT / "docs" / "components.md"
    assert sync_port_tables(PORTS_DOC, write=False), "run `cosim ports --update-docs`"
    assert "#### Thermal\n" in PORTS_DOC.read_text() and "#### Thermal\n" not in README


def test_sync_rewrites_stale_tables_and_refuses_a_file_without_markers(tmp_path):
    doc = tmp_path / "d.md"
    doc.write_text("# x\n<!-- ports:begin -->\nSTALE TABLE\n<!-- ports:end -->\ntail\n")
    assert sync_port_tables(doc) is False              # stale: rewritten
    assert sync_port_tables(doc, write=False) is True  # now current
    text = doc.read_text()
    assert "STALE TABLE" not in text and "#### CoupledMass" in text and text.endswith("<!-- ports:end -->\ntail\n")
    (tmp_path / "n.md").write_text("no markers\n")
    with pytest.raises(ValueError, match="no <!-- ports:begin -->"):
        sync_port_tables(tmp_path / "n.md")


@pytest.mark.parametrize("flag", ["--update-docs", "--update-readme"])
def test_ports_update_option_checks_docs_components(flag, capsys):
    assert main(["ports", flag]) == 0
    assert capsys.readouterr().out == "components.md port tables were current\n".replace(
        "components.md", "docs/components.md")


def test_readme_is_short_has_a_table_of_contents_and_no_history():
    lines = README.splitlines()
    assert len(lines) <= 220, len(lines)
    headings = [l[3:] for l in lines if l.startswith("## ")]
    toc = re.search(r"^## Contents\n\n(.*?)\n\n", README, re.S | re.M).group(1)
    anchors = re.findall(r"\]\(#([^)]+)\)", toc)
    slug = {re.sub(r"[^a-z0-9 -]", "", h.lower()).replace(" ", "-") for h in headings}
    assert anchors and set(anchors) <= slug, set(anchors) - slug
    assert len(anchors) == len(headings) - 1 - ("License" in headings)  # every section but the contents
    for history in (r"\bcommit [0-9a-f]{7}", r"\bbench_issue", r"\bbefore issue", r"\bround \d"):
        assert not re.search(history, README, re.I), history


def test_readme_links_and_figures_exist():
    targets = re.findall(r"\]\(((?:docs|benchmarks|examples)/[^)#]+)", README)
    targets += re.findall(r"`((?:docs|examples)/[\w./-]+\.(?:md|png|toml|ipynb))`", README)
    assert "docs/figures/rerun_paper.png" in targets and "docs/components.md" in targets
    missing = [t for t in targets if not (ROOT / t).exists()]
    assert not missing, missing


def test_readme_says_how_long_each_command_takes_and_how_to_open_the_recording():
    quick = re.search(r"^## Quick start\n(.*?)(?=^## )", README, re.S | re.M).group(1)
    assert "```bash\n.venv/bin/rerun paper.rrd\n```" in quick
    assert re.search(r"\*\*Command 1\*\* takes about", quick) and re.search(r"\*\*Command 2\*\*.*about \d+ minutes", quick)


def test_readme_quick_start_has_exactly_two_commands_and_ci_runs_the_second():
    text = (ROOT / "README.md").read_text()
    block = re.search(r"## Quick start.*?```bash\n(.*?)```", text, re.S).group(1)
    cmds = [l for l in block.splitlines() if l.strip() and not l.strip().startswith("#")]
    assert len(cmds) == 2
    assert "cosim run examples/paper/paper.toml" in cmds[0] and "--rrd" in cmds[0]
    assert "pytest" in cmds[1]
    assert cmds[1].strip() in (ROOT / ".ci" / "run").read_text()


def test_python_dash_m_cosim_is_the_cli():
    p = subprocess.run([sys.executable, "-m", "cosim", "--help"], capture_output=True, text=True)
    assert p.returncode == 0
    for cmd in ("build", "run", "modal", "reproduce", "ports"):
        assert cmd in p.stdout


def test_every_docs_link_and_figure_exists_and_every_recording_has_a_screenshot():
    docs = ROOT / "docs"
    for md in docs.glob("*.md"):
        for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", md.read_text()):
            if "://" in target:
                continue
            assert (md.parent / target).exists(), f"{md.name}: {target}"
    shots = set(re.findall(r"figures/(rerun_\w+\.png)", (docs / "recordings.md").read_text()))
    assert shots == {p.name for p in (docs / "figures").glob("rerun_*.png")}
    assert {"rerun_paper.png", "rerun_thermal_transient.png", "rerun_orbit_eclipse.png", "rerun_slew.png",
            "rerun_modes.png"} <= shots
