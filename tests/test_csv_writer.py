"""The CSV writer's number format: compiled formatting, every double back bit for bit.

* :func:`cosim.observers.base.format_block` (orjson, and the ``repr`` fallback) against every reader we
  care about (Python ``float`` through the :mod:`csv` module, ``numpy.loadtxt``, pandas): a
  hypothesis property over all finite doubles, compared as bit patterns (so -0.0 and subnormals
  count), and the edge values by name;
* the CSV of a real run (the paper system, FMU and in-process masters) read back equals the
  :class:`~cosim.core.execution.RunResult` bit for bit;
* the blocks: a block of ``flush_every`` rows is on disk (and :attr:`saved_until` says so)
  before the next is complete; String columns after the numbers; no orjson or a non-finite value:
  the ``repr`` path, same values.
"""

from __future__ import annotations

import csv
import io
import math
import struct
import sys
from decimal import Decimal
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cosim.observers.base as observers
from cosim.core.description import RunDescription
from cosim.observers.base import CSVWriter, format_block

PAPER = Path(__file__).resolve().parent.parent / "examples" / "paper" / "paper.toml"

EDGES = [0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 2.225073858507201e-308, sys.float_info.min,
         sys.float_info.max, -sys.float_info.max, 1e306, 1e-306, 1e-5, 1e-7, 1e15, 1e16, 1e21, 1e22, 1.0, -3.0,
         2.0**53, 2.0**53 + 2, 123456789012345678.0, 0.1, 1 / 3, math.pi, 9007199254740993.0, 4.35e-6]


def bits(a: np.ndarray) -> np.ndarray:
    """The float64 bit patterns (so -0.0 != 0.0)."""
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def read_python(data: bytes) -> np.ndarray:
    rows = list(csv.reader(io.StringIO(data.decode("utf-8"), newline="")))
    return np.array([[float(x) for x in r] for r in rows], dtype=np.float64)


def read_numpy(data: bytes) -> np.ndarray:
    return np.loadtxt(io.BytesIO(data), delimiter=",", dtype=np.float64, ndmin=2)


def read_pandas(data: bytes) -> np.ndarray:
    pd = pytest.importorskip("pandas")
    df = pd.read_csv(io.BytesIO(data), header=None)
    assert all(str(t) == "float64" for t in df.dtypes), df.dtypes  # integers kept as floats ("1.0")
    return df.to_numpy()


READERS = [read_python, read_numpy, read_pandas]

finite = st.floats(allow_nan=False, allow_infinity=False)
any_bits = st.integers(0, 2**64 - 1).map(lambda b: struct.unpack("<d", struct.pack("<Q", b))[0]).filter(math.isfinite)


@settings(max_examples=300, deadline=None)
@given(values=st.lists(st.one_of(finite, any_bits, st.sampled_from(EDGES)), min_size=1, max_size=40),
       width=st.integers(1, 7), fast=st.booleans())
