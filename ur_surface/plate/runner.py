"""The plate runner: streams the motion through a driver and records the true normal."""

from __future__ import annotations

import contextlib
import enum
import math
import signal
import time
from collections.abc import Callable
from typing import Protocol

import numpy as np

from ur_surface.drivers.base import ConnectionLostError, Driver, DriverError, RobotState
from ur_surface.faults import describe
from ur_surface.plate.config import PlateMotionConfig
from ur_surface.plate.motion import PlateMotion
from ur_surface.safety import CommandLimiter, LimitsConfig, check_robot_status

__all__ = [
    "PLATE_LOG_COLUMNS",
    "PLATE_ROW_WIDTH",
    "STALE_TIMEOUT",
    "PlateRunner",
    "PlateStatus",
    "RowSink",
]


class PlateStatus(enum.Enum):
    """Outcome of one :meth:`PlateRunner.step` (and of a whole run)."""

    RUNNING = "running"  #: target sent, motion continues
    FINISHED = "finished"  #: motion complete, plate back at its start pose
    FAULT = "fault"  #: robot refused a command / safety stop / bad state: stopped
    CONNECTION_LOST = "connection_lost"  #: link gone: stopped (watchdog on the robot side)
    INTERRUPTED = "interrupted"  #: SIGINT / SIGTERM: stopped
    STOPPED = "stopped"  #: ended early by the caller (:meth:`PlateRunner.stop`): stopped


#: Columns of a plate log (``ur_surface.log`` format: (name, width, kind)), one row per tick.
PLATE_LOG_COLUMNS: tuple[tuple[str, int, str], ...] = (
    ("t", 1, "f"),  # controller timestamp [s] (RobotState.timestamp)
    ("host_time", 1, "f"),  # host wall clock time.time() [s] at the read (aligns two logs)
    ("motion_time", 1, "f"),  # time into the plate motion [s]
    ("angle", 1, "f"),  # commanded theta [rad]
    ("normal_true", 3, "f"),  # true plate normal of the measured pose, base frame [-]
    ("normal_command", 3, "f"),  # plate normal of the commanded pose, base frame [-]
    ("tcp_pose_base", 6, "f"),  # measured plate robot TCP pose [m, rad rotvec], base
    ("command_pose_base", 6, "f"),  # servoL target sent [m, rad rotvec], base (NaN: none)
    ("status", 1, "i"),  # PlateStatus code (index in PlateStatus)
)

#: Width of one flattened plate-log row.
PLATE_ROW_WIDTH = sum(w for _, w, _ in PLATE_LOG_COLUMNS)

_STATUS_CODE = {s: i for i, s in enumerate(PlateStatus)}

#: A controller timestamp that does not advance for this long [s] is a fault.
STALE_TIMEOUT = 0.1


class RowSink(Protocol):
    """Where the runner writes its rows: :class:`ur_surface.log.LogWriter` fits."""

    row: np.ndarray  #: (PLATE_ROW_WIDTH,) staging row, filled in place

    def commit(self) -> bool:
        """Commit the staged row; False if the log could not take it."""
        ...


