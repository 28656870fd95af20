"""Reading recordings back (for tests and post-processing)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["read_scalars", "read_entities"]


def read_entities(path: str | Path) -> dict[str, list]:
    """Every chunk of a ``.rrd`` file as pyarrow record batches, by entity path."""
    from rerun.chunk import RrdReader

    out: dict[str, list] = {}
    for c in RrdReader(str(path)).stream().to_chunks():
        out.setdefault(c.entity_path, []).append(c.to_record_batch())
    return out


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