def test_every_double_reads_back_bit_for_bit(values, width, fast):
    """Any finite double, written by either path, reads back to the same bits in every reader."""
    n = -(-len(values) // width) * width
    block = np.array((values * (n // len(values) + 1))[:n]).reshape(-1, width)
    data = format_block(block, fast=fast)
    assert data.endswith(b"\r\n") and data.count(b"\r\n") == len(block) and b"\n" not in data.replace(b"\r\n", b"")
    for read in READERS:
        np.testing.assert_array_equal(bits(read(data)), bits(block), err_msg=read.__name__)
    for line, row in zip(data.split(b"\r\n"), block):
        texts = line.decode().split(",")
        assert [struct.pack("<d", float(x)) for x in texts] == [struct.pack("<d", v) for v in row]
        assert all(("." in x or "e" in x) for x in texts)  # "1.0", never "1": no reader takes it for an integer
        # the same decimal as Python's repr (shortest round trip, nearest): only its spelling may differ
        assert [Decimal(x) for x in texts] == [Decimal(repr(v)) for v in row.tolist()]


def test_edge_values_by_name_and_the_two_paths_agree():
    block = np.array(EDGES).reshape(1, -1)
    fast, slow = format_block(block), format_block(block, fast=False)
    assert slow == (",".join(map(repr, EDGES)) + "\r\n").encode()  # the fallback is Python's repr
    for read in READERS:
        np.testing.assert_array_equal(bits(read(fast)), bits(block), err_msg=read.__name__)
        np.testing.assert_array_equal(bits(read(slow)), bits(block), err_msg=read.__name__)
    if observers._orjson is not None:
        # where the texts differ it is only the exponent's form
        for a, b in zip(fast.decode().strip().split(","), slow.decode().strip().split(",")):
            assert a == b or (float(a) == float(b) and ("e" in a or "e" in b)), (a, b)


def test_non_finite_values_take_the_repr_path():
    """The master refuses non-finite rows; if one reaches the writer it is written nan / inf."""
    block = np.array([[0.5, np.nan, np.inf, -np.inf, -0.0]])
    data = format_block(block)
    assert data == b"0.5,nan,inf,-inf,-0.0\r\n"
    back = read_python(data)
    assert np.isnan(back[0, 1]) and back[0, 2] == np.inf and back[0, 3] == -np.inf


def test_string_values_after_the_numbers_quoted_as_rfc4180():
    block = np.array([[0.0, 1e-5], [0.001, -0.0]])
    text = [("a,b", 'say "x"'), ("line\r\nbreak", "")]
    data = format_block(block, text)
    rows = list(csv.reader(io.StringIO(data.decode(), newline="")))
    assert [r[2:] for r in rows] == [list(t) for t in text]
    assert [[float(x) for x in r[:2]] for r in rows] == block.tolist()
    assert data.count(b"\r\n") == 3 and data.endswith(b"\r\n")
    with pytest.raises(ValueError, match=r"format_block: 2 rows of numbers but 1 rows of String values"):
        format_block(block, text[:1])
    with pytest.raises(ValueError, match=r"format_block: expected a 2-D block of rows, got shape \(3,\)"):
        format_block(np.zeros(3))


FakeEx = RunDescription("fake", 0.0, 1.0, 1e-3, 1000, 1, "jacobi", ("a.x", "a.v"))


def test_blocks_of_flush_every_rows_are_on_disk_before_the_next(tmp_path):
    path = tmp_path / "b.csv"
    w = CSVWriter(path, flush_every=3)
    w.start(FakeEx)
    assert path.read_bytes() == b"time,a.x,a.v\r\n" and w.saved_until is None
    rows = np.arange(14.0).reshape(7, 2) * 0.1
    for k, r in enumerate(rows):
        w.record(k, k * 1e-3, r)
        on_disk = read_python(path.read_bytes().split(b"\r\n", 1)[1]) if k >= 2 else np.zeros((0, 3))
        assert len(on_disk) == (k + 1) // 3 * 3  # whole blocks only
        assert w.saved_until == (None if k < 2 else on_disk[-1, 0])
    w.finish(FakeEx, None)
    back = read_python(path.read_bytes().split(b"\r\n", 1)[1])
    np.testing.assert_array_equal(bits(back[:, 0]), bits(np.arange(7) * 1e-3))
    np.testing.assert_array_equal(bits(back[:, 1:]), bits(rows))
    assert w.saved_until == 6e-3


def test_without_orjson_the_writer_writes_the_same_doubles(tmp_path, monkeypatch):
    rng = np.random.default_rng(3)
    rows = rng.standard_normal((9, 2)) * 10.0 ** rng.integers(-320, 300, (9, 2))
    files = {}
    for name, mod in (("fast", observers._orjson), ("repr", None)):
        monkeypatch.setattr(observers, "_orjson", mod)
        w = CSVWriter(tmp_path / f"{name}.csv", flush_every=4)
        w.start(FakeEx)
        for k, r in enumerate(rows):
            w.record(k, k * 0.25, r)
        w.finish(FakeEx, None)
        files[name] = read_python((tmp_path / f"{name}.csv").read_bytes().split(b"\r\n", 1)[1])
    np.testing.assert_array_equal(bits(files["fast"]), bits(files["repr"]))
    np.testing.assert_array_equal(bits(files["fast"][:, 1:]), bits(rows))


@pytest.mark.parametrize("master", ["inprocess", "fmu"])
def test_csv_of_a_real_run_reads_back_as_the_run_result_bit_for_bit(tmp_path, master):
    """The paper system (489 columns, zeros, integers, tiny and large values), 60 ms: the file
    read back by every reader equals the RunResult's time and values, bit for bit."""
    from cosim.system.system import System

    s = System.from_toml(PAPER)
    s.stop_time = 0.06
    out = tmp_path / "p.csv"
    with s.build(master, observers=[CSVWriter(out, flush_every=4)]) as ex:
        r = ex.run()
    data = out.read_bytes()
    head, body = data.split(b"\r\n", 1)
    assert next(csv.reader([head.decode()])) == ["time", *r.columns]
    table = np.column_stack([r.time, r.values])
    assert len(table) == 7 and table.shape[1] > 400
    for read in READERS:
        np.testing.assert_array_equal(bits(read(body)), bits(table), err_msg=read.__name__)


def test_orjson_is_installed():
    """A core dependency (pyproject.toml): without it the writer is correct but 5-15x slower."""
    assert observers._orjson is not None, "orjson is missing: pip install -e . (it is in the dependencies)"
