"""Rerun recorder: every recorded signal on a ``sim_time`` timeline.

One entity per port (``/<component>/<port>``), each vector element a series,
on the ``sim_time`` timeline in integer nanoseconds. Rows are buffered and sent
in batches with ``send_columns`` (per-row ``log`` calls of hundreds of scalars
cost minutes). A batch is sent and flushed to the sink when it has ``batch`` rows
or ``flush_seconds`` have passed since the last one, whichever comes first, so a
process that dies (SIGKILL, power cut) loses at most the last batch; every flush
waits at most ``flush_timeout`` seconds (a full disk or a viewer that went away
is an :class:`~cosim.errors.OutputError`, never a hang). :meth:`finish` always
sends what is buffered and closes the sink, after an error or Ctrl-C too.
``RERUN=off`` in the environment disables recording.

The recording describes itself: each port entity carries its unit (in the
series names, ``T_mean[1] (K)``, and as a static ``unit`` property); static
text documents under ``/description`` hold the system file (when the caller
passes its text), the execution settings, every component's parameter values
and a table of the units of every logged signal; recording properties repeat
the settings.

The default blueprint has one time-series view per port, so scales never mix:
ports with more than :data:`MAX_SERIES_IN_VIEW` elements (per-beam, per-node
vectors) stay in the recording but are left out of the views (reach them in the
entity tree).

Extra content (a 3D view, say) plugs in through ``extras``: objects with
``setup(recorder, run)``, ``rows(times_ns, block)`` and ``views()``; an extra
may also have ``layout(recorder, run)`` returning a whole blueprint container
(a layout designed per quantity for a known system), which then replaces the
default one.
"""

from __future__ import annotations

import os
import re
import time
from pathlib import Path
from typing import Any, Protocol, Sequence

import numpy as np

from components.base import split_element

from cosim.errors import OutputError
from cosim.core.description import RunDescription
from cosim.observers.base import Observer

__all__ = ["RerunRecorder", "rerun_enabled", "MAX_SERIES_IN_VIEW", "series_label", "whole_run_axis",
           "abandoned_sinks"]

#: recording streams given up after a sink error (rerun may wait for them for ever at exit)
_ABANDONED: list[Any] = []


def abandoned_sinks() -> bool:
    """Whether a recording sink failed in this process.

    rerun-sdk 0.41 flushes every stream when the interpreter exits and can wait
    for ever for a file writer that died (full disk): a process that sees True
    here should leave with ``os._exit`` once its own files are closed (the
    ``cosim`` command does).
    """
    return bool(_ABANDONED)

#: Ports with more elements than this are logged but not shown in the default views.
MAX_SERIES_IN_VIEW = 12


def whole_run_axis() -> "Any":
    """A time axis showing the whole run (the viewer otherwise follows a short window of the newest data)."""
    import rerun as rr
    import rerun.blueprint as rrb

    inf = rr.TimeRangeBoundary.infinite()
    return rrb.TimeAxis(view_range=rr.TimeRange(start=inf, end=inf))


def series_label(var: str, unit: str) -> str:
    """The name of a series in the viewer: ``var (unit)``, or ``var`` without a unit."""
    return f"{var} ({unit})" if unit else var


def rerun_enabled() -> bool:
    """False when the environment says ``RERUN=off`` (or 0/false/no)."""
    return os.environ.get("RERUN", "on").strip().lower() not in ("off", "0", "false", "no")


