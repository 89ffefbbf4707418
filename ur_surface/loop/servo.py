"""The servo loop: the run's phases and their ticks on any driver (see :mod:`ur_surface.loop`).

One follow tick, top to bottom (:meth:`ServoLoop._control_tick`)::

    read -> guard sample -> contact velocity (eq. 2) -> force limits -> estimate
         -> align orientation (Alg. 1) and gains (Alg. 2) -> admittance (eq. 16)
         -> limits -> servo_l -> kick watchdog -> log -> (hook) -> wait period

The per-tick steps are :class:`ur_surface.loop.steps.TickSteps`'.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from ur_surface.config import Config
from ur_surface.controller import AdaptiveAdmittanceController, ControllerStatus
from ur_surface.drivers.base import ConnectionLostError, Driver, DriverError
from ur_surface.faults import FaultCode, LoopFault
from ur_surface.feedforward import PathFeedForward
from ur_surface.geometry import matrix_from_rotvec
from ur_surface.identify.stability import ApproachRecorder, check_contact_stability
from ur_surface.log import LogWriter
from ur_surface.loop.realtime import realtime_section
from ur_surface.loop.signals import StopRequest
from ur_surface.loop.steps import TickSteps
from ur_surface.paths import PathError, make_path
from ur_surface.phases import Phase
from ur_surface.safety import (
    CommandLimiter,
    EstimatorGuard,
    ForceBackoff,
    ForceMonitor,
    OverrunCounter,
    SampleGuard,
    check_robot_status,
)

__all__ = ["ServoLoop", "TickHook"]

_FOLLOW = Phase.FOLLOW  # enum members as module constants (see ur_surface.loop.steps)
_ADMITTANCE_REFUSED = ControllerStatus.ADMITTANCE_REFUSED

TickHook = Callable[["ServoLoop"], None]


class ServoLoop(TickSteps):
    """The phases and the tick on one driver; everything allocated in ``__init__``.

    ``writer`` is the run's :class:`LogWriter` (its staging row is where the tick's values
    live: the valid robot state, the command and the controller outputs are views into it, so
    logging a tick is one row copy). ``on_tick`` is called after each servo tick's log step.
    """

    def __init__(
        self,
        config: Config,
        driver: Driver,
        writer: LogWriter,
        *,
        on_tick: TickHook | None = None,
        stop: StopRequest | None = None,
    ) -> None:
        self.config = config
        self.driver = driver
        self.writer = writer
        self.on_tick = on_tick
        self.stop_request = stop if stop is not None else StopRequest()
        self.period = driver.servo.period  #: nominal control period [s]
        self.paced = bool(getattr(driver, "paced", True))
        self._make_checks(config)
        self.phase = Phase.INIT
        self.fault: int = 0  #: FaultCode or LoopFault value that ended the run (0: none)
        self.fault_detail = ""
        self.ticks = 0  #: servo ticks run
        self.deadline_misses = 0  #: total deadline misses
        self._bind_row(writer)
        self._init_state(config)

    def _make_checks(self, config: Config) -> None:
        """The safety objects, the controller and the path (prepared before the loop)."""
        lim = config.limits
        self.guard = SampleGuard(lim)
        self.force_monitor = ForceMonitor(lim)
        self.backoff = ForceBackoff(lim, self.period)
        self.estimator_guard = EstimatorGuard(lim)
        self.limiter = CommandLimiter(lim, self.period)
        self.overruns = OverrunCounter(lim)
        self.controller = AdaptiveAdmittanceController(config.controller, config.estimator)
        #: the estimator also learns at standstill (from the force): it runs in SETTLE too
        self._standstill_estimator = self.controller.estimator.runs_at_standstill
        self.path = make_path(config.task.path, self.period)
        self.feedforward = PathFeedForward.from_config(config, self.path.duration)
        self.approach_record = ApproachRecorder()  #: travel [m] / force [N] of the approach
        self.contact_verdict = None  #: the stability check's verdict (None: not run)

    def _init_state(self, config: Config) -> None:
        """Timing, targets and counters of the phases (all allocated here, none per tick)."""
        self._force_sign = float(config.robot.force_sign)
        dt_lo, dt_hi = config.controller.dt_clamp
        self._dt_lo, self._dt_hi = dt_lo * self.period, dt_hi * self.period
        self._miss_threshold = (1.0 + config.robot.deadline_tolerance) * self.period
        self._target = np.zeros(6)  #: approach / retract target (6,)
        self._p_d = np.zeros(3)
        self._R_path = np.eye(3)
        self._R_start = np.eye(3)
        self._z_start = np.zeros(3)
        self._p_approach0 = np.zeros(3)
        self._retract_dir = np.zeros(3)
        self._last_timestamp = math.nan
        self._t_start = 0.0
        self._t_prev_start = math.nan
        self._t_read = 0.0
        self._t_sent = 0.0
        self.dt = self.period
        self.f_desired = config.controller.desired_force
        self._contact_low_ticks = 0
        self._contact_low_max = round(config.task.contact_lost_time / self.period)
        self._contact_low_force = 0.5 * config.task.contact_force_threshold
        self._travelled = 0.0
        self._contact_ticks = 0
        self._retract_left = 0.0
        self.realtime: dict[str, Any] = {}
        self.fault_phase = Phase.INIT  #: the phase in which the run ended
        self._speed_scaling_fault = config.robot.speed_scaling_action == "fault"
        self.speed_scaled_ticks = 0  #: following ticks below full speed (action "warn")
        self.speed_scaled_first = (math.nan, math.nan)  #: (t [s], speed_scaling) of the first

    # === phases ============================================================================
    def run(self) -> int:
        """Run all phases; returns the fault code (0: the run completed). Stops on a fault."""
        task = self.config.task
        rt = self.config.robot.realtime
        # entered before the first motion: its gc.collect() (100+ ms on a loaded host) must not
        # fall between moveL and the approach, where nothing kicks the robot's RTDE watchdog
        with realtime_section(rt.priority, rt.cpu, self.paced) as self.realtime:
            code = self._move_to_start()
            if not code:
                code = self._zero_ft()
            if not code:
                code = self._servo_phase(Phase.APPROACH, self._approach_tick, None)
            if not code:
                code = self._check_contact_stability()
            if not code:
                code = self._start_path()
            if not code and task.settle_duration > 0.0:
                code = self._servo_phase(Phase.SETTLE, self._settle_tick, task.settle_duration)
            if not code:
                code = self._servo_phase(Phase.FOLLOW, self._follow_tick, task.follow_duration)
            if not code and task.retract_distance > 0.0:
                self._start_retract()
                duration = task.retract_distance / task.retract_speed
                code = self._servo_phase(Phase.RETRACT, self._retract_tick, duration)
        self._stop_arm()
        self.fault_phase = self.phase
        if code:
            self.fault = int(code)
            self.phase = Phase.FAULT
        else:
            self.phase = Phase.DONE
        return int(code)

    def _move_to_start(self) -> int:
        self.phase = Phase.MOVE_TO_START
        start = np.asarray(self.config.task.start_pose_base, dtype=float)
        code = self.limiter.check_workspace(start)
        if code:
            self.fault_detail = "task.start_pose_base is outside limits.workspace_min/max"
            return code
        task = self.config.task
        stop = self.stop_request
        if stop.code:  # a signal before the first motion
            return stop.code
        try:
            self.driver.set_tcp(np.asarray(self.config.robot.tcp_offset_flange, dtype=float))
            stop.blocking = True  # a signal now abandons the moveL (StopInterrupt)
            ok = self.driver.move_l(start, task.move_speed, task.move_acceleration)
            stop.blocking = False
            self.driver.read_state(self.raw)
        except ConnectionLostError:
            return FaultCode.CONNECTION_LOST
        finally:
            stop.blocking = False
        if not ok:
            return check_robot_status(self.raw) or LoopFault.MOVE_FAILED
        return check_robot_status(self.raw)

    def _zero_ft(self) -> int:
        """Rest ``task.zero_ft_rest`` (logged ticks, no motion), then zero the F/T sensor.

        Right after a moveL the reading still holds the tool's inertial force from the
        deceleration and the arm's ringing, through the sensor's own filter; a zero taken then
        offsets every later reading (about 0.5 N with a 1 kg tool after a 0.5 m/s^2 stop).
        """
        rest = self.config.task.zero_ft_rest
        if rest > 0.0:
            code = self.guard.reset(self.raw)
            self._last_timestamp = self.raw.timestamp
            code = code or self._servo_phase(Phase.ZERO_FT, self._rest_tick, rest)
            if code:
                return code
        self.phase = Phase.ZERO_FT
        try:
            self.driver.zero_ft_sensor()
            self.driver.read_state(self.raw)
        except ConnectionLostError:
            return FaultCode.CONNECTION_LOST
        code = check_robot_status(self.raw) or self.guard.reset(self.raw)
        if code:
            return code
        pose = self.raw.tcp_pose_base
        self._target[:] = pose
        self._R_start[:] = matrix_from_rotvec(pose[3:6])
        self._z_start[:] = self._R_start[:, 2]
        self._p_approach0[:] = pose[:3]
        self.approach_record.reset()
        self._last_timestamp = self.raw.timestamp
        return self.limiter.reset(pose)

    def _check_contact_stability(self) -> int:
        """At the end of APPROACH: the force-vs-travel slope against the configured gains.

        (:mod:`ur_surface.identify.stability`); a fault before following if unstable.
        """
        if not self.config.controller.stability_check:
            return FaultCode.NONE
        verdict = check_contact_stability(self.config, self.approach_record, self.period)
        self.contact_verdict = verdict
        if verdict is None or not verdict.unstable:
            return FaultCode.NONE
        with contextlib.suppress(DriverError):  # stop first: the message takes a while
            self.driver.servo_stop()
        self.fault_detail = verdict.message(self.config)
        return LoopFault.CONTACT_UNSTABLE

    def _start_path(self) -> int:
        """Anchor the path and the controller at the contact pose (bumpless)."""
        pose = self.state.tcp_pose_base
        try:
            self.path.reset(pose)
        except PathError as exc:
            self.fault_detail = str(exc)
            return LoopFault.PATH_ERROR
        self.path.sample(0.0, self._p_d, self._R_path)
        self.controller.reset(pose, self._p_d, self._R_path)
        self.path_normal_base[:] = self.path.plane_normal_base
        self.backoff.reset()
        return FaultCode.NONE

    def _start_retract(self) -> None:
        self._target[:] = self.limiter.last_command
        self._retract_dir[:] = self.controller.normal
        self._retract_left = self.config.task.retract_distance

    def _servo_phase(
        self, phase: Phase, tick: Callable[[float], int | None], duration: float | None
    ) -> int:
        """Run ``tick(t)`` every period until the phase ends.

        It ends when ``tick`` returns a code (or None: phase done) or the phase's duration
        (robot time) has passed.
        """
        self.phase = phase
        self._fill_phase_columns(phase)
        t0 = self.state.timestamp if phase > Phase.APPROACH else self.raw.timestamp
        while True:
            t = self.state.timestamp - t0
            if duration is not None and t >= duration:
                return FaultCode.NONE
            code = tick(t)
            if code is None:
                return FaultCode.NONE
            if code:
                return code

    def _fill_phase_columns(self, phase: Phase) -> None:
        """Columns a phase does not compute hold NaN (never a stale value)."""
        if phase <= Phase.APPROACH:
            for v in (self.contact_velocity_base, self.normal_est, self.desired_pose_base,
                      self.compliant_pose_base, self.path_normal_base):
                v[:] = math.nan
            self.row[self._i["excitation"]] = math.nan
        if phase == Phase.RETRACT:
            self.compliant_pose_base[:] = math.nan
            self.desired_pose_base[:] = math.nan

    def _stop_arm(self) -> None:
        """Servo stop and end the control script (never raises)."""
        self.driver.stop()

    # === the ticks =========================================================================
    def _follow_tick(self, t_path: float) -> int:
        """One tick of the adaptive admittance on the path (the paper's Fig. 2)."""
        return self._control_tick(t_path)

    def _settle_tick(self, t_phase: float) -> int:
        return self._control_tick(0.0)

    def _control_tick(self, t_path: float) -> int:
        ctrl = self.controller
        self._t_start = self.driver.init_period()  # begin the period
        code = self._read()  # read -> guard sample
        following = self.phase is _FOLLOW
        if not code and following:
            code = self._check_speed_scaling()
        if not code:
            state, wrench, dt = self.state, self.wrench_ext_base, self.dt
            ctrl.contact_velocity(
                state.tcp_pose_base, state.tcp_speed_base, self._velocity_stores
            )  # eq. 2, into the row through a memoryview; v_c is the row's array view
            v_c = self.contact_velocity_base
            code, soft = self.force_monitor.check(wrench, ctrl.estimator.normal_xyz)
            f_desired = self.backoff.update(soft, self.f_desired)
            # eq. 4-5/10-11/12-15; only while following: in SETTLE the tool still moves along
            # the normal (the force is building up), so eq. 1 (n^T v = 0) does not hold yet.
            # Estimators that run at standstill (fusion: the force) run in SETTLE and FOLLOW.
            if self._standstill_estimator:
                excited = True
            else:
                excited = self.estimator_guard.check(v_c) and following
            ctrl.estimate(v_c, dt, excited, self.force_ext_base)
            p_d, R_d = self.path.sample_floats(t_path)  # floats: no array per tick
            R_ref, p_ref = R_d, None
            if following:  # the lead ahead of servoL's lag
                R_ref, p_ref = self.feedforward.reference_floats(
                    self.path, ctrl, t_path, p_d, R_d)
            ctrl.align(R_ref)  # Alg. 1 (z to -n_hat) and Alg. 2 (Mp..Ko)
            status = ctrl.admit(
                p_d, wrench, f_desired, dt, self._compliant_stores, p_ref
            )  # eq. 16 + ref. [21]
            if not code and status is _ADMITTANCE_REFUSED:
                code = LoopFault.CONTROLLER
            code = code or self._check_contact(self.force_monitor.normal_force)
            code = code or self._send(self._compliant_stores)  # limits -> servo_l -> watchdog
        code = self._log(code)
        return self._end_period(code)

    def _rest_tick(self, t_phase: float) -> int:
        """Read, check and log the state; no command (the arm rests); kick the watchdog."""
        self._begin_period()
        code = self._read()
        if not code:
            try:
                self.driver.kick_watchdog()
            except ConnectionLostError:
                code = FaultCode.CONNECTION_LOST
        return self._end_period(self._log(code))

    def _approach_tick(self, t_phase: float) -> int | None:
        """Stream a target moving along the start tool z.

        Done when the contact force (along ``-z_tool``) reaches the threshold.
        """
        task = self.config.task
        self._begin_period()
        code = self._read()
        done = False
        if not code:
            code, _ = self.force_monitor.check(self.wrench_ext_base, self._z_start)
            w, z = self.wrench_ext_base, self._z_start
            f_contact = -(float(w[0]) * z[0] + float(w[1]) * z[1] + float(w[2]) * z[2])
            p, p0 = self.state.tcp_pose_base, self._p_approach0
            self.approach_record.add(
                (float(p[0]) - p0[0]) * z[0] + (float(p[1]) - p0[1]) * z[1]
                + (float(p[2]) - p0[2]) * z[2], f_contact)
            self._contact_ticks = (
                self._contact_ticks + 1 if f_contact >= task.contact_force_threshold else 0
            )
            if self._contact_ticks >= task.contact_confirm_ticks:
                done = True
            elif self._travelled >= task.approach_max_distance:
                code = LoopFault.NO_CONTACT
            else:
                step = task.approach_speed * self.dt
                self._travelled += step
                self._target[0] += step * z[0]
                self._target[1] += step * z[1]
                self._target[2] += step * z[2]
                code = code or self._send(self._target)
        code = self._log(code)
        code = self._end_period(code)
        return None if done and not code else code

    def _retract_tick(self, t_phase: float) -> int:
        """Stream the last command outwards along the estimated normal."""
        task = self.config.task
        self._begin_period()
        code = self._read()
        if not code:
            code, _ = self.force_monitor.check(self.wrench_ext_base, self._retract_dir)
            step = min(task.retract_speed * self.dt, self._retract_left)
            self._retract_left -= step
            d = self._retract_dir
            self._target[0] += step * d[0]
            self._target[1] += step * d[1]
            self._target[2] += step * d[2]
            code = code or self._send(self._target)
        code = self._log(code)
        return self._end_period(code)
