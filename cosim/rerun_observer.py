"""Rerun recorder: every recorded signal on a ``sim_time`` timeline.

One entity per port (``/<component>/<port>``), each vector element a series,
on the ``sim_time`` timeline in integer nanoseconds. Rows are buffered and sent
in batches with ``send_columns`` (per-row ``log`` calls of hundreds of scalars
cost minutes), the stream is flushed after each batch, and :meth:`finish`
always sends what is buffered and closes the sink, after an error or Ctrl-C
too. ``RERUN=off`` in the environment disables recording.

Extra content (a 3D view, say) plugs in through ``extras``: objects with
``setup(recorder, ex)``, ``rows(times_ns, block)`` and ``views()``.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from components.base import split_element

from .observers import Observer

__all__ = ["RerunRecorder", "rerun_enabled"]


def rerun_enabled() -> bool:
    """False when the environment says ``RERUN=off`` (or 0/false/no)."""
    return os.environ.get("RERUN", "on").strip().lower() not in ("off", "0", "false", "no")


class RerunRecorder(Observer):
    """Records a run into a ``.rrd`` file or streams it to a viewer.

    Parameters
    ----------
    path : path, optional
        ``.rrd`` file sink.
    address : str, optional
        A viewer's gRPC address (``rerun+http://127.0.0.1:9876/proxy``) instead of a file.
    application_id : str
        Rerun application id.
    batch : int
        Rows per ``send_columns`` batch.
    extras : sequence
        Additional content providers (see module docstring).
    """

    def __init__(self, path: str | Path | None = None, address: str | None = None,
                 application_id: str = "hooptruss-cosim", batch: int = 2000,
                 extras: Sequence[Any] = (), recording_name: str | None = None) -> None:
        if (path is None) == (address is None):
            raise ValueError("RerunRecorder: give exactly one of path (.rrd) or address (viewer)")
        self.path = Path(path) if path is not None else None
        self.address = address
        self.application_id = application_id
        self.batch = max(1, int(batch))
        self.extras = list(extras)
        self.recording_name = recording_name
        self.enabled = rerun_enabled()
        self.rec = None
        self._times: list[int] = []
        self._rows: list[np.ndarray] = []
        self._sent = 0  # parts (entities, then extras) of the current batch already sent

    # -------------------------------------------------------------- observer
    def start(self, ex: Any) -> None:
        if not self.enabled:
            return
        import rerun as rr

        self._rr = rr
        self.rec = rr.RecordingStream(self.application_id, send_properties=True)
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.rec.save(str(self.path))
        else:
            self.rec.connect_grpc(self.address)
        if self.recording_name:
            self.rec.send_recording_name(self.recording_name)
        # group columns into entities: component/port
        self._entities: list[tuple[str, np.ndarray, list[str]]] = []
        groups: dict[tuple[str, str], list[tuple[int, str]]] = {}
        order = []
        for i, col in enumerate(ex.columns):
            comp, _, var = col.partition(".")
            port = split_element(var)[0]
            key = (comp, port)
            if key not in groups:
                groups[key] = []
                order.append(key)
            groups[key].append((i, var))
        for comp, port in order:
            items = groups[(comp, port)]
            idx = np.array([i for i, _ in items])
            entity = f"{comp}/{port}"
            names = [v for _, v in items]
            self._entities.append((entity, idx, names))
            self.rec.log(entity, rr.SeriesLines(names=names), static=True)
        for extra in self.extras:
            extra.setup(self, ex)
        self._send_blueprint(ex, [c for c, _ in order])

    def _send_blueprint(self, ex: Any, components: list[str]) -> None:
        import rerun.blueprint as rrb

        seen = []
        for c in components:
            if c not in seen:
                seen.append(c)
        ts = [rrb.TimeSeriesView(origin=f"/{c}", name=c) for c in seen]
        extra_views = [v for e in self.extras for v in e.views()]
        if extra_views:
            layout = rrb.Horizontal(rrb.Vertical(*extra_views), rrb.Grid(*ts), column_shares=[2, 3])
        else:
            layout = rrb.Grid(*ts)
        self.rec.send_blueprint(rrb.Blueprint(layout, collapse_panels=False))

    def record(self, n: int, t: float, row: np.ndarray) -> None:
        if self.rec is None:
            return
        self._times.append(int(round(t * 1e9)))
        self._rows.append(row)
        if len(self._rows) >= self.batch:
            self._send()

    def _send(self) -> None:
        if not self._rows:
            return
        rr = self._rr
        times = np.array(self._times, dtype=np.int64).astype("timedelta64[ns]")
        block = np.vstack(self._rows)
        index = [rr.TimeColumn("sim_time", duration=times)]
        # Resumable: an interruption (Ctrl-C) between two sends leaves the batch and
        # the position of the first part not yet sent, and finish() sends only the
        # rest. Sending the whole batch again duplicated its rows in the recording.
        parts = len(self._entities) + len(self.extras)
        while self._sent < parts:
            k = self._sent
            if k < len(self._entities):
                entity, idx, _ = self._entities[k]
                self.rec.send_columns(entity, indexes=index, columns=rr.Scalars.columns(scalars=block[:, idx]))
            else:
                self.extras[k - len(self._entities)].rows(times, block)
            self._sent = k + 1
        self._times, self._rows, self._sent = [], [], 0
        self.rec.flush()

    def finish(self, ex: Any, error: BaseException | None) -> None:
        if self.rec is None:
            return
        try:
            self._send()
        finally:
            try:
                self.rec.flush()
            finally:
                self.rec.disconnect()
                self.rec = None