class RecordingExtra(Protocol):
    """Extra content of a recording (a 3D view, converted copies of signals), given to :class:`RerunRecorder`.

    ``setup`` is called once the recorder has logged the run's entities (``recorder.rec``
    is the :class:`rerun.RecordingStream`), ``rows`` with every batch of recorded rows
    (times in integer nanoseconds, the rows in ``run.columns`` order), ``views`` for
    the blueprint. An extra may also have ``layout(recorder, run)`` returning a whole
    blueprint container, which then replaces the default one, and ``finish()``, called
    after the last rows: it may log more (say, frames drawn again at a scale known only
    at the end) and returns True when its views changed, so the blueprint is sent again.
    """

    def setup(self, recorder: Any, run: RunDescription) -> None:
        """Log the static content and find the columns it needs."""

    def rows(self, times_ns: np.ndarray, block: np.ndarray) -> None:
        """Log a batch of rows."""

    def views(self) -> list:
        """Its blueprint views."""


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
        The most rows per ``send_columns`` batch.
    flush_seconds : float
        Send and flush a batch at least this often (wall-clock seconds), however few rows it has.
    flush_timeout : float
        The longest a flush may wait for the sink (s) before the run fails with an
        :class:`~cosim.errors.OutputError`.
    extras : sequence
        Additional content providers (see module docstring).
    recording_name : str, optional
        Name shown in the viewer.
    system_text : str, optional
        The system description (e.g. the TOML file's text), stored as a static
        document ``/description/system``.
    system_label : str, optional
        Where ``system_text`` came from (a file name), shown in its title.
    """

    def __init__(self, path: str | Path | None = None, address: str | None = None,
                 application_id: str = "hooptruss-cosim", batch: int = 2000,
                 extras: Sequence["RecordingExtra"] = (), recording_name: str | None = None,
                 system_text: str | None = None, system_label: str | None = None,
                 flush_seconds: float = 2.0, flush_timeout: float = 10.0) -> None:
        if (path is None) == (address is None):
            raise ValueError("RerunRecorder: give exactly one of path (.rrd) or address (viewer)")
        self.path = Path(path) if path is not None else None
        self.address = address
        self.application_id = application_id
        self.batch = max(1, int(batch))
        self.extras = list(extras)
        self.recording_name = recording_name
        self.system_text = system_text
        self.system_label = system_label
        self.enabled = rerun_enabled()
        self.rec = None
        self._times: list[int] = []
        self._rows: list[np.ndarray] = []
        self._sent = 0  # parts (entities, then extras) of the current batch already sent
        self.flush_seconds = float(flush_seconds)
        self.flush_timeout = float(flush_timeout)
        #: time (s) of the last row flushed to the sink (None before the first batch)
        self.saved_until: float | None = None
        #: the sink error, once the recording could not be written
        self.failed: BaseException | None = None

    @property
    def target(self) -> str:
        """The file or viewer address, for messages."""
        return str(self.path) if self.path is not None else f"the viewer at {self.address}"

    def held(self) -> str:
        """What the recording holds after a sink error (for messages)."""
        if self.path is not None:
            return (f"{self.path} is partial: rows up to t={self.saved_until:.9g} s" if self.saved_until is not None
                    else f"{self.path} holds no rows")
        return (f"rows up to t={self.saved_until:.9g} s were sent" if self.saved_until is not None
                else "no rows were sent")

    def _error(self, exc: BaseException) -> OutputError:
        self.failed = exc
        if self.path is not None and self.path.exists():
            from cosim.observers.rrd import cut_torn_tail

            cut_torn_tail(self.path)  # a reader then sees every whole message written before the fault
        out = OutputError(f"cannot write the recording to {self.target}: {_reason(exc)} ({self.held()})")
        code = getattr(exc, "errno", None)
        if code is None:  # rerun's RuntimeError says "(os error 28)"
            m = re.search(r"os error (\d+)", str(exc))
            code = int(m.group(1)) if m else None
        out.errno = code
        return out

    # -------------------------------------------------------------- observer
    def start(self, run: RunDescription) -> None:
        if not self.enabled:
            return
        import rerun as rr

        self._rr = rr
        self.saved_until, self.failed = None, None
        self._last_send = time.monotonic()
        self.rec = rr.RecordingStream(self.application_id, send_properties=True)
        try:
            if self.path is not None:
                self.path.parent.mkdir(parents=True, exist_ok=True)
                self.rec.save(str(self.path))
            else:
                self.rec.connect_grpc(self.address)
            self._start(run)
            self.rec.flush(timeout_sec=self.flush_timeout)
        except (OSError, RuntimeError) as exc:
            self._drop()
            raise self._error(exc) from None

    def _drop(self) -> None:
        """Forget a sink that failed (without waiting for it)."""
        rec, self.rec = self.rec, None
        if rec is not None:
            _ABANDONED.append(rec)  # kept referenced: dropping it would flush (and may wait) now

    def _start(self, run: RunDescription) -> None:
        rr = self._rr
        if self.recording_name:
            self.rec.send_recording_name(self.recording_name)
        # group columns into entities: component/port
        self._entities: list[tuple[str, np.ndarray, list[str]]] = []
        groups: dict[tuple[str, str], list[tuple[int, str]]] = {}
        order = []
        for i, col in enumerate(run.columns):
            comp, _, var = col.partition(".")
            port = split_element(var)[0]
            key = (comp, port)
            if key not in groups:
                groups[key] = []
                order.append(key)
            groups[key].append((i, var))
        #: ``(component, port, entity, size, unit)`` of every logged port, in column order
        self.ports: list[tuple[str, str, str, int, str]] = []
        for comp, port in order:
            items = groups[(comp, port)]
            idx = np.array([i for i, _ in items])
            entity = f"{comp}/{port}"
            names = [v for _, v in items]
            unit = self.unit_of(run, comp, port)
            self._entities.append((entity, idx, names))
            self.ports.append((comp, port, entity, len(names), unit))
            self.rec.log(entity, rr.SeriesLines(names=[series_label(v, unit) for v in names]), static=True)
            self.rec.log(entity, rr.AnyValues(unit=unit or "1", description=self.description_of(run, comp, port)),
                         static=True)
        self._describe(run)
        self._run = run
        for extra in self.extras:
            extra.setup(self, run)
        self._send_blueprint(run)

    # -------------------------------------------------------------- describing
    @staticmethod
    def unit_of(run: RunDescription, comp: str, port: str) -> str:
        """The unit of a port (or scalar variable) of a member, '' when it has none."""
        s = run.members.get(comp)
        if s is None:
            return ""
        if port in s.ports:
            return s.ports[port].unit or ""
        v = s.variables.get(port)
        return (v.unit or "") if v is not None else ""

    @staticmethod
    def description_of(run: RunDescription, comp: str, port: str) -> str:
        """The description of a port (its first scalar's), '' when there is none."""
        s = run.members.get(comp)
        if s is None:
            return ""
        names = s.ports[port].scalars if port in s.ports else [port]
        v = s.variables.get(names[0]) if names else None
        return (v.description or "") if v is not None else ""

    def _describe(self, run: RunDescription) -> None:
        """Static documents under ``/description`` and recording properties: what this run is."""
        rr = self._rr
        settings = {"system": str(run.name), "start_time_s": float(run.start_time),
                    "stop_time_s": float(run.stop_time), "macro_step_s": float(run.macro_step),
                    "algorithm": str(run.algorithm), "record_every": int(run.record_every)}
        lines = [f"# {run.name}: execution", "", "| setting | value |", "|---|---|"]
        lines += [f"| {k} | {v} |" for k, v in settings.items()]
        lines += ["", "| component | slave | steps every |", "|---|---|---|"]
        for n, m in run.members.items():
            lines.append(f"| {n} | {m.kind} | {m.step_multiple} x {run.macro_step:g} s |")
        lines += ["", "| connection from | to |", "|---|---|"]
        for link in run.links:
            lines.append(f"| {link.source}.{_span(link.source_scalars)} | {link.target}.{_span(link.target_scalars)} |")
        self.rec.log("description/execution", rr.TextDocument("\n".join(lines), media_type="text/markdown"),
                     static=True)
        self.rec.send_property("execution", rr.AnyValues(**settings))
        if self.system_text is not None:
            title = f"# system file {self.system_label}" if self.system_label else "# system description"
            body = f"{title}\n\n```toml\n{self.system_text.rstrip()}\n```\n"
            self.rec.log("description/system", rr.TextDocument(body, media_type="text/markdown"), static=True)
        # parameters: every parameter port of every slave, the value set by the system or the default
        lines = ["# parameters", "", "| component | parameter | value | unit | description |", "|---|---|---|---|---|"]
        for n, s in run.members.items():
            given = s.parameters
            props = {}
            for p in s.ports.values():
                if p.causality != "parameter":
                    continue
                if p.name in given:
                    val = given[p.name]
                else:
                    starts = [s.variables[sc].start for sc in p.scalars if sc in s.variables]
                    val = starts[0] if len(starts) == 1 else starts
                text = _short(val)
                props[p.name] = text
                lines.append(f"| {n} | {p.name} | {text} | {p.unit or ''} | "
                             f"{self.description_of(run, n, p.name).replace('|', '/')} |")
            for k, v in given.items():  # structural parameters the slave no longer lists as ports
                if k not in props:
                    props[k] = _short(v)
                    lines.append(f"| {n} | {k} | {props[k]} | | (structural) |")
            if props:
                self.rec.send_property(f"parameters/{n}", rr.AnyValues(**props))
        self.rec.log("description/parameters", rr.TextDocument("\n".join(lines), media_type="text/markdown"),
                     static=True)
        lines = ["# logged signals and their units", "", "| entity | elements | unit | description |",
                 "|---|---|---|---|"]
        for comp, port, entity, size, unit in self.ports:
            lines.append(f"| /{entity} | {size} | {unit or '1'} | "
                         f"{self.description_of(run, comp, port).replace('|', '/')} |")
        self.rec.log("description/units", rr.TextDocument("\n".join(lines), media_type="text/markdown"),
                     static=True)
        self.rec.send_property("units", rr.AnyValues(**{f"{c}.{p}": (u or "1") for c, p, _, _, u in self.ports}))

    # -------------------------------------------------------------- blueprint
    def default_views(self) -> dict[str, list]:
        """One time-series view per port (ports of at most :data:`MAX_SERIES_IN_VIEW` elements), by component."""
        import rerun.blueprint as rrb

        out: dict[str, list] = {}
        for comp, port, entity, size, unit in self.ports:
            if size > MAX_SERIES_IN_VIEW:
                continue
            title = f"{comp}.{port}" + (f" ({unit})" if unit else "")
            out.setdefault(comp, []).append(rrb.TimeSeriesView(
                origin=f"/{entity}", name=title, axis_x=whole_run_axis(),
                plot_legend=rrb.PlotLegend(corner="LeftTop", visible=size > 1)))
        return out

    def description_views(self) -> list:
        """Text views of the ``/description`` documents."""
        import rerun.blueprint as rrb

        docs = (["system"] if self.system_text is not None else []) + ["execution", "parameters", "units"]
        return [rrb.TextDocumentView(origin=f"/description/{d}", name=d) for d in docs]

    def _send_blueprint(self, run: RunDescription) -> None:
        import rerun.blueprint as rrb

        layout = None
        for e in self.extras:
            fn = getattr(e, "layout", None)
            if fn is not None:
                layout = fn(self, run)
                if layout is not None:
                    break
        if layout is None:
            per_comp = self.default_views()
            tabs = [rrb.Grid(*views, name=comp) for comp, views in per_comp.items()]
            tabs.append(rrb.Tabs(*self.description_views(), name="description"))
            main = rrb.Tabs(*tabs) if len(tabs) > 1 else tabs[0]
            extra_views = [v for e in self.extras for v in e.views()]
            layout = rrb.Horizontal(rrb.Vertical(*extra_views), main, column_shares=[2, 3]) if extra_views else main
        # the plots get the room: blueprint and selection panels collapsed, the time panel
        # following the newest data (a recording opens on its end, a live run follows it)
        self.rec.send_blueprint(rrb.Blueprint(
            layout, rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"),
            rrb.TimePanel(state="collapsed", timeline="sim_time", play_state="following")))

    def record(self, n: int, t: float, row: np.ndarray, text: tuple[str, ...] = ()) -> None:
        if self.rec is None:
            return
        self._times.append(int(round(t * 1e9)))
        self._tlast = t  # saved_until is this time itself (t * 1e9 / 1e9 is not always t)
        self._rows.append(row)
        if len(self._rows) >= self.batch or time.monotonic() - self._last_send >= self.flush_seconds:
            try:
                self._send()
            except (OSError, RuntimeError) as exc:
                self._drop()
                raise self._error(exc) from None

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
                extra = self.extras[k - len(self._entities)]
                extra.rows(times, block)
                if getattr(extra, "views_changed", False):  # a live view's title changed (its unit)
                    extra.views_changed = False
                    self._send_blueprint(self._run)
            self._sent = k + 1
        last = self._tlast
        self._times, self._rows, self._sent = [], [], 0
        self.rec.flush(timeout_sec=self.flush_timeout)
        self.saved_until = float(last)
        self._last_send = time.monotonic()

    def finish(self, run: RunDescription | None, error: BaseException | None) -> None:
        if self.rec is None:
            return
        failed: BaseException | None = None
        try:
            self._send()
            redraw = False
            for e in self.extras:  # each extra finishes, whatever another one did
                fn = getattr(e, "finish", None)
                try:
                    redraw = bool(fn()) or redraw if fn is not None else redraw
                except Exception as exc:  # noqa: BLE001 - named below, after the rest is written
                    failed = failed or exc
            if redraw and run is not None:
                self._send_blueprint(run)  # the extras' titles now say what the whole run drew
            self.rec.flush(timeout_sec=self.flush_timeout)
            self.rec.disconnect()
            self.rec = None
        except (OSError, RuntimeError) as exc:
            self._drop()
            raise self._error(exc) from None
        finally:
            if self.rec is not None:  # an interrupt inside: close without waiting
                self._drop()
        if failed is not None:  # the recording is whole; the extra that failed is reported now
            raise failed


def _reason(exc: BaseException) -> str:
    return getattr(exc, "strerror", None) or str(exc)


def _span(scalars: Sequence[str]) -> str:
    """``x[1..3]`` for a run of vector elements, the name for one scalar."""
    if len(scalars) == 1:
        return scalars[0]
    first, last = split_element(scalars[0]), split_element(scalars[-1])
    if first[1] is not None and last[1] is not None and first[0] == last[0]:
        return f"{first[0]}[{first[1]}..{last[1]}]"
    return ",".join(scalars)


def _short(val: Any, limit: int = 120) -> str:
    """A parameter value as text, shortened for the parameter table."""
    if isinstance(val, np.ndarray):
        val = val.tolist()
    text = repr(val) if isinstance(val, str) else str(val)
    return text if len(text) <= limit else text[:limit - 3] + "..."