class PlateRunner:
    """Streams the plate motion through a :class:`Driver` and records the true normal.

    ``log`` (a :class:`ur_surface.log.LogWriter` opened with :data:`PLATE_LOG_COLUMNS`, or any
    :class:`RowSink`) gets one row per tick: the runner fills ``log.row`` in place and calls
    ``log.commit()`` (no allocation, no I/O on the tick). The runner never resumes after a
    fault: once :attr:`status` is not RUNNING, :meth:`step` only returns it.

    Safety: every tick checks the state (finite, no safety stop, program running, controller
    clock advancing) and servoL's return value; with ``limits`` (the config's ``limits:``
    section, as the follower's loop uses it) every target also goes through
    :class:`ur_surface.safety.CommandLimiter`: step clamp (``max_tcp_speed``,
    ``max_tcp_angular_speed``), workspace box (in the plate robot's base frame), deviation from
    the measured pose and tilt from the start tool z-axis. On any fault the arm is stopped
    (``driver.stop()``) within the same tick and never restarted.
    """

    def __init__(
        self,
        driver: Driver,
        cfg: PlateMotionConfig,
        log: RowSink | None = None,
        clock: Callable[[], float] = time.time,
        limits: LimitsConfig | None = None,
    ) -> None:
        self.driver = driver
        self.cfg = cfg
        self.log = log
        if log is not None and np.shape(log.row) != (PLATE_ROW_WIDTH,):
            raise ValueError(f"plate log row must have {PLATE_ROW_WIDTH} columns")
        self.clock = clock
        self.period = driver.servo.period
        self.state = RobotState()
        self.motion: PlateMotion | None = None
        self.status = PlateStatus.RUNNING
        self.message = ""
        self.tick = 0
        self._target = np.zeros(6)  # the motion law's pose of this tick
        self.limiter = CommandLimiter(limits, self.period) if limits is not None else None
        self._command = np.zeros(6)  # the target after the limiter
        self._sent = self._target  # what servoL got this tick (logged)
        self._normal = np.zeros(3)  # of the commanded pose
        self._normal_true = np.zeros(3)  # of the measured pose
        self._theta = 0.0  # commanded plate angle of this tick [rad]
        self._stop_requested: PlateStatus | None = None
        self._last_timestamp = -math.inf
        self._stale_ticks = 0
        #: ticks without a new controller timestamp before it is a fault (0.1 s)
        self._stale_ticks_max = max(2, round(STALE_TIMEOUT / self.period))
        self.signal_received: int | None = None  #: SIGINT/SIGTERM number if one stopped run()

    # set-up --------------------------------------------------------------------------------
    def start(self) -> PlateMotion:
        """Read the robot's current pose and fix the motion to start from it.

        Raises :class:`DriverError` (read failed) or ValueError (non-finite pose);
        :meth:`step` calls it on the first tick and turns both into a stop.
        """
        self.driver.read_state(self.state)
        self.motion = PlateMotion(self.cfg, self.state.tcp_pose_base)
        self.tick = 0
        return self.motion

    @property
    def n_ticks(self) -> int:
        """Number of ticks of the whole motion (the last one commands the start pose again)."""
        return math.ceil(self.cfg.duration / self.period - 1e-9) + 1

    def stop(self, message: str = "stopped by the caller") -> PlateStatus:
        """End the motion now (e.g. the follower's run ended first) and stop the arm.

        Records a final row with status STOPPED; never resumes. A runner already stopped keeps
        its status (returned).
        """
        if self.status is not PlateStatus.RUNNING:
            return self.status
        return self._halt(PlateStatus.STOPPED, message)

    def request_interrupt(self) -> None:
        """Ask the runner to stop at the next tick (signal-handler safe: only sets a flag)."""
        self._stop_requested = PlateStatus.INTERRUPTED

    # one tick ------------------------------------------------------------------------------
    def step(self) -> PlateStatus:
        """One control period: read, check, command the pose of this tick, record.

        Does not wait for the period; the caller paces (hardware) or advances the world
        (lock-step simulation) between calls.
        """
        if self.status is not PlateStatus.RUNNING:
            return self.status
        if self.motion is None:
            halted = self._start_or_halt()
            if halted is not None:
                return halted
        if self._stop_requested is not None:
            return self._halt(self._stop_requested, "interrupted by signal")
        host_time, halted = self._read_or_halt()
        if halted is not None:
            return halted
        motion_time = min(self.tick * self.period, self.cfg.duration)
        halted = self._command_or_halt(motion_time, host_time)
        if halted is not None:
            return halted
        self.tick += 1
        done = self.tick >= self.n_ticks
        status = PlateStatus.FINISHED if done else PlateStatus.RUNNING
        self._record(host_time, motion_time, status)
        if done:
            self.status = PlateStatus.FINISHED
            self.message = "plate motion finished"
            with contextlib.suppress(Exception):
                self.driver.servo_stop()
        return status

    def _start_or_halt(self) -> PlateStatus | None:
        """First tick: fix the motion at the current pose; a stop status if that fails."""
        try:
            self.start()
        except ConnectionLostError as exc:
            return self._halt(PlateStatus.CONNECTION_LOST, f"connection lost: {exc}")
        except DriverError as exc:
            return self._halt(PlateStatus.FAULT, f"driver error: {exc}")
        except ValueError as exc:
            return self._halt(PlateStatus.FAULT, f"bad start pose from the robot: {exc}")
        if self.limiter is not None:
            code = self.limiter.reset(self.state.tcp_pose_base)
            if code:
                return self._halt(PlateStatus.FAULT, f"start pose: {describe(code)}")
        return None

    def _read_or_halt(self) -> tuple[float, PlateStatus | None]:
        """Read the state and check it: ``(host_time, None)``, or a stop status if unfit."""
        try:
            self.driver.read_state(self.state)
        except ConnectionLostError as exc:
            return math.nan, self._halt(PlateStatus.CONNECTION_LOST, f"connection lost: {exc}")
        except DriverError as exc:
            return math.nan, self._halt(PlateStatus.FAULT, f"driver error: {exc}")
        host_time = self.clock()
        fault = _state_fault(self.state)
        if fault:
            return host_time, self._halt(PlateStatus.FAULT, fault, host_time)
        if self.state.timestamp > self._last_timestamp:
            self._last_timestamp = self.state.timestamp
            self._stale_ticks = 0
        else:
            self._stale_ticks += 1
            if self._stale_ticks >= self._stale_ticks_max:
                return host_time, self._halt(
                    PlateStatus.FAULT, "controller timestamp stopped advancing "
                    f"for {self._stale_ticks} ticks", host_time)
        return host_time, None

    def _command_or_halt(self, motion_time: float, host_time: float) -> PlateStatus | None:
        """Send this tick's pose (through the limiter, if any); a stop status if that fails."""
        motion = self.motion
        self._theta = theta = motion.angle(motion_time)
        motion.pose_at_angle(theta, out=self._target)
        motion.normal_at_angle(theta, out=self._normal)
        command = self._target
        if self.limiter is not None:
            code = self.limiter.limit(self._target, self.state.tcp_pose_base, self._command)
            if code:
                return self._halt(PlateStatus.FAULT, describe(code), host_time)
            command = self._command
        self._sent = command
        try:
            accepted = self.driver.servo_l(command)
        except ConnectionLostError as exc:
            return self._halt(PlateStatus.CONNECTION_LOST, f"connection lost: {exc}", host_time)
        except DriverError as exc:
            return self._halt(PlateStatus.FAULT, f"driver error: {exc}", host_time)
        if not accepted:
            return self._halt(PlateStatus.FAULT, "servoL refused by the controller", host_time)
        self.driver.kick_watchdog()
        return None

    def _record(self, host_time: float, motion_time: float, status: PlateStatus) -> None:
        if self.log is None:
            return
        row = self.log.row
        row[0] = self.state.timestamp
        row[1] = host_time
        row[2] = motion_time
        row[3] = self._theta
        self.motion.normal_of_pose(self.state.tcp_pose_base, out=self._normal_true)
        row[4:7] = self._normal_true
        row[7:10] = self._normal
        row[10:16] = self.state.tcp_pose_base
        row[16:22] = self._sent
        row[22] = _STATUS_CODE[status]
        self.log.commit()

    def _halt(
        self, status: PlateStatus, message: str, host_time: float | None = None
    ) -> PlateStatus:
        """Stop the arm now; never resume. Records a final row with the fault status."""
        self.driver.stop()  # servoStop + stopScript, never raises
        self.status = status
        self.message = message
        if self.log is not None and self.motion is not None:
            self._target[:] = math.nan  # nothing was sent on this tick
            self._sent = self._target
            self._normal[:] = math.nan
            self._theta = math.nan
            t = self.tick * self.period
            self._record(self.clock() if host_time is None else host_time, t, status)
        return status

    # free-running (hardware) ---------------------------------------------------------------
    def run(self, on_tick: Callable[[PlateRunner], None] | None = None) -> PlateStatus:
        """Paced loop at the robot's rate until finished or stopped; returns the final status.

        Installs SIGINT/SIGTERM handlers for the duration (restored after). ``on_tick`` (e.g. a
        status line) is called after every tick; keep it cheap.
        """
        received: list[int] = []

        def handler(signum: int, _frame: object) -> None:
            received.append(signum)
            self.request_interrupt()

        previous = {}
        for sig in (signal.SIGINT, signal.SIGTERM):
            with contextlib.suppress(ValueError):  # not in the main thread
                previous[sig] = signal.signal(sig, handler)
        try:
            while True:
                self.driver.init_period()
                status = self.step()
                if on_tick is not None:
                    on_tick(self)
                if status is not PlateStatus.RUNNING:
                    break
                self.driver.wait_period()
        except BaseException:
            self.driver.stop()
            self.status = PlateStatus.FAULT if self.status is PlateStatus.RUNNING else self.status
            raise
        finally:
            for sig, old in previous.items():
                signal.signal(sig, old)
        self.signal_received = received[0] if received else None
        return self.status


def _state_fault(state: RobotState) -> str:
    """Empty string if the state is fit to move; otherwise why not (the follower's rules)."""
    code = check_robot_status(state)
    if code:
        return describe(code)
    p = state.tcp_pose_base
    if not math.isfinite(float(p @ p) + state.timestamp):
        return "non-finite TCP pose or timestamp from the robot"
    return ""
