"""Documentation kept current: README port tables, quick-start commands, CLI help."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

from cosim.cli.portdoc import sync_readme

ROOT = Path(__file__).resolve().parent.parent


def test_readme_port_tables_are_current():
    assert sync_readme(ROOT / "README.md", write=False), "run `cosim ports --update-readme`"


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
