"""The framed-pipe protocol of the worker processes (cosim.util.pipes): exact messages, clear EOF."""

from __future__ import annotations

import os
import struct

import numpy as np
import pytest

from cosim.util.pipes import HEADER, recv, send, start_worker

pytestmark = pytest.mark.skipif(os.name != "posix", reason="inherited pipe descriptors")

_ECHO = ("import sys\n"
         "from cosim.util.pipes import recv, send\n"
         "r, w = int(sys.argv[1]), int(sys.argv[2])\n"
         "while True:\n"
         "    try:\n"
         "        msg = recv(r)\n"
         "    except EOFError:\n"
         "        break\n"
         "    send(w, (sys.argv[3], msg))\n")


def test_the_header_is_eight_bytes():
    assert HEADER.size == 8


def test_messages_round_trip_in_order_small_and_larger_than_a_pipe_buffer():
    r, w = os.pipe()
    try:
        send(w, ("step", 1.5))
        assert recv(r) == ("step", 1.5)
    finally:
        os.close(r)
        os.close(w)
    worker = start_worker(_ECHO, "tag")
    try:
        big = np.arange(400_000, dtype=float)  # 3.2 MB: many reads and writes
        for msg in ("a", {"x": [1, 2]}, big, None):
            send(worker.wfd, msg)
            tag, back = recv(worker.rfd)
            assert tag == "tag"
            if isinstance(msg, np.ndarray):
                np.testing.assert_array_equal(back, msg)
            else:
                assert back == msg
    finally:
        os.close(worker.wfd)
        assert worker.proc.wait(timeout=30) == 0   # the worker's EOF
        os.close(worker.rfd)


def test_a_closed_pipe_is_an_eof_error_between_and_inside_messages():
    r, w = os.pipe()
    os.close(w)
    with pytest.raises(EOFError, match=r"closed by the other end \(0 of 8 bytes read\)"):
        recv(r)
    os.close(r)
    r, w = os.pipe()
    os.write(w, struct.pack("<Q", 100) + b"abc")   # a writer that died inside a message
    os.close(w)
    with pytest.raises(EOFError, match=r"\(3 of 100 bytes read\)"):
        recv(r)
    os.close(r)


def test_writing_to_a_closed_reader_is_a_broken_pipe():
    r, w = os.pipe()
    os.close(r)
    with pytest.raises(BrokenPipeError):
        send(w, "x")
    os.close(w)
