"""URSim-free mock driver: the :class:`Driver` interface over one arm of an in-process sim world.

``MockDriver(world, robot_name, servo, paced=False)`` is a thin adapter: every call goes to the
world's :class:`ur_surface_sim.plant.SimArm` (the same per-robot API the protocol-level fake
controller
uses), so the physics is written once in :mod:`ur_surface_sim`. Time is world time:

- unpaced (default): :meth:`wait_period` advances the world by one control period at once, so a
  closed loop runs as fast as the CPU allows, deterministically for a given seed;
- ``paced=True``: the world is advanced by one period and then the call blocks until one period
  of real time has passed since :meth:`init_period` (as on hardware);
- ``advance_world=False``: this driver never advances the world; somebody else does (a second
  driver in lock step, e.g. the plate script run from a world step hook). ``wait_period`` then
  only waits (paced) or returns at once (unpaced).

Blocking calls (:meth:`move_l`) advance the world one period at a time until the motion ends
(paced: in real time), running the world's step hooks, so another robot keeps moving.

The robot-side watchdog is emulated in world time: it is armed at ``servo.
watchdog_min_frequency`` by the first :meth:`kick_watchdog` (as the RTDE driver arms it before
following); if world time runs more than one watchdog period past the last kick, the arm stops
its program (``runtime_state`` STOPPED, ``servo_l`` returns False). Blocking calls suspend it.

What it does NOT model: RTDE transport (sockets, recipes, package loss other than the injected
faults), the control script's register handshake (see the fake controller), dashboard commands,
arm dynamics (the arm is stiff-position controlled; contact does not deflect it), payload and
gravity compensation errors, speed scaling / reduced mode, self-collision and collisions with
the cell, the reaction force on the robot carrying a surface, temperature drift of the F/T
bias, joint-level servo errors, the 8 ms-ish transport latency of a real RTDE link.
"""

from __future__ import annotations

import time

import numpy as np

from ur_surface.drivers.base import (
    ConnectionLostError,
    Driver,
    DriverError,
    RobotState,
    ServoSettings,
)
from ur_surface_sim.plant import ArmState, Motion, SimArm
from ur_surface_sim.world import World

#: moveL gives up (returns False) after this many times the nominal duration + 5 s.
_MOVE_TIMEOUT_FACTOR = 3.0


