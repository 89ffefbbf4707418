"""The live view: a Foxglove WebSocket server fed from the log ring by its own thread.

``--live [HOST:]PORT`` on ``ur-surface run``, ``sim`` (one run) and ``fake-robot``. The server
(``foxglove-sdk``, the ``live`` extra) is bound before anything connects, so a taken port is a
command-line error (exit 2) and not a stopped run. Once the session starts,
:meth:`LiveView.attach` starts a thread that, about :data:`DEFAULT_RATE` times a second, copies
the newest committed row of the log ring (:meth:`ur_surface.log.LogWriter.latest`, as the
status line does) and publishes it on the topics of :mod:`ur_surface.export.topics` plus
``/desired_path`` (``foxglove.PosesInFrame``: the desired poses of the last
:data:`PATH_SECONDS` s, 10 a second). A message is built only for a topic a client subscribed
to; while no client subscribes to anything (the server tells the view, see
:class:`_Subscriptions`) the thread only keeps the ``/desired_path`` history, encodes nothing
and sends nothing. The servo loop does nothing for it: without ``--live`` no thread exists;
with it the tick pays only for sharing the interpreter with this thread, which wakes
:data:`DEFAULT_RATE` times a second and holds the interpreter lock for one short burst each
time (foxglove-sdk encodes and queues a message with the lock held; the sending is done by
its own threads) (``python tools/bench.py --only tick,live.tick``).

Messages are stamped with the row's wall-clock time (``host_time``). A row is published once:
when the loop stops committing, the view stops sending. The server offers no capability a
client could use to act on the robot: it only publishes.
"""

from __future__ import annotations

import argparse
import math
import sys
import threading
import time
from collections import deque
from collections.abc import Sequence
from typing import Any, Protocol, TextIO

import numpy as np

from ur_surface.export import MissingExtraError, require
from ur_surface.export.topics import BASE_FRAME, RowLayout, TickPublisher

__all__ = [
    "DEFAULT_ADDRESS", "LiveError", "LiveView", "RowRing", "add_live_argument", "open_live",
]

#: where ``--live`` without a value listens (Foxglove's default connection string)
DEFAULT_ADDRESS = "127.0.0.1:8765"
#: rows published per second
DEFAULT_RATE = 50.0
#: seconds of desired poses in ``/desired_path``
PATH_SECONDS = 5.0
#: one desired pose kept in ``/desired_path`` per this many published rows (10 Hz at 50 Hz)
PATH_EVERY = 5


class LiveError(Exception):
    """The live view cannot start (bad address, port taken, extra missing): one line."""


class RowSource(Protocol):
    """What the live view reads: a ring of flat rows (:class:`ur_surface.log.LogWriter`)."""

    columns: Sequence[tuple[str, int, str]]

    @property
    def rows(self) -> int: ...

    def latest(self) -> np.ndarray | None: ...


def parse_address(text: str) -> tuple[str, int]:
    """``HOST:PORT`` or ``PORT`` (host 127.0.0.1) -> (host, port); raises :class:`LiveError`."""
    host, sep, port_text = text.rpartition(":")
    if not sep:
        host = "127.0.0.1"
    host = host.strip("[]") or "127.0.0.1"
    try:
        port = int(port_text)
    except ValueError:
        raise LiveError(f"--live: expected [HOST:]PORT, got {text!r}") from None
    if not 0 <= port <= 65535:
        raise LiveError(f"--live: port {port} is not in 0..65535")
    return host, port


def add_live_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--live [[HOST:]PORT]`` to a command's parser."""
    parser.add_argument(
        "--live", nargs="?", const=DEFAULT_ADDRESS, default=None, metavar="[HOST:]PORT",
        help=f"serve a live view to Foxglove (WebSocket) on this address (default "
        f"{DEFAULT_ADDRESS}; port 0: a free port, printed) about {DEFAULT_RATE:g} times a "
        "second; needs the live extra",
    )


