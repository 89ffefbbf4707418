"""Teach by hand: the current TCP pose as a config line, and a path recorded in freedrive.

:class:`TeachSession` connects ur_rtde's control interface (its script is uploaded, as ``run``
does), sets the config's TCP (``robot.tcp_offset_flange``) so that the controller reports the
pose of *that* TCP with its own calibrated kinematics, and reads poses over RTDE:

- :meth:`TeachSession.pose` -> the TCP pose (6,) [m, rad rotvec], base frame;
- :meth:`TeachSession.record` (the RTDE watchdog armed: if the process dies, the program and
  teach mode end) -> rows ``t, x, y, z, rx, ry, rz`` in the **start tool frame**
  (the first pose's TCP frame: ``p_rel = R0^T (p - p0)``, ``R_rel = R0^T R``), the frame
  ``task.path.csv.frame: start_tool`` reads, while the arm is in teach mode (freedrive: moved by
  hand), one row per controller package at ``rate`` [Hz], until the caller stops it.

On every way out: teach mode ended, the control script stopped, both interfaces closed.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable
from typing import TextIO

import numpy as np
from scipy.spatial.transform import Rotation

from ur_surface.drivers.base import ConnectionLostError, DriverError
from ur_surface.drivers.rtde_messages import (
    Captured,
    captured_fd2,
    connect_failure,
    probe_ports,
)

CSV_HEADER = "t,x,y,z,rx,ry,rz"
#: [Hz] the RTDE watchdog armed while recording (kicked every 20 ms at most)
WATCHDOG_FREQUENCY = 10.0


def yaml_line(pose_base: np.ndarray, tcp_offset_flange) -> str:
    """``task.start_pose_base: [...]`` with the TCP it was taken with, as a YAML line."""
    values = ", ".join(f"{v:.6f}" for v in np.asarray(pose_base) + 0.0)
    tcp = ", ".join(f"{v:g}" for v in tcp_offset_flange)
    return f"task.start_pose_base: [{values}]  # taken with robot.tcp_offset_flange [{tcp}]"


def relative_row(t: float, pose_base: np.ndarray, p0: np.ndarray, R0: Rotation) -> list[float]:
    """One CSV row: time [s] and the pose in the start tool frame (see the module docstring)."""
    p_rel = R0.inv().apply(pose_base[:3] - p0)
    r_rel = (R0.inv() * Rotation.from_rotvec(pose_base[3:])).as_rotvec()
    return [t, *p_rel.tolist(), *r_rel.tolist()]


class TeachSession:
    """A connection for teaching (see the module docstring); a context manager."""

    def __init__(self, host: str, frequency: float, tcp_offset_flange) -> None:
        import rtde_control
        import rtde_receive

        self.host = host
        self._control = self._receive = None
        self._teaching = False
        failed = probe_ports(host)
        if failed:
            raise ConnectionLostError(connect_failure(host, ConnectionError(failed[0]),
                                                      Captured()))
        with captured_fd2() as captured:
            try:
                self._control = rtde_control.RTDEControlInterface(host, frequency)
                self._receive = rtde_receive.RTDEReceiveInterface(
                    host, frequency, ["timestamp", "actual_TCP_pose"])
                error = None
            except RuntimeError as exc:
                error = exc
        if error is not None:
            self.close()
            raise ConnectionLostError(connect_failure(host, error, captured))
        t_end = time.monotonic() + 2.0
        while self._receive.getTimestamp() <= 0.0 and time.monotonic() < t_end:
            time.sleep(0.001)
        if not self._control.setTcp(list(map(float, tcp_offset_flange))):
            self.close()
            raise DriverError(f"setTcp was refused by the robot at {host}")
        self._settle()

    def _settle(self, packages: int = 3) -> None:
        """Wait for a few packages: the pose read next is at the new TCP."""
        r = self._receive
        for _ in range(packages):
            ts = r.getTimestamp()
            t_end = time.monotonic() + 0.5
            while r.getTimestamp() == ts and time.monotonic() < t_end:
                time.sleep(0.0005)

    def __enter__(self) -> TeachSession:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def pose(self) -> np.ndarray:
        """The TCP pose (6,) [m, rad rotvec], base frame, at the config's TCP."""
        if not self._receive.isConnected():
            raise ConnectionLostError(f"lost the RTDE connection to {self.host}")
        return np.array(self._receive.getActualTCPPose())

    def record(self, out: TextIO, rate: float = 50.0, keep_going: Callable[[], bool] = lambda: True,
               on_start: Callable[[np.ndarray], None] | None = None) -> int:
        """Teach mode on, then write CSV rows to ``out``; returns the number of rows.

        Rows at ``rate`` [Hz], flushed each, while ``keep_going()``. Ctrl-C ends it too.
        """
        c = self._control
        # the robot-side watchdog: if this process dies, the program stops and with it teach
        # mode (the arm does not stay in freedrive with nobody recording)
        if not (c.setWatchdog(WATCHDOG_FREQUENCY) and c.teachMode()):
            raise DriverError(f"teachMode was refused by the robot at {self.host}")
        self._teaching = True
        r = self._receive
        out.write(CSV_HEADER + "\n")
        start = self.pose()
        p0, R0 = start[:3].copy(), Rotation.from_rotvec(start[3:])
        if on_start is not None:
            on_start(start)
        t0, last, rows = r.getTimestamp(), -1.0, 0
        period = 1.0 / rate
        with contextlib.suppress(KeyboardInterrupt):
            while keep_going():
                ts = r.getTimestamp()
                if ts != last and (rows == 0 or ts - last >= period - 1e-6):
                    if not r.isConnected():
                        raise ConnectionLostError(f"lost the RTDE connection to {self.host}")
                    last = ts
                    row = relative_row(ts - t0, self.pose(), p0, R0)
                    out.write(",".join(f"{v:.6f}" for v in row) + "\n")
                    out.flush()
                    rows += 1
                c.kickWatchdog()
                time.sleep(min(0.2 * period, 0.02))
        return rows

    def close(self) -> None:
        """End teach mode, stop the script, close (each step tried; never raises)."""
        with captured_fd2():
            c = self._control
            if c is not None:
                for step in ((c.endTeachMode,) if self._teaching else ()) + (c.stopScript,):
                    with contextlib.suppress(Exception):
                        if c.isProgramRunning():
                            step()
            self._receive = None
            self._control = None
