"""The live view: a Foxglove WebSocket server, in a process of its own, fed from the log ring.

``--live [HOST:]PORT`` on ``ur-surface run``, ``sim`` (one run) and ``fake-robot``. The server
(``foxglove-sdk``, the ``live`` extra) runs in a process of its own
(:mod:`ur_surface.live.server`) and is bound before anything connects, so a taken port is a
command-line error (exit 2) and not a stopped run. Once the session starts,
:meth:`LiveView.attach` starts a thread that, about :data:`DEFAULT_RATE` times a second, copies
the newest committed row of the log ring (:meth:`ur_surface.log.LogWriter.latest`, as the
status line does) and writes its bytes into a pipe to the server process; that process
publishes it on the topics of :mod:`ur_surface.export.topics` plus ``/desired_path``
(``foxglove.PosesInFrame``: the desired poses of the last
:data:`~ur_surface.live.server.PATH_SECONDS` s, 10 a second). A message is built only for a
topic a client subscribed to; while nobody subscribes, the server only keeps the
``/desired_path`` history. The servo loop does nothing for it: without ``--live`` neither
thread nor process exists; with it the loop's process pays for one row copy and one pipe
write 50 times a second, and the encoding (which holds the interpreter lock of the process
doing it) happens in the other process (``python tools/bench.py --only tick,live.tick``). A
row the server is too slow to take (the pipe is full) is skipped, never waited for.

Messages are stamped with the row's wall-clock time (``host_time``). A row is published once:
when the loop stops committing, the view stops sending. The server offers no capability a
client could use to act on the robot: it only publishes.
"""

from __future__ import annotations

import argparse
import contextlib
import multiprocessing
import os
import sys
import threading
import time
from collections.abc import Sequence
from typing import Any, Protocol, TextIO

import numpy as np

from ur_surface.export import MissingExtraError, require
from ur_surface.live.ring import RowRing
from ur_surface.live.server import STATUS, serve

__all__ = [
    "DEFAULT_ADDRESS", "LiveError", "LiveView", "RowRing", "add_live_argument", "open_live",
]

