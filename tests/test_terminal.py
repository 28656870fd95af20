"""What a person at a terminal sees from ``cosim run``: the progress bar and one line per FMU build.

The CLI is run under a pseudo-terminal (its stdout and stderr a pty), as in a shell; with
stderr captured by a pipe (scripts, the other tests) neither the bar nor the build lines
appear.
"""

from __future__ import annotations

import io
import logging
import os
import pty
import subprocess
import sys
from pathlib import Path

import pytest

from cosim.cli.terminal import announce_builds

ROOT = Path(__file__).resolve().parent.parent

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="pseudo-terminals are POSIX")


def run_in_pty(args: list[str], cwd: Path, **env: str) -> tuple[int, str]:
    """Run ``python -m cosim ARGS`` with a pty as its terminal; exit status and everything it printed."""
    master, slave = pty.openpty()
    p = subprocess.Popen([sys.executable, "-m", "cosim", *args], cwd=cwd, stdin=slave, stdout=slave, stderr=slave,
                         env={**os.environ, "PYTHONPATH": str(ROOT), **env})
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 4096)
        except OSError:  # EIO: the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    return p.wait(), b"".join(chunks).decode(errors="replace")


def test_cosim_run_shows_a_progress_bar_on_a_terminal(tmp_path):
    rc, out = run_in_pty(["run", str(ROOT / "examples" / "oscillator.toml"), "--master", "inprocess",
                          "--stop-time", "1", "--csv", str(tmp_path / "o.csv")], tmp_path)
    assert rc == 0, out
    frames = [f for f in out.split("\r") if f.startswith("[")]
    assert frames, out
    assert frames[-1].startswith("[" + "#" * 30 + "] 100.0%  t=1/1 s"), frames[-1]
    assert "building" not in out  # in process: no FMU is built


def test_a_first_run_announces_each_fmu_build_once_and_a_cached_run_says_nothing(tmp_path):
    cache = tmp_path / "cache"
    args = ["run", str(ROOT / "examples" / "oscillator.toml"), "--stop-time", "0.1", "--csv", str(tmp_path / "o.csv")]
    rc, out = run_in_pty(args, tmp_path, COSIM_FMU_CACHE=str(cache))
    assert rc == 0, out
    lines = [line for line in out.replace("\r", "\n").splitlines() if "building" in line]
    # two members of one model with the same structural parameters share one FMU
    assert lines == [f"cosim: building CoupledMass.fmu into the FMU cache {cache} (once for this code) ..."], lines
    rc, out = run_in_pty(args, tmp_path, COSIM_FMU_CACHE=str(cache))
    assert rc == 0 and "building" not in out, out


def test_build_lines_only_on_a_terminal_unless_forced():
    log = logging.getLogger("cosim.slaves.cache")
    pipe = io.StringIO()
    assert announce_builds(pipe) is False
    log.info("building X.fmu ...")
    assert pipe.getvalue() == ""
    try:
        assert announce_builds(pipe, force=True) is True
        announce_builds(pipe, force=True)  # again: replaces the handler, one line per build still
        log.info("building %s.fmu ...", "X")
        assert pipe.getvalue() == "cosim: building X.fmu ...\n"
    finally:
        announce_builds(io.StringIO())  # not a terminal: removes the handler
    log.info("building Y.fmu ...")
    assert "Y.fmu" not in pipe.getvalue()
