"""The non-blocking per-tick log writer: ring, writer thread, journal, ``.npz`` on close."""

from __future__ import annotations

import atexit
import contextlib
import datetime as _dt
import json
import os
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ur_surface.log.columns import TICK_COLUMNS, Column, journal_dtype, package_versions
from ur_surface.log.journal import _npy_header, _write_json, _write_npz

__all__ = ["LogWriter"]


class LogWriter:
    """Non-blocking per-tick log writer (see :mod:`ur_surface.log`).

    Parameters: ``stem`` path without suffix (``logs/run1`` -> ``logs/run1.npz``), the column
    list, the resolved config as YAML text, ``meta`` (JSON-able), the ring size [rows] and the
    writer thread's flush interval [s]. :meth:`start` opens the journal and starts the thread.
    """

    def __init__(
        self,
        stem: str | Path,
        columns: Sequence[Column] = TICK_COLUMNS,
        *,
        config_yaml: str = "",
        meta: dict[str, Any] | None = None,
        ring_rows: int = 16384,
        flush_interval: float = 0.2,
    ) -> None:
        self.columns = tuple(columns)
        self.stem = Path(stem)
        self.path = self.stem.with_suffix(".npz")
        self.journal_path = Path(f"{self.stem}.journal.npy")
        self.sidecar_path = Path(f"{self.stem}.journal.json")
        self._dtype = journal_dtype(self.columns)
        width = len(self._dtype.names)
        self._slices: dict[str, slice | int] = {}
        i = 0
        for name, w, _ in self.columns:
            self._slices[name] = i if w == 1 else slice(i, i + w)
            i += w
        self.row = np.full(width, np.nan)  #: staging row the loop fills each tick
        self._ring = np.full((ring_rows, width), np.nan)
        self._n_ring = ring_rows
        # commit's copy as one memoryview slice assignment (a memcpy; about two thirds of
        # numpy's ``ring[k] = row``): the ring flat, the row, the row width
        self._ring_flat = memoryview(self._ring.reshape(-1))
        self._row_mv = memoryview(self.row)
        self._width = width
        self._head = 0  # rows committed (written by the loop's thread only)
        self._tail = 0  # rows written to the journal (writer thread only)
        self.dropped = 0  #: rows lost because the ring was full
        self.config_yaml = config_yaml
        self.versions = package_versions()
        self.meta: dict[str, Any] = dict(meta or {})
        self._flush_interval = flush_interval
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._file: Any = None
        self._io_lock = threading.Lock()
        self.error: BaseException | None = None  #: set when the journal could not be written
        self._closed = False

    # --- set-up ---------------------------------------------------------------------------
    def index(self, name: str) -> int:
        """Index of a scalar column in :attr:`row`."""
        where = self._slices[name]
        if not isinstance(where, int):
            raise KeyError(f"{name} is a vector column; use view()")
        return where

    def where(self, name: str) -> int | slice:
        """Index (scalar) or slice (vector) of a column in :attr:`row` and in a ring row."""
        return self._slices[name]

    def view(self, name: str) -> np.ndarray:
        """A view of :attr:`row` for a column: (k,) for vectors, (1,) for scalars."""
        where = self._slices[name]
        return self.row[where : where + 1] if isinstance(where, int) else self.row[where]

    def start(self) -> LogWriter:
        """Create the journal and its sidecar and start the writer thread."""
        self.stem.parent.mkdir(parents=True, exist_ok=True)
        self.meta.setdefault("started_utc", _dt.datetime.now(_dt.UTC).isoformat())
        self.meta["columns"] = [list(c) for c in self.columns]
        self._write_sidecar()
        self._file = open(self.journal_path, "w+b")  # noqa: SIM115 -- closed in close()
        self._file.write(_npy_header(self._dtype, 0))
        self._file.flush()
        self._thread = threading.Thread(target=self._run, name="ur_surface-log", daemon=True)
        self._thread.start()
        atexit.register(self._flush_at_exit)
        return self

    # --- hot path -------------------------------------------------------------------------
    def commit(self) -> bool:
        """Copy the staging row into the ring; False (row counted as dropped) if it is full."""
        head = self._head
        if head - self._tail >= self._n_ring:
            self.dropped += 1
            return False
        i = (head % self._n_ring) * self._width
        self._ring_flat[i : i + self._width] = self._row_mv
        self._head = head + 1
        return True

    @property
    def rows(self) -> int:
        """Rows committed so far."""
        return self._head

    def first(self) -> np.ndarray | None:
        """A copy of the first committed row while the ring still holds it, else None.

        For a status display (the run's start); None when nothing is committed yet or the row
        was overwritten.
        """
        if self._head == 0 or self._head > self._n_ring:
            return None
        return self._ring[0].copy()

    def latest(self) -> np.ndarray | None:
        """A copy of the newest committed row (for a status display), or None."""
        head = self._head
        if head == 0:
            return None
        return self._ring[(head - 1) % self._n_ring].copy()

    # --- writer thread --------------------------------------------------------------------
    def _run(self) -> None:
        while not self._stop.wait(self._flush_interval):
            self.flush()

    def flush(self) -> None:
        """Append committed rows to the journal and rewrite its row count (writer side)."""
        with self._io_lock:
            if self._file is None or self.error is not None:
                return
            head = self._head
            tail = self._tail
            if head == tail:
                return
            try:
                n = self._n_ring
                a = tail % n
                end = a + (head - tail)
                if end <= n:
                    self._file.write(memoryview(self._ring[a:end]))
                else:
                    self._file.write(memoryview(self._ring[a:]))
                    self._file.write(memoryview(self._ring[: end - n]))
                self._file.flush()
                self._file.seek(0)
                self._file.write(_npy_header(self._dtype, head))
                self._file.flush()
                self._file.seek(0, os.SEEK_END)
            except OSError as exc:
                self.error = exc
                return
            self._tail = head

    def _flush_at_exit(self) -> None:
        # the interpreter is exiting without close(): save the rows still in the ring
        with contextlib.suppress(Exception):
            self.flush()

    def _write_sidecar(self) -> None:
        _write_json(
            self.sidecar_path,
            {"config": self.config_yaml, "versions": self.versions, "meta": self.meta},
        )

    # --- closing --------------------------------------------------------------------------
    def close(self, meta: dict[str, Any] | None = None) -> Path:
        """Stop the thread, flush everything, write ``<stem>.npz``; idempotent. Returns its path.

        If the ``.npz`` cannot be written the journal stays (``load_log`` reads it) and the
        journal's path is returned.
        """
        if meta:
            self.meta.update(meta)
        if self._closed:
            return self.path if self.path.exists() else self.journal_path
        if self._thread is None:  # never started: still leave a log of what was committed
            self.start()
        self._closed = True
        atexit.unregister(self._flush_at_exit)
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        self.flush()
        self.meta["rows"] = self._tail
        self.meta["dropped_rows"] = self.dropped
        self.meta["closed_utc"] = _dt.datetime.now(_dt.UTC).isoformat()
        if self.error is not None:
            self.meta["log_error"] = repr(self.error)
        with contextlib.suppress(OSError):
            self._write_sidecar()
        if self._file is not None:
            self._file.close()
            self._file = None
        try:
            tmp = self.stem.with_suffix(".npz.tmp")
            _write_npz(tmp, self.journal_path, self.columns, {
                "config": np.array(self.config_yaml),
                "versions": np.array(json.dumps(self.versions)),
                "meta": np.array(json.dumps(self.meta, default=str)),
            })
            os.replace(tmp, self.path)
        except (OSError, ValueError) as exc:
            self.error = self.error or exc
            return self.journal_path
        for p in (self.journal_path, self.sidecar_path):
            with contextlib.suppress(OSError):
                p.unlink()
        return self.path

    def __enter__(self) -> LogWriter:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()
