"""Reading recordings back (for tests and post-processing), torn ones included.

A ``.rrd`` file (Rerun 0.2x-0.4x) is a 12-byte header (``RRF2``, version, options) and
messages, each a little-endian ``u64`` kind and ``u64`` payload length followed by the
payload; a finished recording ends with an end-of-stream message (kind 0) and a footer. A
recording whose writer died (a full disk, a killed process) ends in a message cut short,
which Rerun's reader refuses whole ("Message payload ... exceeds file size").
:func:`whole_length` finds where the last whole message ends, :func:`cut_torn_tail` cuts
the file back to it (the recorder does so when its sink fails), and :func:`read_entities`
reads only the whole messages of a torn file, so whatever was written before the fault is
always readable.
"""

from __future__ import annotations

import os
import struct
import tempfile
import warnings
from pathlib import Path

import numpy as np

__all__ = ["read_scalars", "read_entities", "whole_length", "cut_torn_tail"]

_HEADER = 12
_MAGIC = b"RRF2"
_KINDS = (0, 1, 2, 3)  # end of stream, store info, Arrow message, blueprint activation


def whole_length(path: str | Path) -> int | None:
    """Bytes of the header and of the whole messages at the start of ``path``.

    Returns the file's own length when it ends with its end-of-stream message or with a
    whole message, less when its last message is torn, and ``None`` when it is not a
    recording this module can frame (another magic, shorter than a header).
    """
    with open(path, "rb") as f:
        size = os.fstat(f.fileno()).st_size
        head = f.read(_HEADER)
        if len(head) < _HEADER or head[:4] != _MAGIC:
            return None
        pos = _HEADER
        while pos < size:
            f.seek(pos)
            frame = f.read(16)
            if len(frame) < 16:
                return pos
            kind, length = struct.unpack("<QQ", frame)
            if kind not in _KINDS or pos + 16 + length > size:
                return pos
            pos += 16 + length
            if kind == 0:  # end of stream: the footer follows, the file is whole
                return size
        return pos


def cut_torn_tail(path: str | Path) -> bool:
    """Truncate ``path`` to its whole messages (:func:`whole_length`); True if it was cut."""
    try:
        keep = whole_length(path)
        if keep is None or keep >= os.path.getsize(path):
            return False
        os.truncate(path, keep)
        return True
    except OSError:
        return False


def read_entities(path: str | Path) -> dict[str, list]:
    """Every chunk of a ``.rrd`` file as pyarrow record batches, by entity path.

    A torn tail (the last message cut short) is skipped: the whole messages before it are read.
    """
    from rerun.chunk import RrdReader

    keep = whole_length(path)
    torn = keep is not None and keep < os.path.getsize(path)
    tmp = None
    try:
        if torn:
            fd, tmp = tempfile.mkstemp(suffix=".rrd")
            with os.fdopen(fd, "wb") as out_f, open(path, "rb") as in_f:
                out_f.write(in_f.read(keep))
        out: dict[str, list] = {}
        with warnings.catch_warnings():  # a recording cut before its footer is read by a whole-file scan
            warnings.filterwarnings("ignore", message=".*no footer.*")
            for c in RrdReader(str(tmp or path)).stream().to_chunks():
                out.setdefault(c.entity_path, []).append(c.to_record_batch())
        return out
    finally:
        if tmp is not None:
            os.unlink(tmp)


def read_scalars(path: str | Path, timeline: str = "sim_time") -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Scalar time series of a recording.

    Returns
    -------
    dict
        ``entity -> (times_ns (n,), values (n, k))``, rows sorted by time.
    """
    out: dict[str, tuple[list, list]] = {}
    for entity, batches in read_entities(path).items():
        for b in batches:
            names = b.schema.names
            if timeline not in names or "Scalars:scalars" not in names:
                continue
            t = b.column(timeline).cast("int64").to_numpy()
            v = b.column("Scalars:scalars").to_pylist()
            ts, vs = out.setdefault(entity.lstrip("/"), ([], []))
            ts.extend(t.tolist())
            vs.extend(v)
    result = {}
    for e, (ts, vs) in out.items():
        t = np.array(ts, dtype=np.int64)
        v = np.array(vs, dtype=float)
        order = np.argsort(t, kind="stable")
        result[e] = (t[order], v[order])
    return result
