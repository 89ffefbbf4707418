"""A whole session: the log, the servo loop, the signals, and one result for the user.

:func:`run_session` is the entry point of the ``run`` command and of the simulation.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ur_surface.config import Config, dump_yaml
from ur_surface.drivers.base import ConnectionLostError, Driver, DriverError, RobotState
from ur_surface.faults import FaultCode, LoopFault, describe, exit_status
from ur_surface.log import TICK_COLUMNS, LogWriter
from ur_surface.loop.servo import ServoLoop, TickHook
from ur_surface.loop.signals import StopInterrupt, StopRequest, handle_stop_signals
from ur_surface.phases import Phase
from ur_surface.safety import check_robot_status

__all__ = ["SessionResult", "log_stem", "run_session"]


@dataclass
class SessionResult:
    """What :func:`run_session` reports."""

    exit_code: int  #: process exit status (ur_surface/cli.py)
    fault: int  #: FaultCode / LoopFault value (0: completed)
    message: str  #: one line for the user
    phase: Phase  #: the phase the run ended in (DONE or FAULT)
    log_path: Path | None
    ticks: int = 0
    deadline_misses: int = 0
    dropped_rows: int = 0
    realtime: dict[str, Any] = field(default_factory=dict)
    loop: ServoLoop | None = None
    run_time: float = 0.0  #: wall time of the phases [s] (move to start .. stop; no log close)
    log_close_time: float = 0.0  #: wall time of closing the log (journal -> .npz) [s]


def log_stem(config: Config, log_dir: str | Path | None = None, name: str | None = None) -> Path:
    """``<log.directory>/<log.name or UTC time_estimator>`` (no suffix)."""
    directory = Path(log_dir if log_dir is not None else config.log.directory)
    stem = name or config.log.name
    if stem is None:
        stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
        stem = f"{stamp}_{config.estimator.name}"
    return directory / stem


def run_session(
    config: Config,
    driver: Driver,
    *,
    log_dir: str | Path | None = None,
    log_name: str | None = None,
    on_tick: TickHook | None = None,
    on_start: Callable[[ServoLoop], None] | None = None,
    stop: StopRequest | None = None,
    meta: dict[str, Any] | None = None,
    handle_signals: bool = True,
    loop_class: type[ServoLoop] = ServoLoop,
) -> SessionResult:
    """Run one start-approach-follow-retract session on ``driver``, logging every tick.

    The driver must be connected with ``config.robot.servo_settings()``; it is stopped (servo
    stop + stop script) on every way out but not closed (the caller owns it). ``on_start`` is
    called with the loop before the first phase (e.g. to start a status display), ``on_tick``
    after every servo tick's log step; ``loop_class`` runs other phases on the same steps
    (``ur-surface identify``). Exceptions inside the loop are caught: the arm is
    stopped, the log closed, and the result says what happened. Never resumes after a fault.
    """
    stop = stop if stop is not None else StopRequest()
    writer = _open_log(config, driver, log_dir, log_name, meta)
    loop = loop_class(config, driver, writer, on_tick=on_tick, stop=stop)
    writer.start()
    signals = handle_stop_signals(stop) if handle_signals else contextlib.nullcontext()
    t_run = time.perf_counter()
    try:
        code, detail = _run_phases(loop, signals, on_start)
        code = _rejection_cause(loop, driver, code)
    finally:
        driver.stop()
        run_time = time.perf_counter() - t_run
    message = _with_speed_warning(loop, _finish(loop, code, detail))
    log_path, log_close_time = _close_log(writer, loop, code, message)
    return SessionResult(
        exit_code=exit_status(code) if code else 0, fault=int(code), message=message,
        phase=loop.phase, log_path=log_path, ticks=loop.ticks,
        deadline_misses=loop.deadline_misses, dropped_rows=writer.dropped,
        realtime=loop.realtime, loop=loop, run_time=run_time, log_close_time=log_close_time,
    )


def _open_log(config: Config, driver: Driver, log_dir: str | Path | None,
              log_name: str | None, meta: dict[str, Any] | None) -> LogWriter:
    """The run's log writer (not started), with the resolved config and the run's meta."""
    return LogWriter(
        log_stem(config, log_dir, log_name),
        TICK_COLUMNS,
        config_yaml=dump_yaml(config),
        meta={
            "estimator": config.estimator.name,
            "driver": type(driver).__name__,
            "paced": bool(getattr(driver, "paced", True)),
            "period": driver.servo.period,
            **(meta or {}),
        },
        ring_rows=config.log.ring_rows,
        flush_interval=config.log.flush_interval,
    )


def _run_phases(
    loop: ServoLoop,
    signals: contextlib.AbstractContextManager,
    on_start: Callable[[ServoLoop], None] | None,
) -> tuple[int, str]:
    """Run the loop's phases; every way out is a fault code (0: completed) and a detail."""
    try:
        with signals:
            if on_start is not None:
                on_start(loop)
            return loop.run(), ""
    except StopInterrupt as exc:  # SIGINT / SIGTERM during a blocking call (moveL)
        return exc.code, ""
    except KeyboardInterrupt:
        return FaultCode.INTERRUPTED, ""
    except ConnectionLostError:
        return FaultCode.CONNECTION_LOST, ""
    except Exception as exc:  # a bug: the arm must still stop and the log close
        return LoopFault.EXCEPTION, f"{type(exc).__name__}: {exc}"


