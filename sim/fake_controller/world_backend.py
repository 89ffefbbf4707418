"""The fake controller's door into the shared sim world (:mod:`ur_surface_sim.world`,
:mod:`ur_surface_sim.plant`).

:class:`WorldRobot` adapts one :class:`ur_surface_sim.plant.SimArm` of a
:class:`ur_surface_sim.world.World` to the
narrow :class:`~ur_surface_sim.fake_controller.backend.RobotBackend` the protocol layer drives. No
physics is
computed here: servo tracking, moves, stops, kinematics, contact, the F/T sensor and the injected
physics faults are the world's; this module only translates calls and copies the arm's reported
state (after the world's faults) into the controller's sample record.

The program (ur_rtde's control script) is the fake controller's: the adapter tells the arm when it
starts and stops so that the arm accepts or refuses motion exactly as the mock driver's arm does.
The robot-side RTDE watchdog is the controller's too (it watches RTDE input packages), so the
arm's own kick-based watchdog is left disarmed.
"""

from __future__ import annotations

import numpy as np

from ur_surface_sim.fake_controller.backend import ArmSample
from ur_surface_sim.fake_controller.motions import GAIN, LOOKAHEAD_TIME, MotionGenerator
from ur_surface_sim.plant import Motion, SimArm
from ur_surface_sim.world import World


class WorldRobot:
    """One arm of the shared world behind one fake controller address."""

    def __init__(self, world: World, name: str) -> None:
        self.world = world
        self.name = name
        self.arm: SimArm = world.arm(name)
        self.link = world.link(name)  #: the world's link-fault state (connection_lost)
        # the controller owns the program: no script runs until ur_rtde uploads one
        self.arm.stop_program("no program loaded")
        self.motions = MotionGenerator(self.arm)  #: moveJ, speedL, forceMode
        self.payload = self.arm.payload  #: the real tool's mass and the compensated one
        self._t_cycle = world.t
        self.teaching = False  #: teach mode (freedrive) is on
        self.ft_frozen = False  #: a sensor fault: the F/T reading stays at its first value
        self._ft_first: tuple[np.ndarray, np.ndarray] | None = None

    def cycle(self) -> None:
        """Once per controller cycle, before the world steps: the active generator's target."""
        t = self.world.t
        dt, self._t_cycle = t - self._t_cycle, t
        gen = self.motions
        if not gen.active:
            return
        if not self.arm.program_running:
            gen.stop()
            return
        # the generators run in the program's time, slowed by the speed slider
        target = gen.step((dt if dt > 0.0 else 0.002) * self.arm.speed_scaling)
        if target is not None:
            self.arm.servo_l(target, LOOKAHEAD_TIME, GAIN)

    # program --------------------------------------------------------------------------------
    def program_started(self) -> bool:
        return bool(self.arm.start_program())

    def program_stopped(self, reason: str) -> None:
        self.arm.stop_program(reason)

    # commands -------------------------------------------------------------------------------
    def servo_l(self, target_pose_base: np.ndarray, lookahead_time: float, gain: float) -> None:
        self.motions.stop()
        self.arm.servo_l(target_pose_base, lookahead_time, gain)

    def move_l(self, target_pose_base: np.ndarray, speed: float, acceleration: float) -> None:
        self.motions.stop()
        self.arm.move_l(target_pose_base, speed, acceleration)

    def move_j(self, q_target: np.ndarray, speed: float, acceleration: float) -> None:
        if self.arm.program_running:
            self.motions.move_j(q_target, speed, acceleration)

    def speed_l(self, xd_base: np.ndarray, acceleration: float) -> None:
        if self.arm.program_running:
            self.motions.speed_l(xd_base, acceleration)

    def force_mode(self, frame_base: np.ndarray, selection: np.ndarray, wrench: np.ndarray,
                   mode: int, limits: np.ndarray) -> None:
        if self.arm.program_running:
            self.motions.force_mode(frame_base, selection, wrench, mode, limits)

    def force_mode_stop(self) -> None:
        if self.motions.kind == "force":
            self.motions.stop()

    def set_payload(self, mass: float, cog_flange: np.ndarray) -> None:
        self.payload.set_compensated(mass, cog_flange)

    def set_speed_slider(self, fraction: float) -> None:
        """The teach pendant's speed slider (0..1): every motion of the program slows down."""
        self.arm.set_speed_slider(fraction)

    def teach_mode(self, on: bool) -> None:
        self.teaching = bool(on)
        if on:
            self.motions.stop()

    def hand_move(self, pose_base: np.ndarray, speed: float = 0.05) -> bool:
        """In teach mode: somebody moves the tool by hand to ``pose_base`` (a linear move at
        ``speed`` [m/s]); refused outside teach mode, as a real arm's brakes hold it."""
        if not self.teaching:
            return False
        return bool(self.arm.move_l(pose_base, speed, 0.5))

    def stop(self, deceleration: float) -> None:
        self.motions.stop()
        self.arm.servo_stop(deceleration)

    def motion_done(self) -> bool:
        if self.motions.active:
            return False
        arm = self.arm
        if arm.motion == Motion.SERVO:  # a generator's last target: done when at rest there
            return float(np.abs(arm.tcp_speed_base).max()) < 1e-4
        return arm.motion == Motion.IDLE

    def zero_ft_sensor(self) -> None:
        self.arm.ft.zero()
        self.payload.zero(self.arm)

    def set_tcp(self, tcp_offset_flange: np.ndarray) -> None:
        self.arm.set_tcp(tcp_offset_flange)

    def unlock_protective_stop(self) -> bool:
        return bool(self.arm.unlock_protective_stop())

    # state ----------------------------------------------------------------------------------
    def read(self, out: ArmSample) -> None:
        arm = self.arm
        rep = arm.reported
        out.q[:] = rep.actual_q
        out.qd[:] = rep.actual_qd
        out.target_q[:] = rep.target_q
        out.target_qd[:] = rep.target_qd
        out.tcp_pose_base[:] = rep.actual_TCP_pose
        out.tcp_speed_base[:] = rep.actual_TCP_speed
        out.target_tcp_pose_base[:] = rep.target_TCP_pose
        out.tcp_force_base[:] = rep.actual_TCP_force
        out.ft_raw_wrench[:] = rep.ft_raw_wrench
        self.payload.apply(arm, out.tcp_force_base, out.ft_raw_wrench)
        if self.ft_frozen:
            if self._ft_first is None:
                self._ft_first = (out.tcp_force_base.copy(), out.ft_raw_wrench.copy())
            out.tcp_force_base[:], out.ft_raw_wrench[:] = self._ft_first
        out.robot_mode = rep.robot_mode
        out.safety_status_bits = rep.safety_status_bits
        out.arm_runtime_state = rep.runtime_state
        out.speed_scaling = arm.speed_scaling
