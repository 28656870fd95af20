"""The finite check of connected outputs that are not recorded, with those outputs read once per step.

A source stepping every base step without direct feedthrough changes its outputs only when it
steps, so the recorder's check takes the values its transfer read at that version
(:meth:`cosim.core.exchange.Exchange.check_reader`) instead of a second FMI get. The check must
still stop the run at the first non-finite value, naming the same slave, output and time as when
the output is recorded (and read afresh for the row).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from cosim.errors import NonFiniteError
from cosim.system.system import System


def _system(tmp_path: Path, c_fmu: Path, algorithm: str) -> Path:
    text = f"""
[system]
stop_time = 1.0
macro_step = 0.01
algorithm = "{algorithm}"

[components.a]
fmu = "{c_fmu}"
parameters = {{ k = 2.0 }}

[components.b]
fmu = "{c_fmu}"
parameters = {{ k = 3.0, nan_time = 0.3 }}

[[connections]]
from = "a.y"
to = "b.u"

[[connections]]
from = "b.y"
to = "a.u"
"""
    p = tmp_path / f"loop_{algorithm}.toml"
    p.write_text(text)
    return p


def _failure(path: Path, record: list[str]) -> tuple[str, float, int]:
    s = System.from_toml(path)
    s.record = record
    ex = s.build("fmu")
    try:
        with pytest.raises(NonFiniteError) as err:
            ex.run()
        return str(err.value), err.value.time, ex.n
    finally:
        ex.terminate()


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_unrecorded_connected_nan_stops_as_a_recorded_one(tmp_path, c_fmu, algorithm):
    path = _system(tmp_path, c_fmu, algorithm)
    s = System.from_toml(path)
    ex = s.build("fmu")
    try:
        ex.start()
        # the check of b.y (connected, not recorded below) shares the transfer's read
        assert "b" in ex._exchange._shared_by_source
    finally:
        ex.terminate()
    unrecorded = _failure(path, ["a.y"])
    recorded = _failure(path, ["a.y", "b.y"])
    assert "slave 'b': output y is nan at t=0.3 s" in unrecorded[0]
    assert unrecorded == recorded
