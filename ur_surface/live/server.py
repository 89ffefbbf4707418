"""The live view's server process: the Foxglove WebSocket server and everything it encodes.

:class:`ur_surface.live.LiveView` starts :func:`serve` in a process of its own (``spawn``), so
that encoding and sending, which hold the interpreter lock of the process doing them, never
hold the servo loop's. The two talk over two pipes and share four counters:

- ``control`` (duplex): the server sends ``("port", port)`` once it listens, or
  ``("error", text)`` if it cannot; the view sends ``("attach", columns)`` with the row layout
  (or ``("close",)`` when it closes without having attached); at the end the server sends
  ``("done", error text or None)``;
- ``rows`` (view -> server): one message per row, the row's float64 bytes; the server drains
  what is waiting and publishes the newest. End of file (the view closed it, or its process
  died) ends the server;
- ``status`` (shared ``int64`` array, :data:`STATUS`): rows published, rows that failed, the
  number of (client, channel) subscriptions, the server process's CPU time [ns].

The server ignores SIGINT: Ctrl-C is the session's to handle; the view then closes the pipe.
"""

from __future__ import annotations

import contextlib
import math
import signal
import threading
import time
from collections import deque
from typing import Any

import numpy as np

#: the counters of the shared ``status`` array, by index
STATUS = {"published": 0, "failed": 1, "subscriptions": 2, "cpu_ns": 3}
#: seconds of desired poses in ``/desired_path``
PATH_SECONDS = 5.0
#: one desired pose kept in ``/desired_path`` per this many published rows (10 Hz at 50 Hz)
PATH_EVERY = 5


def serve(host: str, port: int, name: str, rate: float, control: Any, rows: Any,
          status: Any) -> None:
    """The server process's main: listen, then publish every row received until end of file.

    Parameters
    ----------
    host, port, name : str, int, str
        Where to listen (port 0: a free port) and the name Foxglove shows.
    rate : float
        Rows per second the view sends [Hz] (the ``/desired_path`` history's length).
    control, rows : multiprocessing.connection.Connection
        The two pipes of the module docstring.
    status : multiprocessing.Array
        The shared counters (:data:`STATUS`).
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    import foxglove

    from ur_surface.export.topics import RowLayout

    context = foxglove.Context()
    try:
        server = foxglove.start_server(name=name, host=host, port=port, context=context,
                                       server_listener=_Subscriptions(status))
    except RuntimeError as exc:
        control.send(("error", str(exc)))
        return
    control.send(("port", int(server.port)))
    error: str | None = None
    try:
        message = control.recv() if control.poll(None) else None
        if message is not None and message[0] == "attach":
            layout = RowLayout(message[1])
            feed = _Feed(layout, context, foxglove, 1.0 / rate)
            error = _publish_rows(feed, rows, status, layout.width, time.process_time_ns())
            feed.close()
    except (EOFError, OSError):
        pass  # the view went away: nothing more to publish
    finally:
        server.stop()
        with contextlib.suppress(OSError):
            control.send(("done", error))


def _publish_rows(feed: _Feed, rows: Any, status: Any, width: int, cpu0_ns: int) -> str | None:
    """Publish the newest waiting row until end of file; the first error's text, or None.

    ``status``'s CPU time counts from ``cpu0_ns`` (the attach: start-up and imports excluded).
    """
    i_published, i_failed = STATUS["published"], STATUS["failed"]
    i_cpu, i_watch = STATUS["cpu_ns"], STATUS["subscriptions"]
    error: str | None = None
    while True:
        try:
            data = rows.recv_bytes()
            while rows.poll():  # only the newest matters to a live view
                data = rows.recv_bytes()
        except EOFError:
            return error
        row = np.frombuffer(data, dtype=np.float64, count=width)
        try:
            feed.publish(row, watched=status[i_watch] > 0)
            status[i_published] += 1
        except Exception as exc:  # a row it cannot show: counted, the view goes on
            status[i_failed] += 1
            error = error or f"a row could not be shown: {type(exc).__name__}: {exc}"
        status[i_cpu] = time.process_time_ns() - cpu0_ns


class _Subscriptions:
    """The server's listener: counts (client, channel) subscriptions into ``status``.

    Called by foxglove-sdk's threads when a client subscribes, unsubscribes or disconnects.
    """

    def __init__(self, status: Any) -> None:
        self._lock = threading.Lock()
        self._status = status
        self._i = STATUS["subscriptions"]

    def on_subscribe(self, client: Any, channel: Any) -> None:
        """A client subscribed to a channel."""
        with self._lock:
            self._status[self._i] += 1

    def on_unsubscribe(self, client: Any, channel: Any) -> None:
        """A client unsubscribed from a channel, disconnected, or the channel was closed."""
        with self._lock:
            self._status[self._i] = max(0, self._status[self._i] - 1)


class _Feed:
    """The live topics: the export topics plus ``/desired_path``."""

    def __init__(self, layout: Any, context: Any, foxglove: Any, interval: float):
        from foxglove.channels import PosesInFrameChannel

        from ur_surface.export.topics import BASE_FRAME, TickPublisher

        self._m = foxglove.messages
        self._base_frame = BASE_FRAME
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
            m.PosesInFrame(timestamp=stamp, frame_id=self._base_frame, poses=list(self._path)),
            log_time=t_ns)

    def close(self) -> None:
        self.publisher.close()
        if self._path_channel is not None:
            self._path_channel.close()