#: [s] how long a rejected servoL waits for the stop that caused it to show in the state
REJECTION_CAUSE_WAIT = 0.05


def _rejection_cause(loop: ServoLoop, driver: Driver, code: int) -> int:
    """The stop behind a rejected servoL, if the state shows it within a few samples.

    A protective, safeguard or emergency stop pauses the control script, so the next servoL
    is rejected, sometimes before the sample that carries the stop's own status bits has
    arrived. The arm is already stopped; re-reading the state for up to
    :data:`REJECTION_CAUSE_WAIT` s names the real cause (the fault codes' order of severity).
    Any other ``code`` is returned unchanged.
    """
    if code != FaultCode.SERVO_REJECTED:
        return code
    state = RobotState()
    deadline = time.monotonic() + REJECTION_CAUSE_WAIT
    while True:
        try:
            cause = check_robot_status(driver.read_state(state))
        except (ConnectionLostError, DriverError):
            return code
        if cause or time.monotonic() >= deadline:
            break
        time.sleep(driver.servo.period)
    if cause:
        loop.fault = int(cause)
        return cause
    return code


def _with_speed_warning(loop: ServoLoop, message: str) -> str:
    """The one-line ``message`` with the speed-scaling warning appended if ticks were slowed."""
    if loop.speed_scaled_ticks:
        t, s = loop.speed_scaled_first
        message += (f"; warning: speed_scaling below 1 on {loop.speed_scaled_ticks} following "
                    f"ticks (first {s:.2f} at t = {t:.2f} s)")
    return message


def _close_log(writer: LogWriter, loop: ServoLoop, code: int, message: str
               ) -> tuple[Path | None, float]:
    """Close the log with the run's summary; its path and the time closing it took [s]."""
    t_close = time.perf_counter()
    log_path = writer.close(
        {
            "fault": int(code),
            "message": message,
            "ticks": loop.ticks,
            "deadline_misses": loop.deadline_misses,
            "held_samples": loop.guard.held_total,
            "speed_scaled_ticks": loop.speed_scaled_ticks,
            "realtime": loop.realtime,
        }
    )
    return log_path, time.perf_counter() - t_close


def _finish(loop: ServoLoop, code: int, detail: str) -> str:
    """Mark the loop faulted if ``code``; the one-line message for the user."""
    if code and loop.phase != Phase.FAULT:
        loop.fault_phase = loop.phase
        loop.fault, loop.phase = int(code), Phase.FAULT
    detail = detail or loop.fault_detail
    message = "completed" if not code else describe(code)
    if detail:
        message = f"{message} ({detail})"
    if code:
        message = f"stopped in phase {loop.fault_phase.name}: {message}"
    return message
