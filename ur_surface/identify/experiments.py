"""The experiments of ``ur-surface identify``, run by the servo loop with all of run's safety.

:class:`IdentifyLoop` is a :class:`ur_surface.loop.ServoLoop` with other phases between the
same steps (read -> guard -> force limits -> command limits -> servoL -> watchdog -> log), so
every limit, fault code, signal and log rule of ``run`` applies; it stops on every fault and
never resumes. Phases (logged in the ``phase`` column as the run's codes):

1. ``MOVE_TO_START``, ``ZERO_FT`` as in ``run`` (the tool in free space at the start pose);
2. free space (logged as ``SETTLE``): a step of ``step`` [m] along the start tool x and back,
   then a chirp of amplitude ``chirp_amplitude`` from ``chirp_f0`` to ``chirp_f1`` Hz, both at
   most 5 mm and through the command limits: the servo lag (``fit_servo_lag``);
3. ``APPROACH`` as in ``run`` (its force-vs-travel slope is recorded; no stability check:
   the contact experiments use their own slow force loop, not the admittance);
4. contact holds (``SETTLE``): an integral force loop along the start tool z (gain chosen from
   the approach's slope and the measured delay, 76 deg of phase margin at that slope) holds
   ``hold_fractions`` x ``controller.desired_force``; depth and force of the second half of
   each hold give the stiffness (``fit_stiffness``);
5. slides (``FOLLOW``) at the last force level: ``slide_length`` [m] out and back along two
   perpendicular directions of the contact plane (the plane normal to the held force),
   a cosine profile of ``slide_time`` [s] each: the friction ratio (``fit_friction``);
6. ``RETRACT`` along the held force's direction by ``task.retract_distance``.

The recordings are kept in :attr:`IdentifyLoop.record` (per experiment, arrays) for the fits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

# fit_servo_lag runs inside the session (between the free-space and the contact experiments),
# and it imports these on first use: import them now, before anything connects (importing
# scipy.signal takes ~0.7 s, far longer than the RTDE watchdog allows between two commands)
import scipy.optimize
import scipy.signal  # noqa: F401

from ur_surface.identify.fits import fit_contact_slope, fit_servo_lag
from ur_surface.loop import ServoLoop
from ur_surface.loop.realtime import realtime_section
from ur_surface.phases import Phase

__all__ = ["IdentifyLoop", "IdentifyPlan", "Recording"]

#: the largest free-space excursion identify commands [m]
MAX_FREE_EXCURSION = 0.005
#: the longest slide identify commands [m]
MAX_SLIDE = 0.02


@dataclass(frozen=True)
class IdentifyPlan:
    """Sizes and durations of the experiments (all bounded; see the module docstring)."""

    step: float = 0.005  #: [m] free-space step
    step_hold: float = 0.6  #: [s] after each step edge
    chirp_amplitude: float = 0.003  #: [m]
    chirp_f0: float = 0.2  #: [Hz]
    chirp_f1: float = 5.0  #: [Hz]
    chirp_time: float = 4.0  #: [s]
    hold_fractions: tuple[float, ...] = (0.5, 1.0)  #: x controller.desired_force
    hold_time: float = 3.0  #: [s] per level (the second half is used)
    slide_length: float = 0.02  #: [m]
    slide_time: float = 3.0  #: [s] per slide (out, or back)
    min_slide_speed: float = 0.003  #: [m/s] samples slower than this are not used

    def __post_init__(self) -> None:
        if not 0.0 < self.step <= MAX_FREE_EXCURSION:
            raise ValueError(f"step: expected (0, {MAX_FREE_EXCURSION}] m, got {self.step}")
        if not 0.0 < self.chirp_amplitude <= MAX_FREE_EXCURSION:
            raise ValueError(f"chirp_amplitude: expected (0, {MAX_FREE_EXCURSION}] m")
        if not 0.0 < self.slide_length <= MAX_SLIDE:
            raise ValueError(f"slide_length: expected (0, {MAX_SLIDE}] m, got {self.slide_length}")


@dataclass
class Recording:
    """Samples of one experiment (lists of rows while recording, arrays after)."""

    name: str
    sent: list = field(default_factory=list)  #: command after limits (6,)
    pose: list = field(default_factory=list)  #: measured TCP pose (6,)
    speed: list = field(default_factory=list)  #: measured TCP twist (6,)
    wrench: list = field(default_factory=list)  #: wrench of the environment on the tool (6,)
    tag: list = field(default_factory=list)  #: per-sample label (level or slide index)

    def arrays(self) -> dict[str, np.ndarray]:
        """The recorded rows as arrays (N, 6) / (N,)."""
        return {k: np.asarray(getattr(self, k), dtype=float)
                for k in ("sent", "pose", "speed", "wrench", "tag")}


class IdentifyLoop(ServoLoop):
    """The identify experiments on one driver (constructed like :class:`ServoLoop`)."""

    plan = IdentifyPlan()

    def __init__(self, *args, plan: IdentifyPlan | None = None, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        if plan is not None:
            self.plan = plan
        self.record: dict[str, Recording] = {}
        self.lag_estimate = math.nan  #: [s] from the free-space fit (sizes the force loop)
        self.k_estimate = math.nan  #: [N/m] from the approach (sizes the force loop)
        self._start = np.zeros(6)
        self._x_start = np.zeros(3)
        self._rec: Recording | None = None
        self._offset = np.zeros(3)  # tangential offset of the contact experiments [m]
        self._press = 0.0  # depth command along z_start beyond the contact point [m]
        self._press_origin = np.zeros(6)
        self._normal = np.zeros(3)
        self._tangents = (np.zeros(3), np.zeros(3))

    # === phases ============================================================================
    def run(self) -> int:
        """Run the experiments; returns the fault code (0: all completed)."""
        rt = self.config.robot.realtime
        with realtime_section(rt.priority, rt.cpu, self.paced) as self.realtime:
            code = self._move_to_start() or self._zero_ft()
            if not code:
                self._start[:] = self.raw.tcp_pose_base
                self._x_start[:] = self._R_start[:, 0]
                code = self._free_space()
            if not code:
                self._target[:] = self.limiter.last_command
                code = self._servo_phase(Phase.APPROACH, self._approach_tick, None)
            if not code:
                code = self._contact()
            if not code and self.config.task.retract_distance > 0.0:
                self._target[:] = self.limiter.last_command
                self._retract_dir[:] = self._normal
                self._retract_left = self.config.task.retract_distance
                duration = self.config.task.retract_distance / self.config.task.retract_speed
                code = self._servo_phase(Phase.RETRACT, self._retract_tick, duration)
        self._stop_arm()
        self.fault_phase = self.phase
        self.fault, self.phase = (int(code), Phase.FAULT) if code else (0, Phase.DONE)
        return int(code)

    def _begin(self, name: str) -> Recording:
        self._rec = self.record[name] = Recording(name)
        return self._rec

    def _free_space(self) -> int:
        p = self.plan
        self._begin("step")
        edges = ((p.step, p.step_hold), (0.0, p.step_hold))
        for value, hold in edges:
            code = self._servo_phase(Phase.SETTLE, self._free_tick(lambda t, v=value: v), hold)
            if code:
                return code
        self._begin("chirp")
        rate = (p.chirp_f1 - p.chirp_f0) / p.chirp_time

        def chirp(t: float) -> float:
            ramp = min(1.0, t / 0.5, max(0.0, (p.chirp_time - t) / 0.5))
            phase = 2.0 * math.pi * (p.chirp_f0 * t + 0.5 * rate * t * t)
            return p.chirp_amplitude * ramp * math.sin(phase)

        code = self._servo_phase(Phase.SETTLE, self._free_tick(chirp), p.chirp_time)
        if code:
            return code
        code = self._servo_phase(Phase.SETTLE, self._free_tick(lambda t: 0.0), 0.3)
        if not code:
            fits = [fit_servo_lag(*self.free_space_series(n), self.period)
                    for n in ("step", "chirp")]
            self.lag_estimate = max(f.delay.value for f in fits)
        return code

    def free_space_series(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(sent, measured) positions [m] along the start tool x of a free-space experiment."""
        a = self.record[name].arrays()
        x0 = self._start[:3]
        return (a["sent"][:, :3] - x0) @ self._x_start, (a["pose"][:, :3] - x0) @ self._x_start

    def _free_tick(self, offset):
        def tick(t: float) -> int:
            x = offset(t)
            self._target[:] = self._start
            self._target[:3] += x * self._x_start
            return self._tick(self._z_start, 0.0)
        return tick

    def _tick(self, force_dir: np.ndarray, tag: float) -> int:
        """Read -> force limits -> send ``_target`` -> record -> log -> period."""
        self._begin_period()
        code = self._read()
        if not code:
            code, _ = self.force_monitor.check(self.wrench_ext_base, force_dir)
            code = code or self._send(self._target)
            if not code:
                self._store(tag)
        code = self._log(code)
        return self._end_period(code)

    def _store(self, tag: float) -> None:
        r = self._rec
        r.sent.append(self.command_pose_base.copy())
        r.pose.append(self.state.tcp_pose_base.copy())
        r.speed.append(self.state.tcp_speed_base.copy())
        r.wrench.append(self.wrench_ext_base.copy())
        r.tag.append(tag)

    # --- contact ---------------------------------------------------------------------------
    def _contact(self) -> int:
        travel, force = self.approach_record.series()
        try:
            self.k_estimate = fit_contact_slope(travel, force).upper
        except ValueError:
            self.k_estimate = math.nan
        self._press_origin[:] = self.limiter.last_command
        self._press = 0.0
        self._normal[:] = -self._z_start
        self._begin("hold")
        f_d = self.config.controller.desired_force
        for i, fraction in enumerate(self.plan.hold_fractions):
            code = self._servo_phase(Phase.SETTLE, self._hold_tick(fraction * f_d, float(i)),
                                     self.plan.hold_time)
            if code:
                return code
        self._contact_plane()
        self._begin("slide")
        f_hold = self.plan.hold_fractions[-1] * f_d
        L, D = self.plan.slide_length, self.plan.slide_time
        for i, (axis, sign) in enumerate(((0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0))):
            u = self._tangents[axis]
            start = self._offset.copy()

            def profile(t: float, u=u, sign=sign, start=start) -> np.ndarray:
                return start + sign * L * 0.5 * (1.0 - math.cos(math.pi * min(t / D, 1.0))) * u

            code = self._servo_phase(Phase.FOLLOW, self._hold_tick(f_hold, float(i), profile), D)
            if code:
                return code
        return 0

    def _force_gain(self) -> float:
        """Integral force gain [m/(N s)]: crossover at 0.25 / delay for the approach's slope."""
        k = max(self.k_estimate, 1e3) if self.k_estimate > 0.0 else 5e4
        T = self.lag_estimate if self.lag_estimate > 0.0 else 0.2
        return 0.25 / (k * T)

    def _hold_tick(self, f_target: float, tag: float, offset=None):
        ki = self._force_gain()

        def tick(t: float) -> int:
            w, z = self.wrench_ext_base, self._z_start
            f = -float(w[:3] @ z)  # of the last tick (read at the start of _tick)
            self._press += ki * (f_target - f) * self.dt
            if offset is not None:
                self._offset[:] = offset(t)
            self._target[:] = self._press_origin
            self._target[:3] += self._press * z + self._offset
            return self._tick(self._normal, tag)
        return tick

    def _contact_plane(self) -> None:
        """The contact normal from the held force's direction; two tangents from tool x."""
        a = self.record["hold"].arrays()
        last = a["tag"] == float(len(self.plan.hold_fractions) - 1)
        f = a["wrench"][last, :3]
        f = f[len(f) // 2:].mean(axis=0)
        n = f / np.linalg.norm(f) if np.linalg.norm(f) > 0 else -self._z_start
        t1 = self._x_start - (self._x_start @ n) * n
        t1 /= np.linalg.norm(t1)
        self._normal[:] = n
        self._tangents = (t1, np.cross(n, t1))