#: where ``--live`` without a value listens (Foxglove's default connection string)
DEFAULT_ADDRESS = "127.0.0.1:8765"
#: rows published per second
DEFAULT_RATE = 50.0
#: [s] how long the server process may take to start listening, and to finish at close
START_TIMEOUT, CLOSE_TIMEOUT = 30.0, 10.0
#: the largest pipe write the OS makes atomic (POSIX PIPE_BUF): a row and its 4-byte header
ATOMIC_WRITE = 4096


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
    """A Foxglove WebSocket server (in its own process) and the thread that feeds it rows.

    Parameters
    ----------
    host, port : str, int
        Where to listen (port 0: any free port; :attr:`port` says which).
    rate : float
        Rows published per second [Hz].
    name : str
        The server's name shown by Foxglove.
    stream : text stream, optional
        Where :meth:`close` says so if rows could not be published (default: standard error).

    Raises
    ------
    LiveError
        The extra is missing, or the server cannot listen there (one line).
    """

    def __init__(self, host: str = "127.0.0.1", port: int = 8765, *,
                 rate: float = DEFAULT_RATE, name: str = "ur-surface",
                 stream: TextIO | None = None) -> None:
        try:
            require("foxglove", "live", "the live view")
        except MissingExtraError as exc:
            raise LiveError(str(exc)) from None
        mp = multiprocessing.get_context("spawn")
        self._control, control = mp.Pipe()
        rows_in, self._rows = mp.Pipe(duplex=False)
        self._status = mp.Array("q", len(STATUS), lock=False)
        self._process = mp.Process(target=serve, name="ur_surface-live-server", daemon=True,
                                   args=(host, port, name, rate, control, rows_in,
                                         self._status))
        self._process.start()
        control.close()
        rows_in.close()
        self.host = host
        self.port = self._await_port(host, port)
        self._interval = 1.0 / rate
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.offered = 0  #: new rows the feeding thread found (one per wake at most)
        self.skipped = 0  #: rows not written because the server process was behind
        self.error: str | None = None  #: the first error, if any (the server's or the thread's)
        self.cpu_time = 0.0  #: CPU time [s] of the feeding thread (this process)
        self._stream = sys.stderr if stream is None else stream
        self._closed = False

    def _await_port(self, host: str, port: int) -> int:
        """The port the server process listens on; raises :class:`LiveError` if it does not."""
        reply = self._reply(START_TIMEOUT)
        if reply is not None and reply[0] == "port":
            return int(reply[1])
        self._process.join(CLOSE_TIMEOUT)
        if self._process.is_alive():
            self._process.kill()
        why = reply[1] if reply is not None else "the server process did not start"
        raise LiveError(f"--live: cannot serve on {host}:{port}: {why}")

    def _reply(self, timeout: float) -> tuple | None:
        """The server process's next control message, or None (timeout, or it is gone)."""
        try:
            return self._control.recv() if self._control.poll(timeout) else None
        except (EOFError, OSError):
            return None

    @property
    def url(self) -> str:
        """The address a Foxglove client connects to (``ws://HOST:PORT``)."""
        return f"ws://{self.host}:{self.port}"

    @property
    def published(self) -> int:
        """Rows the server process has published so far."""
        return int(self._status[STATUS["published"]])

    @property
    def failed(self) -> int:
        """Rows the server process could not publish."""
        return int(self._status[STATUS["failed"]])

    @property
    def watched(self) -> bool:
        """True while at least one client is subscribed to a channel."""
        return self._status[STATUS["subscriptions"]] > 0

    @property
    def server_cpu_time(self) -> float:
        """CPU time [s] of the server process since the attach (encoding, sending)."""
        return self._status[STATUS["cpu_ns"]] * 1e-9

    def attach(self, source: RowSource) -> LiveView:
        """Start feeding ``source``'s newest rows to the server, from a thread of its own (once)."""
        if self._thread is not None:
            raise RuntimeError("the live view is already attached")
        from ur_surface.log import flat_names

        columns = flat_names(source.columns)
        if 4 + 8 * len(columns) > ATOMIC_WRITE:
            raise LiveError(f"--live: rows of {len(columns)} columns do not fit one pipe write")
        self._control.send(("attach", columns))
        self._thread = threading.Thread(target=self._run, args=(source,),
                                        name="ur_surface-live", daemon=True)
        self._thread.start()
        return self

    def attach_loop(self, loop: Any) -> None:
        """``run_session``'s ``on_start`` hook: publish the servo loop's log ring."""
        self.attach(loop.writer)

    def close(self) -> None:
        """Stop the thread and the server process; idempotent."""
        if self._closed:
            return
        self._closed = True
        self._stop.set()
        if self._thread is None:  # never attached: the server waits for the layout
            with contextlib.suppress(OSError):
                self._control.send(("close",))
        elif self._thread.is_alive():
            self._thread.join()
        self._rows.close()  # end of file: the server publishes what it has and stops
        reply = self._reply(CLOSE_TIMEOUT)
        if reply is not None and reply[0] == "done" and reply[1]:
            self.error = self.error or reply[1]
        self._process.join(CLOSE_TIMEOUT)
        if self._process.is_alive():
            self._process.kill()
        self._control.close()
        if self.error is not None:
            print(f"ur-surface: live view: {self.published} of {self.offered} rows shown; "
                  f"{self.error}", file=self._stream)

    def __enter__(self) -> LiveView:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- the thread ---------------------------------------------------------------------
    def _run(self, source: RowSource) -> None:
        cpu0 = time.thread_time()
        # non-blocking: a write of <= PIPE_BUF bytes is then whole or refused (EAGAIN), never
        # split and never waited for
        os.set_blocking(self._rows.fileno(), False)
        send, stop = self._rows.send_bytes, self._stop
        last_rows = 0
        next_at = time.monotonic()
        try:
            while not stop.is_set():
                # a plain sleep: one system call per period; close() waits at most one period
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
                self.offered += 1
                try:
                    send(row)
                except BlockingIOError:  # the server process is behind: this row is skipped
                    self.skipped += 1
                self.cpu_time = time.thread_time() - cpu0
        except OSError as exc:  # the server process is gone: the run goes on
            self.error = f"the live server stopped: {type(exc).__name__}: {exc}"
        self.cpu_time = time.thread_time() - cpu0