def open_live(address: str | None, prog: str, stream: TextIO = sys.stderr) -> LiveView | None:
    """The live view a command line asks for (None when ``--live`` was not given).

    Binds the server now and prints its address. Raises :class:`LiveError`.
    """
    if address is None:
        return None
    host, port = parse_address(address)
    view = LiveView(host, port, name=f"ur-surface {prog}")
    print(f"ur-surface {prog}: live view at {view.url} (Foxglove: Open connection > "
          "Foxglove WebSocket)", file=stream, flush=True)
    return view


class LiveView:
    """A Foxglove WebSocket server and the thread that feeds it from a :class:`RowSource`.

    Parameters
    ----------
    host, port : str, int
        Where to listen (port 0: any free port; :attr:`port` says which).
    rate : float
        Rows published per second [Hz].
    name : str
        The server's name shown by Foxglove.
    stream : text stream
        Where :meth:`close` says so if rows could not be published.
    """

    def __init__(self, host: str = "127.0.0.1", port: int = 8765, *,
                 rate: float = DEFAULT_RATE, name: str = "ur-surface",
                 stream: TextIO = sys.stderr) -> None:
        try:
            foxglove = require("foxglove", "live", "the live view")
        except MissingExtraError as exc:
            raise LiveError(str(exc)) from None
        self._foxglove = foxglove
        self._context = foxglove.Context()
        self._subscriptions = _Subscriptions()
        try:
            self._server = foxglove.start_server(name=name, host=host, port=port,
                                                 context=self._context,
                                                 server_listener=self._subscriptions)
        except RuntimeError as exc:
            raise LiveError(f"--live: cannot serve on {host}:{port}: {exc}") from None
        self.host = host
        self.port = int(self._server.port)
        self._interval = 1.0 / rate
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.published = 0  #: rows published so far
        self.failed = 0  #: rows that could not be published
        self.error: BaseException | None = None  #: the first error of the thread, if any
        self.cpu_time = 0.0  #: CPU time [s] the thread has used (its own, not the server's)
        self._stream = stream

    @property
    def url(self) -> str:
        """The address a Foxglove client connects to (``ws://HOST:PORT``)."""
        return f"ws://{self.host}:{self.port}"

    def attach(self, source: RowSource) -> LiveView:
        """Start publishing ``source``'s newest rows from a thread of its own (once)."""
        if self._thread is not None:
            raise RuntimeError("the live view is already attached")
        from ur_surface.log import flat_names

        layout = RowLayout(flat_names(source.columns))
        self._thread = threading.Thread(target=self._run, args=(source, layout),
                                        name="ur_surface-live", daemon=True)
        self._thread.start()
        return self

    def attach_loop(self, loop: Any) -> None:
        """``run_session``'s ``on_start`` hook: publish the servo loop's log ring."""
        self.attach(loop.writer)

    def close(self) -> None:
        """Stop the thread and the server; idempotent."""
        self._stop.set()
        if self._thread is not None and self._thread.is_alive():
            self._thread.join()
        if self._server is not None:
            self._server.stop()
            self._server = None
            if self.error is not None:
                print(f"ur-surface: live view: {self.failed} rows not shown: "
                      f"{type(self.error).__name__}: {self.error}", file=self._stream)

    def __enter__(self) -> LiveView:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- the thread ---------------------------------------------------------------------
    def _run(self, source: RowSource, layout: RowLayout) -> None:
        cpu0 = time.thread_time()
        try:
            feed = _Feed(layout, self._context, self._foxglove, self._interval)
            last_rows = 0
            next_at = time.monotonic()
            stop, subscriptions = self._stop, self._subscriptions
            while not stop.is_set():
                # a plain sleep: one system call per period (Event.wait with a timeout takes
                # several, and this thread wakes 50 times a second); close() waits at most
                # one period for it
                delay = next_at - time.monotonic()
                if delay > 0.0:
                    time.sleep(delay)
                next_at = max(next_at + self._interval, time.monotonic())
                rows = source.rows
                if rows == last_rows or stop.is_set():
                    continue
                row = source.latest()
                if row is None:
                    continue
                last_rows = rows
                try:
                    feed.publish(row, watched=subscriptions.active)
                    self.published += 1
                except Exception as exc:  # a row it cannot show: counted, the view goes on
                    self.failed += 1
                    self.error = self.error or exc
                self.cpu_time = time.thread_time() - cpu0
            feed.close()
        except Exception as exc:  # never take the run down: the view stops, the run goes on
            self.error = exc
        self.cpu_time = time.thread_time() - cpu0