class MockDriver(Driver):
    """The :class:`Driver` boundary over ``world.arm(robot_name)``; see the module docstring."""

    def __init__(
        self,
        world: World,
        robot_name: str,
        servo: ServoSettings,
        paced: bool = False,
        advance_world: bool = True,
    ) -> None:
        super().__init__(servo)
        self.world = world
        self.arm: SimArm = world.arm(robot_name)
        self.link = world.link(robot_name)
        self.paced = paced
        self.advance_world = advance_world
        self._watchdog_armed = False
        self._t_world_start = world.t
        self._disconnected = False
        # per-tick constants (ServoSettings is frozen)
        self._period = servo.period
        self._half_period = 0.5 * servo.period
        self._lookahead_time = servo.lookahead_time
        self._gain = servo.gain
        self._i_speed_scaling = ArmState.SLICES["speed_scaling"].start
        # like ur_rtde's RTDEControlInterface: (re)start the control script when it is not
        # running; refused while a safety stop or power-off holds the arm (servo_l then fails)
        if not self.arm.program_running:
            self.arm.start_program()

    # --- helpers ---------------------------------------------------------------------------
    def _check(self) -> None:
        if self._disconnected:
            raise DriverError(f"mock driver for {self.arm.name!r} is closed")
        if self.link.connection_lost:
            raise ConnectionLostError(f"connection to {self.arm.name!r} lost (injected)")

    def _step_one_period(self, t_real_start: float) -> None:
        """Advance the world by one period (if we own the clock); pace in real time if asked."""
        if self.advance_world:
            self.world.advance(self.servo.period)
        if self.paced:
            Driver._wait_period(self, t_real_start)

    # --- Driver hooks ----------------------------------------------------------------------
    def _read_state(self, out: RobotState) -> None:
        if self._disconnected or self.link.connection_lost:
            self._check()  # raises
        r = self.arm.reported
        ts, mode, safety_bits, runtime, status_bits, _ = r.status_fields()
        out.timestamp = ts
        out.tcp_pose_base[:] = r.actual_TCP_pose
        out.tcp_speed_base[:] = r.actual_TCP_speed
        out.tcp_force_base[:] = r.actual_TCP_force
        out.q[:] = r.actual_q
        out.qd[:] = r.actual_qd
        out.robot_mode = int(mode)
        out.safety_status_bits = int(safety_bits)
        out.runtime_state = int(runtime)
        out.robot_status_bits = int(status_bits)
        out.ft_raw_wrench[:] = r.ft_raw_wrench
        out.speed_scaling = r.vec[self._i_speed_scaling]

    def _set_payload(self, mass: float, cog_flange: np.ndarray) -> None:
        """The arm's compensated payload (reported; the mock's F/T reading carries no gravity)."""
        self._check()
        self.arm.payload.set_compensated(mass, cog_flange)

    def _servo_l(self, target_pose_base: np.ndarray) -> bool:
        if self._disconnected or self.link.connection_lost:
            self._check()  # raises
        return self.arm.servo_l(target_pose_base, self._lookahead_time, self._gain)

    def _servo_stop(self, deceleration: float) -> None:
        self._check()
        self.arm.servo_stop(deceleration)

    def _move_l(self, pose_base: np.ndarray, speed: float, acceleration: float) -> bool:
        self._check()
        if not self.advance_world and not self.paced:
            raise DriverError("move_l on a driver that does not advance the world must be paced")
        arm = self.arm
        if not arm.move_l(pose_base, speed, acceleration):
            return False
        arm.suspend_watchdog(True)
        try:
            nominal = arm._mv_len / speed + speed / acceleration
            deadline = self.world.t + _MOVE_TIMEOUT_FACTOR * nominal + 5.0
            while arm.motion == Motion.MOVE and self.world.t < deadline:
                self._check()
                self._step_one_period(time.perf_counter())
        finally:
            arm.suspend_watchdog(False)
        return arm.motion == Motion.IDLE and arm.program_running

    def _zero_ft_sensor(self) -> None:
        self._check()
        self.arm.zero_ft_sensor()

    def _set_tcp(self, tcp_offset_flange: np.ndarray) -> None:
        self._check()
        if tcp_offset_flange.shape != (6,) or not np.all(np.isfinite(tcp_offset_flange)):
            raise ValueError(f"set_tcp: expected a finite (6,) pose, got {tcp_offset_flange!r}")
        self.arm.set_tcp(tcp_offset_flange)

    def _kick_watchdog(self) -> None:
        if self._disconnected or self.link.connection_lost:
            self._check()  # raises
        if not self._watchdog_armed:
            self.arm.set_watchdog(self.servo.watchdog_min_frequency)
            self._watchdog_armed = True
        self.arm.kick_watchdog()

    def _stop_script(self) -> None:
        self._check()
        self.arm.stop_program("stopScript")
        self.arm.set_watchdog(0.0)  # the script (and its watchdog) ended
        self._watchdog_armed = False

    def _disconnect(self) -> None:
        self._disconnected = True

    def _read_truth(self, normal_base_out: np.ndarray) -> bool:
        return self.world.true_normal(self.arm.name, normal_base_out)

    # --- period timing in world time -------------------------------------------------------
    def _init_period(self) -> float:
        self._t_world_start = self.world.t
        return time.perf_counter()

    def _wait_period(self, t_start: float) -> None:
        # one period of world time after init_period (never more: no catch-up bursts)
        world = self.world
        if self.advance_world and world.t < self._t_world_start + self._half_period:
            world.advance(self._period)
        if self.paced:
            Driver._wait_period(self, t_start)
