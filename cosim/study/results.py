"""The results of a study: the table of rows, written as they come in, and read back to resume.

Rows are written as they complete (Parquet, CSV on request; rewritten
atomically at most every ``flush_s`` seconds and at the end, Ctrl-C
included), and the Parquet file carries a fingerprint of the system, the
overrides and the metrics, so that resuming a different study into it is
refused (:func:`read_previous`). :class:`Progress` is the terminal line.
"""

from __future__ import annotations

import math
import os
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cosim.errors import one_line
from cosim.study.spec import StudyError

if TYPE_CHECKING:
    import pandas as pd
    import pyarrow as pa

__all__ = ["Results", "read_previous", "Progress"]


def _to_table(rows: list[dict[str, Any]], columns: list[str], fingerprint: str) -> tuple[pd.DataFrame, pa.Table]:
    import pandas as pd
    import pyarrow as pa

    df = pd.DataFrame(rows, columns=columns)
    if len(df):
        df = df.sort_values("index", kind="stable").reset_index(drop=True)
    table = pa.Table.from_pandas(df, preserve_index=False)
    meta = dict(table.schema.metadata or {})
    meta[b"cosim.study"] = fingerprint.encode()
    return df, table.replace_schema_metadata(meta)


class Results:
    """The rows of a study, rewritten atomically to Parquet (and CSV) as they come in.

    Parameters
    ----------
    out : Path, optional
        The Parquet file (its schema metadata ``cosim.study`` holds ``fingerprint``).
    csv : Path, optional
        The CSV file.
    columns : list of str
        The table's columns (:meth:`Study.columns <cosim.study.Study.columns>`).
    fingerprint : str
        :meth:`Study.fingerprint <cosim.study.Study.fingerprint>`.
    rows : list of dict
        The rows so far (those of an earlier run when resuming).
    flush_s : float
        Rewrite the files at most this often while rows come in.
    """

    def __init__(self, out: Path | None, csv: Path | None, columns: list[str], fingerprint: str,
                 rows: list[dict[str, Any]], flush_s: float = 1.0) -> None:
        self.out, self.csv, self.columns, self.fingerprint = out, csv, columns, fingerprint
        self.rows = list(rows)
        self.flush_s = flush_s
        self._last = 0.0
        self._dirty = True

    def add(self, row: dict[str, Any]) -> None:
        """Keep one more row; rewrite the files if the last write is ``flush_s`` old.

        Parameters
        ----------
        row : dict
            A row of :func:`~cosim.study.runs.run_point`.
        """
        self.rows.append(row)
        self._dirty = True
        if time.monotonic() - self._last >= self.flush_s:
            self.flush()

    def frame(self) -> pd.DataFrame:
        """The table of every row, in study order.

        Returns
        -------
        pandas.DataFrame
        """
        return _to_table(self.rows, self.columns, self.fingerprint)[0]

    def flush(self) -> None:
        """Rewrite the files now, atomically (each through a temporary file), if rows came in."""
        if not self._dirty:
            return
        df, table = _to_table(self.rows, self.columns, self.fingerprint)
        if self.out is not None:
            import pyarrow.parquet as pq

            self.out.parent.mkdir(parents=True, exist_ok=True)
            tmp = self.out.with_name(f".{self.out.name}.{os.getpid()}.tmp")
            pq.write_table(table, tmp)
            os.replace(tmp, self.out)
        if self.csv is not None:
            self.csv.parent.mkdir(parents=True, exist_ok=True)
            tmp = self.csv.with_name(f".{self.csv.name}.{os.getpid()}.tmp")
            df.to_csv(tmp, index=False)
            os.replace(tmp, self.csv)
        self._last = time.monotonic()
        self._dirty = False


def read_previous(out: Path, fingerprint: str, ids: set[str]) -> list[dict[str, Any]]:
    """Finished rows (``ok`` and ``failed``) of an earlier run of the same study (``--resume``).

    Parameters
    ----------
    out : Path
        The Parquet file of the earlier run.
    fingerprint : str
        This study's :meth:`Study.fingerprint <cosim.study.Study.fingerprint>`.
    ids : set of str
        The ``run_id`` of every run of this study.

    Returns
    -------
    list of dict
        The rows to keep (``lost`` ones run again).

    Raises
    ------
    StudyError
        The file cannot be read, was written by another study, or holds runs
        that are not in this one.
    """
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(out)
    except Exception as exc:
        raise StudyError(f"--resume: cannot read {out}: {one_line(exc, with_type=True)}") from None
    got = (table.schema.metadata or {}).get(b"cosim.study", b"").decode()
    if got != fingerprint:
        raise StudyError(f"--resume: {out} was written by another study (system, overrides or metrics differ); "
                         "give another --out")
    df = table.to_pandas()
    if "run_id" not in df or "status" not in df:
        raise StudyError(f"--resume: {out} has no run_id/status columns")
    foreign = sorted(set(df["run_id"]) - ids)
    if foreign:
        raise StudyError(f"--resume: {out} holds {len(foreign)} run(s) that are not in this study "
                         f"(first run_id {foreign[0]}); give another --out")
    df = df[df["status"].isin(["ok", "failed"])]
    rows = df.to_dict("records")
    for r in rows:
        r["error"] = None if r.get("error") is None or (isinstance(r["error"], float) and math.isnan(r["error"])) \
            else r["error"]
    return rows


# --------------------------------------------------------------------------- progress
class Progress:
    """One terminal line: done / total, ok, failed, running, elapsed.

    Parameters
    ----------
    total : int
        Number of runs to do.
    stream : file, optional
        Where the line goes (default: stderr).
    enabled : bool, optional
        Show it (default: when ``stream`` is a terminal).
    """

    def __init__(self, total: int, stream: Any = None, enabled: bool | None = None) -> None:
        self.total = total
        self.stream = stream or sys.stderr
        self.enabled = self.stream.isatty() if enabled is None else enabled
        self.t0 = time.monotonic()
        self._last = 0.0

    def update(self, ok: int, failed: int, running: int, force: bool = False) -> None:
        """Redraw the line (at most every 0.2 s unless ``force`` or every run is done).

        Parameters
        ----------
        ok, failed, running : int
            Runs done well, runs failed (or lost), runs under way.
        force : bool
            Redraw even if the last one is recent.
        """
        done = ok + failed
        # the last run is always drawn (a throttled last update left the line at 7/8)
        if not self.enabled or (not force and done < self.total and time.monotonic() - self._last < 0.2):
            return
        self._last = time.monotonic()
        width = 30
        fill = int(width * done / self.total) if self.total else width
        self.stream.write(f"\r[{'#' * fill}{'.' * (width - fill)}] {done}/{self.total} completed "
                          f"({failed} failed), {running} running, {time.monotonic() - self.t0:.0f} s ")
        self.stream.flush()

    def close(self) -> None:
        """End the line (a newline), if shown."""
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()