class _Subscriptions:
    """The server's listener: how many (client, channel) subscriptions there are.

    Called by foxglove-sdk's threads (with the interpreter lock) when a client subscribes,
    unsubscribes or disconnects; :attr:`active` tells the live thread whether anybody watches.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._count = 0

    @property
    def active(self) -> bool:
        """True while at least one client is subscribed to a channel."""
        return self._count > 0

    def on_subscribe(self, client: Any, channel: Any) -> None:
        """A client subscribed to a channel."""
        with self._lock:
            self._count += 1

    def on_unsubscribe(self, client: Any, channel: Any) -> None:
        """A client unsubscribed from a channel, disconnected, or the channel was closed."""
        with self._lock:
            self._count = max(0, self._count - 1)


class RowRing:
    """A small single-writer ring of flat rows whose newest row another thread reads.

    For a process without a servo-loop log (``ur-surface fake-robot``): the writer fills
    :attr:`row` and calls :meth:`commit` (a copy into the next slot, no allocation, no lock);
    the live view reads :meth:`latest`. Same layout as :class:`ur_surface.log.LogWriter` rows.
    """

    def __init__(self, columns: Sequence[tuple[str, int, str]], slots: int = 64) -> None:
        self.columns = tuple(columns)
        width = sum(w for _, w, _ in self.columns)
        self._where: dict[str, int | slice] = {}
        i = 0
        for name, w, _ in self.columns:
            self._where[name] = i if w == 1 else slice(i, i + w)
            i += w
        self.row = np.full(width, np.nan)  #: staging row, filled in place by the writer
        self._ring = np.full((slots, width), np.nan)
        self._n = slots
        self._head = 0

    def where(self, name: str) -> int | slice:
        """Index (scalar) or slice (vector) of a column in :attr:`row`."""
        return self._where[name]

    def commit(self) -> None:
        """Copy :attr:`row` into the next slot (writer side)."""
        self._ring[self._head % self._n] = self.row
        self._head += 1

    @property
    def rows(self) -> int:
        """Rows committed so far."""
        return self._head

    def latest(self) -> np.ndarray | None:
        """A copy of the newest committed row, or None before the first (reader side)."""
        head = self._head
        return None if head == 0 else self._ring[(head - 1) % self._n].copy()


class _Feed:
    """The live topics: the export topics plus ``/desired_path``."""

    def __init__(self, layout: RowLayout, context: Any, foxglove: Any, interval: float):
        from foxglove.channels import PosesInFrameChannel

        self._m = foxglove.messages
        self.publisher = TickPublisher(layout, context, only_subscribed=True)
        self._i_host = layout.scalar("host_time")
        self._desired = layout.vector("desired_pose_base", 6)
        self._path: deque = deque(maxlen=max(2, round(PATH_SECONDS / (PATH_EVERY * interval))))
        self._count = -1
        self._path_channel = (PosesInFrameChannel("/desired_path", context=context)
                              if self._desired is not None else None)

    def publish(self, row: np.ndarray, watched: bool = True) -> None:
        """Publish one row (``watched``: some client subscribed; else only keep the path)."""
        host = row[self._i_host] if self._i_host is not None else math.nan
        t_ns = round(float(host) * 1e9) if math.isfinite(host) else time.time_ns()
        if watched:
            self.publisher.publish(row, t_ns)
        if self._path_channel is None:
            return
        self._count += 1
        if self._count % PATH_EVERY == 0:
            pose = self.publisher.pose(row[self._desired].tolist())
            if pose is not None:
                self._path.append(pose)
        if not (watched and self._path and self._path_channel.has_sinks()):
            return
        m = self._m
        stamp = m.Timestamp(t_ns // 1_000_000_000, t_ns % 1_000_000_000)
        self._path_channel.log(
            m.PosesInFrame(timestamp=stamp, frame_id=BASE_FRAME, poses=list(self._path)),
            log_time=t_ns)

    def close(self) -> None:
        self.publisher.close()
        if self._path_channel is not None:
            self._path_channel.close()
