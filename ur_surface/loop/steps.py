"""The steps of one servo tick (read, guard, send, log, wait), shared by every phase's tick.

:class:`TickSteps` is the base of :class:`ur_surface.loop.servo.ServoLoop`, which sets up the
state these steps use (views into the log's staging row, the safety objects, the timing) in
its ``__init__``; nothing here allocates per tick.
"""

from __future__ import annotations

import contextlib
import math
import time

import numpy as np

from ur_surface.drivers.base import ConnectionLostError, DriverError, RobotState
from ur_surface.faults import FaultCode, LoopFault
from ur_surface.log import TICK_COLUMNS, LogWriter
from ur_surface.phases import Phase
from ur_surface.safety import check_robot_status

__all__ = ["SPEED_SCALING_FULL", "TickSteps"]

#: speed_scaling at or above this counts as full speed (the controller reports 1.0 exactly)
SPEED_SCALING_FULL = 0.999

# enum members as module constants: ``Phase.FOLLOW`` is a class attribute look-up through the
# enum's metaclass (~80 ns on CPython 3.11), a module global ~10 ns; the tick uses a dozen
_NONE = FaultCode.NONE
_APPROACH = Phase.APPROACH
_RETRACT = Phase.RETRACT


class TickSteps:
    """read -> robot status -> guard sample; limits -> servo_l -> watchdog; log; end period."""

    def _bind_row(self, writer: LogWriter) -> None:
        """The tick's values, as views into the log's staging row (logging = one row copy)."""
        w = writer
        self.row = w.row
        #: the same row as a memoryview: a scalar store through it costs about half of numpy's
        #: ``row[i] = x`` (the log step writes a dozen)
        self._row_scalars = memoryview(w.row)
        self.state = RobotState(  #: the sample the controller uses (guard output), logged
            tcp_pose_base=w.view("tcp_pose_base"),
            tcp_speed_base=w.view("tcp_speed_base"),
            ft_raw_wrench=w.view("ft_raw_wrench"),
        )
        #: the sample as read: the driver reads straight into ``state`` and the guard checks it
        #: in place (a bad sample is replaced there by the last valid one, never by zeros), so
        #: no copy is made per tick
        self.raw = self.state
        self.wrench_ext_base = w.view("wrench_ext_base")
        self.force_ext_base = self.wrench_ext_base[:3]  #: its force (3,), a view: the estimator's
        self.contact_velocity_base = w.view("contact_velocity_base")
        self.normal_est = w.view("normal_est")
        self.normal_true = w.view("normal_true")
        self.desired_pose_base = w.view("desired_pose_base")
        self.compliant_pose_base = w.view("compliant_pose_base")
        self.command_pose_base = w.view("command_pose_base")
        self.path_normal_base = w.view("path_normal_base")
        # memoryviews of the columns the tick writes element by element (each store costs
        # about half of numpy's ``a[i] = x``; the arrays above stay for everything else)
        self._velocity_stores = memoryview(self.contact_velocity_base)
        self._normal_stores = memoryview(self.normal_est)
        self._desired_stores = memoryview(self.desired_pose_base)
        self._compliant_stores = memoryview(self.compliant_pose_base)
        self._command_stores = memoryview(self.command_pose_base)
        self._i = {name: w.index(name) for name, width, _ in TICK_COLUMNS if width == 1}
        i = self._i  # the per-tick columns, as plain ints (no dict look-up per tick)
        self._i_tick = (
            i["t"], i["host_time"], i["phase"], i["fault"], i["controller_status"],
            i["estimator_status"], i["backoff"],
        )
        self._i_timing = (i["dt"], i["compute_us"], i["period_us"], i["deadline_miss"])
        self._i_excitation = i["excitation"]
        self._truth_in_row = True  #: normal_true may hold a value (NaN it when none is read)
        self._i_speed_scaling = i["speed_scaling"]

    def _begin_period(self) -> None:
        self._t_start = self.driver.init_period()

    def _read(self) -> int:
        """Read -> robot status -> guard sample (writes the valid sample into the log row)."""
        self._t_read = time.perf_counter()
        try:
            self.driver.read_state(self.raw)
        except ConnectionLostError:
            return FaultCode.CONNECTION_LOST
        if self.stop_request.code:
            return self.stop_request.code
        raw, state = self.raw, self.state
        code = check_robot_status(raw) or self.guard.check(raw, state)
        if self._force_sign == 1.0:  # x * 1.0 == x: a copy is the same
            self.wrench_ext_base[...] = state.tcp_force_base  # [...]: no slice object
        else:
            np.multiply(state.tcp_force_base, self._force_sign, out=self.wrench_ext_base)
        ts = state.timestamp
        dt = ts - self._last_timestamp
        dt_lo, dt_hi = self._dt_lo, self._dt_hi
        # clamped to [dt_lo, dt_hi] (NaN: dt_lo); min() spelt out (no builtin call per tick)
        self.dt = dt_lo if not dt >= dt_lo else (dt_hi if dt_hi < dt else dt)
        self._last_timestamp = ts
        return code

    def _check_speed_scaling(self) -> int:
        """While following, check that the robot runs at full speed (UR ``speed_scaling`` 1).

        Below it the speed slider or a reduced mode slows servoL, and the admittance's dynamics
        are not the ones configured: a fault, or (``robot.speed_scaling_action: warn``) counted.
        """
        s = self.state.speed_scaling
        if s >= SPEED_SCALING_FULL:
            return _NONE
        if self._speed_scaling_fault:
            self.fault_detail = f"speed_scaling {s:.2f}"
            return FaultCode.SPEED_SCALED
        if not self.speed_scaled_ticks:
            self.speed_scaled_first = (self.state.timestamp, s)
        self.speed_scaled_ticks += 1
        return _NONE

    def _check_contact(self, normal_force: float) -> int:
        if self._contact_low_max <= 0:
            return _NONE
        if normal_force < self._contact_low_force:
            self._contact_low_ticks += 1
            if self._contact_low_ticks >= self._contact_low_max:
                return LoopFault.CONTACT_LOST
        else:
            self._contact_low_ticks = 0
        return _NONE

    def _send(self, target_pose_base: np.ndarray | memoryview) -> int:
        """Limits -> servo_l -> kick watchdog."""
        code = self.limiter.limit(target_pose_base, self.state.tcp_pose_base,
                                  self._command_stores, self.guard.quat)
        if code:
            return code
        try:
            accepted = self.driver.servo_l(self.command_pose_base)
            self._t_sent = time.perf_counter()
            if not accepted:
                return check_robot_status(self.raw) or FaultCode.SERVO_REJECTED
            self.driver.kick_watchdog()
        except ConnectionLostError:
            return FaultCode.CONNECTION_LOST
        except DriverError:
            return FaultCode.SERVO_REJECTED
        return _NONE

    def _log(self, code: int) -> int:
        """Copy this tick's scalars into the staging row and commit it (no I/O).

        Returns the tick's fault code: ``code``, else a deadline-overrun or log fault found
        here (written into the same row, so the log ends with the cause).
        """
        r, ctrl, phase = self._row_scalars, self.controller, self.phase
        estimator = ctrl.estimator
        i_t, i_host, i_phase, i_fault, i_ctrl, i_est, i_backoff = self._i_tick
        r[i_t] = self.state.timestamp
        r[i_host] = time.time()
        r[i_phase] = phase
        r[i_ctrl] = ctrl.status
        r[i_est] = estimator.status
        r[i_backoff] = self.backoff.active
        r[self._i_speed_scaling] = self.state.speed_scaling
        if phase > _APPROACH:  # SETTLE, FOLLOW, RETRACT (ZERO_FT and APPROACH: NaN)
            n = self._normal_stores
            n[0], n[1], n[2] = estimator.normal_xyz
            r[self._i_excitation] = estimator.excitation
            if phase != _RETRACT:
                d = self._desired_stores
                d[0], d[1], d[2], d[3], d[4], d[5] = ctrl.desired_pose_floats
        if self.driver.read_truth(self.normal_true):
            self._truth_in_row = True
        elif self._truth_in_row:  # a real arm: NaN once, not rewritten every tick
            self.normal_true[...] = math.nan
            self._truth_in_row = False
        i_dt, i_compute, i_period, i_miss = self._i_timing
        r[i_dt] = self.dt
        t_sent, t_start = self._t_sent, self._t_start
        r[i_compute] = (t_sent - self._t_read) * 1e6 if t_sent else math.nan
        period = t_start - self._t_prev_start
        missed = self.paced and period > self._miss_threshold
        r[i_period] = period * 1e6
        r[i_miss] = missed
        self._t_prev_start = t_start
        self._t_sent = 0.0
        if missed:
            self.deadline_misses += 1
        # faults found by logging itself go into this very row: the log ends with its cause
        code = code or self.overruns.tick(missed)
        if not code and self.writer.error is not None:
            code = LoopFault.LOG_FAILED
        r[i_fault] = code
        self.writer.commit()
        return code

    def _end_period(self, code: int) -> int:
        """Stop at once on a fault; otherwise run the per-tick hook and wait for the period."""
        self.ticks += 1
        if code:
            # within the tick of detection; run() then stops the script. A failing stop (the
            # link is gone) must not mask the fault that caused it.
            with contextlib.suppress(DriverError):
                self.driver.servo_stop()
            return code
        if self.on_tick is not None:
            self.on_tick(self)
        self.driver.wait_period()
        return _NONE
