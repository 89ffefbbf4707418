"""What the protocol layer needs from one simulated arm: the narrow interface to the sim world.

The fake controller (:mod:`ur_surface_sim.fake_controller.controller`) speaks RTDE and emulates
ur_rtde's
control script; everything physical (servo tracking, kinematics, contact, F/T sensor, safety
stops raised by the physics) lives behind :class:`RobotBackend`, implemented once over the shared
sim world by :class:`ur_surface_sim.fake_controller.world_backend.WorldRobot`. The protocol layer
never
computes physics.

:class:`ArmSample` is the preallocated record a backend fills every controller cycle.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from ur_surface.drivers.base import RobotMode, RuntimeState, SafetyBit


def _z6() -> np.ndarray:
    return np.zeros(6)


@dataclass(slots=True)
class ArmSample:
    """One controller-cycle sample of an arm (all arrays owned by the record, filled in place).

    Frames: poses and speeds in the robot's base frame at its TCP (UR convention: position [m] +
    rotation vector [rad]); ``tcp_force_base`` is UR's ``actual_TCP_force`` (wrench on the tool,
    base axes, payload-compensated and zeroed by zeroFtSensor); ``ft_raw_wrench`` the sensor's
    raw reading.
    """

    q: np.ndarray = field(default_factory=_z6)  #: (6,) actual joint positions [rad]
    qd: np.ndarray = field(default_factory=_z6)  #: (6,) actual joint speeds [rad/s]
    target_q: np.ndarray = field(default_factory=_z6)  #: (6,) [rad]
    target_qd: np.ndarray = field(default_factory=_z6)  #: (6,) [rad/s]
    tcp_pose_base: np.ndarray = field(default_factory=_z6)  #: (6,) [m, rad rotvec]
    tcp_speed_base: np.ndarray = field(default_factory=_z6)  #: (6,) [m/s, rad/s]
    target_tcp_pose_base: np.ndarray = field(default_factory=_z6)  #: (6,) [m, rad rotvec]
    target_tcp_speed_base: np.ndarray = field(default_factory=_z6)  #: (6,) [m/s, rad/s]
    tcp_force_base: np.ndarray = field(default_factory=_z6)  #: (6,) [N, Nm], base axes
    ft_raw_wrench: np.ndarray = field(default_factory=_z6)  #: (6,) [N, Nm]
    robot_mode: int = int(RobotMode.RUNNING)  #: :class:`RobotMode`
    safety_status_bits: int = int(SafetyBit.NORMAL)  #: :class:`SafetyBit` flags
    #: the arm's view of the program (the world may stop it: faults, runtime errors)
    arm_runtime_state: int = int(RuntimeState.STOPPED)
    speed_scaling: float = 1.0  #: the speed slider (0..1) the program's motions run at


class RobotBackend(Protocol):
    """One arm of the sim world, as the emulated control script drives it.

    Motion calls return at once; the controller polls :meth:`motion_done` for blocking commands
    (moveL, stopL, servoStop). All poses are base frame at the TCP.
    """

    name: str

    def program_started(self) -> bool:
        """The control program starts: the arm accepts motion. False if a stop holds it."""

    def program_stopped(self, reason: str) -> None:
        """The control program ended: the arm comes to rest and refuses motion."""

    def servo_l(self, target_pose_base: np.ndarray, lookahead_time: float, gain: float) -> None:
        """Track ``target_pose_base`` (6,) with servoL's lookahead filter [s] and gain [-]."""

    def move_l(self, target_pose_base: np.ndarray, speed: float, acceleration: float) -> None:
        """Start a linear move to ``target_pose_base`` (6,); speed [m/s], acceleration [m/s^2]."""

    def move_j(self, q_target: np.ndarray, speed: float, acceleration: float) -> None:
        """Start a joint-interpolated move to ``q_target`` (6,) [rad]; [rad/s], [rad/s^2]."""

    def speed_l(self, xd_base: np.ndarray, acceleration: float) -> None:
        """Move the TCP at the twist ``xd_base`` (6,) [m/s, rad/s], base axes, until stopped."""

    def force_mode(self, frame_base: np.ndarray, selection: np.ndarray, wrench: np.ndarray,
                   mode: int, limits: np.ndarray) -> None:
        """UR force mode: compliant along the selected axes of the task frame."""

    def force_mode_stop(self) -> None:
        """Leave force mode (the arm then holds its pose)."""

    def set_payload(self, mass: float, cog_flange: np.ndarray) -> None:
        """The payload the controller compensates: mass [kg], CoG (3,) [m], flange frame."""

    def teach_mode(self, on: bool) -> None:
        """Hand guiding (freedrive) on or off."""

    def cycle(self) -> None:
        """Once per controller cycle while the program runs (motion generators)."""

    def stop(self, deceleration: float) -> None:
        """Bring the arm to rest decelerating at ``deceleration`` [m/s^2] (stopL / servoStop)."""

    def motion_done(self) -> bool:
        """True when no move or stop is in progress (the arm holds its pose)."""

    def zero_ft_sensor(self) -> None:
        """Later force readings are relative to the current one."""

    def set_tcp(self, tcp_offset_flange: np.ndarray) -> None:
        """Set the TCP (6,) [m, rad rotvec] in the flange frame."""

    def unlock_protective_stop(self) -> bool:
        """Clear a latched protective stop; False if another stop still holds the arm."""

    def read(self, out: ArmSample) -> None:
        """Fill ``out`` with the arm's current state."""


class World(Protocol):
    """The shared sim world: all arms advance together (:class:`ur_surface_sim.world.World`)."""

    t: float  #: world time since start [s]

    def advance(self, dt: float) -> None:
        """Step every arm, surface and contact by ``dt`` [s]."""
