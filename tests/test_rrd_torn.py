"""A recording stays readable after any fault: a full disk mid-run, a writer killed mid-message.

The disk is "filled" with a file-size limit (``RLIMIT_FSIZE``, SIGXFSZ ignored so that a write
past it fails with EFBIG as a full disk fails with ENOSPC) in the ``cosim run`` child. The
recorder cuts its file back to the last whole message when the sink fails; the reader
(:mod:`cosim.observers.rrd`) skips a torn tail of a file nobody cut (a killed process).
"""

from __future__ import annotations

import os
import re
import resource
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cosim.observers.rrd import cut_torn_tail, read_scalars, whole_length

pytest.importorskip("rerun")

ROOT = Path(__file__).resolve().parent.parent
TIMEOUT = 240


def _run(tmp: Path, limit: int | None, *extra: str) -> subprocess.CompletedProcess:
    def pre() -> None:
        if limit is not None:
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
            resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return subprocess.run([sys.executable, "-m", "cosim", "run", str(ROOT / "examples" / "oscillator.toml"),
                           "--master", "inprocess", "--quiet", "--rrd", str(tmp / "o.rrd"), *extra],
                          cwd=tmp, preexec_fn=pre, capture_output=True, text=True, timeout=TIMEOUT,
                          env={**os.environ, "PYTHONPATH": str(ROOT), "RERUN": "on"})


@pytest.mark.filterwarnings("ignore:RRD file has no footer")  # cut before its footer: read by a whole-file scan
def test_a_full_disk_leaves_a_recording_the_rerun_sdk_reads(tmp_path):
    p = _run(tmp_path, 400_000, "--csv", str(tmp_path / "o.csv"))
    assert p.returncode != 0
    m = re.search(r"o\.rrd (?:is partial: rows up to t=([0-9.]+) s|holds no rows)", p.stderr)
    assert m, p.stderr
    rrd = tmp_path / "o.rrd"
    assert whole_length(rrd) == rrd.stat().st_size  # cut back to its last whole message
    from rerun.chunk import RrdReader

    chunks = list(RrdReader(str(rrd)).stream().to_chunks())  # Rerun's own reader, no skipping
    assert chunks
    series = read_scalars(rrd)
    assert m.group(1) is not None and {"mass1/x", "mass2/x"} <= set(series)
    for t, x in series.values():  # every series holds at least the rows the message promises
        assert t[-1] / 1e9 >= float(m.group(1)) - 1e-9
        assert np.all(np.isfinite(x)) and np.all(np.diff(t) > 0)


@pytest.fixture(scope="module")
def whole_recording(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("rrd")
    p = _run(tmp, None, "--stop-time", "2")
    assert p.returncode == 0, p.stderr
    return tmp / "o.rrd"


def test_the_reader_skips_a_torn_tail(whole_recording, tmp_path):
    data = whole_recording.read_bytes()
    assert whole_length(whole_recording) == len(data)
    full = read_scalars(whole_recording)["mass1/x"]
    torn = tmp_path / "torn.rrd"
    torn.write_bytes(data[: len(data) * 2 // 3])  # a writer killed in the middle of a message
    keep = whole_length(torn)
    assert keep is not None and keep < torn.stat().st_size
    t, x = read_scalars(torn)["mass1/x"]
    assert 0 < len(t) <= len(full[0])
    assert np.array_equal(x, full[1][: len(t)])  # what was written is read back unchanged
    assert cut_torn_tail(torn) and torn.stat().st_size == keep
    assert not cut_torn_tail(torn)  # whole now


def test_whole_length_leaves_other_files_alone(tmp_path):
    other = tmp_path / "x.rrd"
    other.write_bytes(b"not a recording at all")
    assert whole_length(other) is None and not cut_torn_tail(other)
    assert other.read_bytes() == b"not a recording at all"
