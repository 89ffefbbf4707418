"""RTDE driver: a real UR e-series (or the fake controller) through ur_rtde's client library.

The only module that imports ``ur_rtde`` (``rtde_control``, ``rtde_receive``). It implements the
backend hooks of :class:`ur_surface.drivers.base.Driver`:

- connects ``RTDEControlInterface(host, frequency)`` (uploads ur_rtde's control script) and
  ``RTDEReceiveInterface(host, frequency, variables)`` with only the variables the loop reads;
- arms the robot-side RTDE watchdog (``setWatchdog(servo.watchdog_min_frequency)``) before the
  first motion command (servoL or moveL), not at connect: from then on, if the client stops
  kicking it, the controller stops the program and the arm. (Armed at connect, whatever the
  application does before it streams -- open its log, load a path -- would have to take less
  than ``1 / watchdog_min_frequency``, 0.1 s at 10 Hz, or the program is stopped under it.)
- per tick: ``servoL(pose, 0, 0, time=period, lookahead_time, gain)`` with its return value
  checked, ``kickWatchdog()``, ``initPeriod()`` / ``waitPeriod()`` for timing (steady clock, on
  the client side);
- moveL runs asynchronously and is waited for with the watchdog kicked every period (a blocking
  moveL would starve the watchdog);
- on every way out: ``servoStop`` -> ``stopScript`` -> ``disconnect`` (the base class tries each
  step even if one fails).

A lost link is reported as :class:`~ur_surface.drivers.base.ConnectionLostError`: when either
interface says it is disconnected, when a client call raises, or when the controller's timestamp
has not advanced for ``stale_timeout`` seconds (a stalled data stream: the driver is blind).

After a loss the driver is *latched lost* and never calls ur_rtde's control interface again
except ``disconnect``. This is deliberate, because of how ur_rtde 1.6.5 behaves:

- every control call (``sendCommand``) that fails on the socket runs the client's ``reconnect()``
  *in the caller's thread, holding the GIL*; against a controller that half-answers (accepts and
  drops) that reconnect leaves the interface looking connected with a frozen state;
- the non-realtime calls of the safe-stop path then wait on that frozen state for the client's
  execution timeout: ``servoStop`` and ``stopScript`` block 300 s each, and nothing else in the
  process runs meanwhile.

So ``servoStop`` / ``stopScript`` are only sent while the link is seen alive (both interfaces
connected and the controller timestamp advancing); otherwise the robot-side RTDE watchdog
(``setWatchdog``) stops the program and the arm within ``1 / watchdog_min_frequency``,
as it would for a killed client. ``disconnect`` closes the receive interface first (its thread
only reads), then the control interface; each costs 0.5 s (a sleep in ur_rtde's ``disconnect``).

One more ur_rtde 1.6.5 trap: when the data stream stalls while the controller still accepts
connections, the control interface's receive thread times out after about 2.5 s and reconnects
from inside itself, and every reconnect waits without a limit for a first data package (spawning
a new receive thread each 2.5 s). Destroying that interface joins the thread and hangs for as
long as the stall lasts, and when the stream comes back each pending reconnect uploads the
control script again. So after a *stall* the control interface is abandoned, never destroyed
(:data:`ABANDONED`; its sockets close when the process exits); the arm is stopped by the
watchdog. After a closed or refused connection it is destroyed normally.

Not modelled here: reconnecting (never resume motion on our own after a fault), force mode,
payload setting, the ExternalControl URCap.
"""

from __future__ import annotations

import ctypes
import time

import numpy as np

from ur_surface.drivers.base import (
    ConnectionLostError,
    Driver,
    DriverError,
    RobotState,
    ServoSettings,
)
from ur_surface.drivers.rtde_commands import RTDECommands
from ur_surface.drivers.rtde_connect import connect
from ur_surface.drivers.rtde_messages import captured_fd2

#: [s] poll interval of wait_period for the controller's next package
SYNC_POLL = 0.00005

#: control interfaces abandoned after a stalled stream (see the module docstring): kept alive, with
#: one extra reference count, so that neither the driver nor interpreter exit destroys them
ABANDONED: list = []

#: what RTDEReceiveInterface subscribes to (the loop reads nothing else)
RECEIVE_VARIABLES = (
    "timestamp",
    "actual_TCP_pose",
    "actual_TCP_speed",
    "actual_TCP_force",
    "actual_q",
    "actual_qd",
    "robot_mode",
    "safety_status_bits",
    "runtime_state",
    "robot_status_bits",
    "speed_scaling",
    "ft_raw_wrench",
)


class RTDEDriver(RTDECommands, Driver):
    """A UR robot over RTDE (see the module docstring).

    ``host``: the controller's address. ``stale_timeout`` [s]: how long the controller timestamp
    may stand still before the link counts as lost. ``move_timeout`` [s]: longest moveL.
    ``upper_range_registers``: use registers 24..47 (ur_rtde's FLAG_UPPER_RANGE_REGISTERS), e.g.
    when a PolyScope program uses 0..23. ``thread_priority``: SCHED_FIFO priority for ur_rtde's
    receive threads when the OS grants it (0: leave them alone): they are created by the
    constructors and inherit the creating thread's policy, so the constructors run with it for
    a moment (ur_rtde does the same itself on a PREEMPT_RT kernel). Without it, on a loaded host
    those threads lag and the loop sees the controller clock stand still.

    Raises :class:`ConnectionLostError` if the controller can not be reached, and
    :class:`DriverError` (at the first motion command) if the watchdog can not be armed.
    """

    def __init__(
        self,
        host: str,
        servo: ServoSettings,
        *,
        stale_timeout: float = 0.1,
        move_timeout: float = 60.0,
        upper_range_registers: bool = False,
        thread_priority: int = 80,
    ) -> None:
        super().__init__(servo)
        self.host = host
        self.stale_timeout = stale_timeout
        self.move_timeout = move_timeout
        self._control = None
        self._receive = None
        #: why the link counts as lost (latched; empty while it is alive)
        self.lost_reason = ""
        self._stalled = False  #: the loss was a stalled stream (the control is abandoned)
        self._last_timestamp = -1.0
        self._last_change = time.monotonic()
        #: the controller reports ft_raw_wrench (PolyScope >= 5.9); set by _connect
        self.has_ft_raw = True
        #: what ur_rtde's receive threads run at, e.g. "SCHED_FIFO 80" or "normal"
        self.thread_priority = "normal"
        self._connect(servo, upper_range_registers, thread_priority)
        self._await_first_sample(max(1.0, 100.0 * servo.period))
        self._time_point = None
        self._period = servo.period
        self._lookahead = servo.lookahead_time
        self._gain = servo.gain
        self.watchdog_armed = False  #: setWatchdog was accepted (before the first motion)
        self._servo_since_kick = False  # a servoL package updated the watched register

    # helpers --------------------------------------------------------------------------------
    def _connect(self, servo, upper_range: bool, thread_priority: int) -> None:
        """Both interfaces (:func:`~ur_surface.drivers.rtde_connect.connect`).

        On failure: closed, and ConnectionLostError with one line naming the address and the
        ports tried.
        """
        try:
            self._control, self._receive, self.thread_priority, self.has_ft_raw = connect(
                self.host, servo.frequency, RECEIVE_VARIABLES, upper_range, thread_priority)
        except ConnectionLostError as exc:
            self._closed = True
            self.lost_reason = str(exc)
            raise

    def script_running(self) -> bool:
        """ur_rtde's control script runs on the controller (its ``isProgramRunning``).

        Every control command is gated by it: ur_rtde sends nothing to a stopped script and
        prints "RTDE control script is not running!" for each call instead.
        """
        c = self._control
        if c is None or self.lost_reason:
            return False
        try:
            return bool(c.isProgramRunning())
        except RuntimeError:
            return False

    def _await_first_sample(self, timeout: float) -> None:
        """Wait for a controller timestamp, so that the first :meth:`read_state` is real data.

        Until its first data package, the receive interface reads zeros (a zero pose, time 0,
        runtime_state 0); the timestamp (time since the controller started) is then > 0. None
        within ``timeout`` [s]: disconnect and raise :class:`ConnectionLostError`.
        """
        t_end = time.monotonic() + timeout
        why = (f"connected to the robot at {self.host} but no RTDE data arrived within "
               f"{timeout:.1f} s")
        try:
            while self._receive.getTimestamp() <= 0.0:
                if time.monotonic() > t_end:
                    break
                time.sleep(0.0005)
            else:
                return
        except RuntimeError as exc:
            why = f"lost the RTDE connection to {self.host} before its first data: {exc}"
        self.lost_reason = why
        self._closed = True
        self._disconnect()
        raise ConnectionLostError(why)

    @property
    def lost(self) -> bool:
        """True once the link was found lost (latched: the driver never reconnects)."""
        return bool(self.lost_reason)

    def _lose(self, why: str) -> ConnectionLostError:
        """Latch the loss (first reason wins) and return the error to raise."""
        if not self.lost_reason:
            self.lost_reason = why
        return ConnectionLostError(self.lost_reason)

    def _call(self, fn, *args):
        """A control-interface call, never made on a lost link (see the module docstring)."""
        self._check_connected()
        try:
            return fn(*args)
        except RuntimeError as exc:  # ur_rtde raises RuntimeError on socket errors
            raise self._lose(f"lost the connection to {self.host}: {exc}") from exc

    def _check_connected(self) -> None:
        if self.lost_reason:
            raise ConnectionLostError(self.lost_reason)
        if self._receive is None or self._control is None:
            raise ConnectionLostError(f"the driver of {self.host} is closed")
        if not (self._receive.isConnected() and self._control.isConnected()):
            raise self._lose(f"lost the RTDE connection to {self.host}")

    def _link_alive(self) -> bool:
        """Both interfaces connected and the controller clock seen advancing (for the stop path).

        Waits at most ``stale_timeout`` (at least 5 periods) for a new timestamp; a link that
        fails this is latched lost.
        """
        if self.lost_reason or self._control is None or self._receive is None:
            return False
        try:
            self._check_connected()
            t_end = time.monotonic() + max(self.stale_timeout, 5.0 * self._period)
            while True:
                ts = self._receive.getTimestamp()
                if ts != self._last_timestamp:
                    self._last_timestamp = ts
                    self._last_change = time.monotonic()
                    return True
                if time.monotonic() > t_end:
                    self._stalled = True
                    self._lose(f"no new RTDE data from {self.host}: data stream stalled")
                    return False
                time.sleep(0.0005)
        except (RuntimeError, ConnectionLostError) as exc:
            self._lose(f"lost the RTDE connection to {self.host}: {exc}")
            return False

    def _arm_watchdog(self) -> bool:
        """SetWatchdog once, before the first motion command.

        False when the control script stopped meanwhile (a safety stop between the caller's
        check and this call: the caller's next state read names it); DriverError when the
        robot refused it with the script running.
        """
        if self.watchdog_armed:
            return True
        f = self.servo.watchdog_min_frequency
        with captured_fd2():  # the script may stop after the caller's check: ur_rtde would print
            ok = self._call(self._control.setWatchdog, f)
        if not ok:
            self._check_connected()
            if not self.script_running():
                return False
            raise DriverError(f"the robot at {self.host} refused setWatchdog({f} Hz)")
        self.watchdog_armed = True
        return True

    # backend hooks --------------------------------------------------------------------------
    def _read_state(self, out: RobotState) -> None:
        r = self._receive
        self._check_connected()
        try:
            ts = r.getTimestamp()
            out.tcp_pose_base[:] = r.getActualTCPPose()
            out.tcp_speed_base[:] = r.getActualTCPSpeed()
            out.tcp_force_base[:] = r.getActualTCPForce()
            out.q[:] = r.getActualQ()
            out.qd[:] = r.getActualQd()
            out.robot_mode = r.getRobotMode()
            out.safety_status_bits = r.getSafetyStatusBits()
            out.runtime_state = r.getRuntimeState()
            out.robot_status_bits = r.getRobotStatus()
            out.speed_scaling = r.getSpeedScaling()
            if self.has_ft_raw:
                out.ft_raw_wrench[:] = r.getFtRawWrench()
            else:
                out.ft_raw_wrench[:] = np.nan
        except RuntimeError as exc:
            raise self._lose(f"lost the RTDE connection to {self.host}: {exc}") from exc
        out.timestamp = ts
        now = time.monotonic()
        if ts != self._last_timestamp:
            self._last_timestamp = ts
            self._last_change = now
        elif now - self._last_change > self.stale_timeout:
            self._stalled = True
            raise self._lose(
                f"no new RTDE data from {self.host} for {now - self._last_change:.3f} s "
                f"(limit {self.stale_timeout} s): data stream stalled"
            )

    def _servo_l(self, target_pose_base: np.ndarray) -> bool:
        c = self._control
        if c is None or not c.isProgramRunning():  # ur_rtde would refuse (and print)
            self._check_connected()
            return False
        if not self.watchdog_armed and not self._arm_watchdog():
            return False
        ok = self._call(
            self._control.servoL,
            target_pose_base.tolist(),
            0.0,
            0.0,
            self._period,
            self._lookahead,
            self._gain,
        )
        if not ok:
            self._check_connected()
        self._servo_since_kick = bool(ok)
        return bool(ok)

    def _kick_watchdog(self) -> None:
        """kickWatchdog, unless a servoL went out since the last kick.

        The RTDE watchdog watches updates of ``input_int_register_0``, which every servoL
        package updates. A kickWatchdog right after a servoL writes its own command id into the
        same register, and when both reach the controller within one of its cycles the control
        script only sees the kick: that servoL is lost (on the fake, synchronised to the
        controller's packages, most of them were, and the arm lagged centimetres behind).
        """
        if self._servo_since_kick:
            self._servo_since_kick = False
            return
        if not self.script_running():  # nothing to kick: the script (and its watchdog) ended
            self._check_connected()
            return
        if not self._call(self._control.kickWatchdog):
            self._check_connected()

    def _init_period(self) -> float:
        # client-side only: safe on a lost link too
        self._time_point = self._control.initPeriod()
        return time.perf_counter()

    def _wait_period(self, t_start: float) -> None:
        """Until the controller's next state package is in, the controller being the clock.

        ur_rtde's ``waitPeriod`` paces the loop on the host clock while the controller sends a
        package every period on its own. Two 500 Hz clocks in a fixed phase near a package
        boundary give, with a few 100 us of jitter, a loop that reads a package twice and then
        skips one (dt 0 then 4 ms: 25 % of the ticks against the fake, whose clock is the
        host's, and the admittance loop went into a bouncing limit cycle on it). So: after
        ``waitPeriod`` (at least one period, as before), poll (:data:`SYNC_POLL` sleeps) until
        the controller timestamp has moved past the one this tick read, at the latest 1.5
        periods after the start. No tick reads a package twice (now and then one is skipped,
        dt = 2 periods), and a lost or stalled stream still shows as a stale timestamp
        (:meth:`_read_state`).
        """
        c, r = self._control, self._receive
        if c is None or r is None or self._time_point is None:
            super()._wait_period(t_start)
            return
        period = self._period
        last = self._last_timestamp
        c.waitPeriod(self._time_point)  # never faster than one period (the host's clock)
        deadline = t_start + 1.5 * period
        while r.getTimestamp() == last and time.perf_counter() < deadline:
            time.sleep(SYNC_POLL)
    def _servo_stop(self, deceleration: float) -> None:
        # on a lost link the robot-side watchdog stops the arm (see the module docstring)
        if self._link_alive() and self.script_running():
            with captured_fd2():  # the script may stop after the check: ur_rtde would print
                self._call(self._control.servoStop, deceleration)

    def _stop_script(self) -> None:
        if self._link_alive() and self.script_running():
            with captured_fd2():  # as in _servo_stop
                self._call(self._control.stopScript)

    def _disconnect(self) -> None:
        """Receive side first (its thread only reads), then control.

        ur_rtde's destructors call ``disconnect()`` themselves (which joins the interface's
        receive thread and then sleeps 0.5 s), so each interface is disconnected by dropping the
        driver's only reference to it: once, not twice (an explicit ``disconnect()`` followed
        by the destructor's would cost 2 s per close instead of 1 s).
        """
        with captured_fd2():  # ur_rtde's destructors may print (one line of ours instead)
            self._drop_interfaces()

    def _drop_interfaces(self) -> None:
        for name in ("_receive", "_control"):
            side = getattr(self, name)
            setattr(self, name, None)
            if side is not None and name == "_control" and self._stalled:
                ctypes.pythonapi.Py_IncRef(ctypes.py_object(side))
                ABANDONED.append(side)
            del side  # the last reference: the destructor disconnects now
