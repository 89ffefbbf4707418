"""One simulated UR arm's commands and status (:class:`SimArm`); see :mod:`ur_surface_sim.plant`."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ur_surface.drivers.base import RobotMode, RobotStatusBit, RuntimeState, SafetyBit
from ur_surface.kinematics import URKinematics
from ur_surface_sim.contact import FtSensor
from ur_surface_sim.kinematics import pose_to_se3
from ur_surface_sim.params import FtParams, PlantParams, RobotParams, resolved_robot
from ur_surface_sim.plant.motion import ArmMotion
from ur_surface_sim.plant.payload import Payload
from ur_surface_sim.plant.state import _Q_IN, _Q_OUT, ArmState, Motion, SafetyMode

__all__ = ["SimArm"]

_RUNNING_BITS = int(RobotStatusBit.POWER_ON | RobotStatusBit.PROGRAM_RUNNING)
_SERVO = Motion.SERVO


class SimArm(ArmMotion):
    """One simulated UR arm in a :class:`ur_surface_sim.world.World` (base frame = UR's base
    frame), of the model ``robot.model`` (its DH table, joint and speed limits, from
    :mod:`ur_surface.robot_models`; the UR5e where null).

    Commands return ``True`` when accepted, ``False`` when the controller would refuse them
    (program not running, safety stop active, target out of reach or beyond a joint limit: the
    latter two also trigger a protective stop). The world advances it with
    :meth:`step_motion`. Time is world time [s].

    The truth is in :attr:`state` (an :class:`ArmState` whose views *are* the arm's working
    arrays: ``q``, ``qd``, ``tcp_pose_base``, ...); what a client reads is :attr:`reported`
    (the truth after link faults, written by the world).
    """

    def __init__(
        self, robot: RobotParams, plant: PlantParams, ft: FtSensor | None = None
    ) -> None:
        robot = resolved_robot(robot, plant)
        self.name = robot.name
        self.params = plant
        #: the F/T sensor model (noise-free, unbiased unless given)
        self.ft = ft if ft is not None else FtSensor(
            FtParams(force_noise_std=0.0, torque_noise_std=0.0, bias=(0.0,) * 6),
            np.random.default_rng(0),
        )
        self.base_pose_world = np.array(robot.base_pose_world, dtype=float)
        self.M_base_world = pose_to_se3(self.base_pose_world)  #: base frame in the world
        self._init_kinematics(robot, plant)
        self._init_record(robot)
        self._init_motion(plant)
        self._init_status()
        self.set_tcp(np.array(robot.tcp_offset_flange, dtype=float))
        self.target_pose[:] = self.tcp_pose_base
        self._write_state()

    def _init_kinematics(self, robot: RobotParams, plant: PlantParams) -> None:
        """The pinocchio model with the tool tip frame, joint limits, live frame references."""
        q_min, q_max, qd_max = plant.limits(robot.model)
        self.kin = URKinematics(robot.model, q_min, q_max)
        self.model = self.kin.spec.name  #: the arm model, e.g. "ur5e"
        self._q_min = list(q_min)
        self._q_max = list(q_max)
        self._q_limits = tuple(zip(self._q_min, self._q_max, strict=True))
        self._ik_damping = plant.ik_damping
        self._reach_tolerance = plant.reach_tolerance
        self._qd_max = list(qd_max)
        self._qd_max_min = min(self._qd_max)
        # the tool tip (contact point) is one more frame of the model
        self.tool_tip_flange = np.array(robot.tool_tip_flange, dtype=float)
        model = self.kin.model
        fl = model.frames[self.kin.flange_id]
        self.tip_id = model.addFrame(
            pin.Frame("tool_tip", fl.parentJoint, self.kin.flange_id,
                      fl.placement * pin.SE3(np.eye(3), self.tool_tip_flange),
                      pin.FrameType.OP_FRAME)
        )
        self.kin.data = data = model.createData()
        self._model, self._data = model, data
        self._tcp_id = self.kin.tcp_id
        # live references into pinocchio's data (updated in place by every FK call)
        self._M_tcp = data.oMf[self._tcp_id]
        self._tcp_t = self._M_tcp.translation
        self._tcp_R = self._M_tcp.rotation
        self.flange_base = data.oMf[self.kin.flange_id]  #: flange placement, base (live)
        self.tip_pos_base = data.oMf[self.tip_id].translation  #: tool tip, base [m] (live)

    def _init_record(self, robot: RobotParams) -> None:
        """The truth and reported records; the working arrays are views into the truth."""
        self.state = ArmState()  #: truth record, refreshed every step
        self.reported = ArmState()  #: what a client reads (truth after injected faults)
        st = self.state
        self.ft.raw = st.ft_raw_wrench  # the sensor writes its raw reading into the record
        self.ft.attach(self)  # its force errors follow this arm's flange, twist and time
        self.q_cmd = st.servo_q_cmd  #: IK of the current target [rad]
        self.q1 = st.target_q  #: lookahead stage [rad]
        self.q = st.actual_q  #: actual joint positions [rad]
        self.qd1 = st.target_qd  #: [rad/s]
        self.qd = st.actual_qd  #: [rad/s]
        self.tcp_pose_base = st.actual_TCP_pose  #: (6,) [m, rad rotvec], base
        self.tcp_speed_base = st.actual_TCP_speed  #: (6,) [m/s, rad/s], base axes
        self.target_pose = st.target_TCP_pose  #: last servoL / moveL target (6,), base, TCP
        self._target_pos, self._target_rot = self.target_pose[:3], self.target_pose[3:]
        self._pose_pos, self._pose_rot = self.tcp_pose_base[:3], self.tcp_pose_base[3:]
        self._q_in = st.vec[_Q_IN].reshape(3, 6)
        self._q_out = st.vec[_Q_OUT].reshape(4, 6)
        self._tmp46 = np.zeros((4, 6))
        self._phi = np.zeros((4, 3))
        self._phi_key = (0.0, 0.0)
        self._phi_dt = 0.0  # dt of the cached filter matrix (0: recompute at the next step)
        self._q_prev = np.zeros(6)
        self._dq = np.zeros(6)
        self.q_init = np.array(robot.q_init, dtype=float)
        self.q_cmd[:] = self.q1[:] = self.q[:] = self.q_init

    def _init_motion(self, plant: PlantParams) -> None:
        """Servo and moveL state (idle at the start)."""
        self.t = 0.0  #: world time of the last step [s]
        self._M_target = pin.SE3.Identity()  # servo / move target, base, at the TCP
        self.lookahead_time = 0.1
        self.gain = 300.0
        self.motion = Motion.IDLE
        self._moving = False  # velocities non-zero (not yet zeroed after the last motion)

        # moveL trajectory
        self._mv_p0 = np.zeros(3)
        self._mv_dp = np.zeros(3)
        self._mv_R0 = np.eye(3)
        self._mv_w = np.zeros(3)
        self._mv_len = 0.0
        self._mv_s = 0.0
        self._mv_v = 0.0
        self._mv_speed = 0.1
        self._mv_acc = 0.5
        self._stop_decel = plant.stop_deceleration
        #: the teach pendant's speed slider (0..1): the program's motions run in time scaled
        #: by it (RTDE ``speed_scaling`` / ``target_speed_fraction``)
        self.speed_scaling = 1.0

    def _init_status(self) -> None:
        """Contact results, controller status (running, normal) and the watchdog (unarmed)."""
        # contact results (written by the world's contact step)
        self.wrench_true_base = np.zeros(6)  #: environment -> tool wrench at the TCP, base axes
        self.true_normal_base = np.full(3, np.nan)  #: outward normal at the contact, base axes
        self.in_contact = False
        #: the installation's payload (what setPayload changes) against the real tool
        self.payload = Payload()
        self.pushing = False  #: a hand pushes the tool (:meth:`push`)
        self._push_flange = np.zeros(3)
        self._push_until = 0.0

        # status
        self.robot_mode = int(RobotMode.RUNNING)
        self.safety_mode = int(SafetyMode.NORMAL)
        self.safety_status_bits = int(SafetyBit.NORMAL)
        self.runtime_state = int(RuntimeState.PLAYING)
        self.robot_status_bits = _RUNNING_BITS
        self.fault_reason = ""  #: why the arm last stopped ("" when it has not)
        self._accepting = True  # program running and no stop: motion commands accepted

        # watchdog (armed by set_watchdog)
        self.watchdog_min_frequency = 0.0
        self._watchdog_period = math.inf
        self._watchdog_last = 0.0
        self._watchdog_suspended = False

    # --- status ----------------------------------------------------------------------------
    def _update_accepting(self) -> None:
        self._accepting = (
            self.runtime_state == RuntimeState.PLAYING
            and self.safety_mode == SafetyMode.NORMAL
            and self.robot_mode == RobotMode.RUNNING
        )

    @property
    def program_running(self) -> bool:
        """True when the control script runs and no safety stop holds the arm."""
        return self._accepting

    def _begin_stop(self, deceleration: float) -> None:
        self._update_accepting()
        if self.motion != Motion.IDLE:
            self.motion = Motion.STOPPING
            self._stop_decel = max(float(deceleration), 1e-3)

    def protective_stop(self, reason: str) -> None:
        """Enter a protective stop (latched until :meth:`unlock_protective_stop`)."""
        if self.safety_mode == SafetyMode.PROTECTIVE_STOP:
            return
        self.fault_reason = reason
        self.safety_mode = int(SafetyMode.PROTECTIVE_STOP)
        self.safety_status_bits = int(SafetyBit.PROTECTIVE_STOP)
        self.runtime_state = int(RuntimeState.PAUSED)
        self.robot_status_bits = int(RobotStatusBit.POWER_ON)
        self._begin_stop(self.params.stop_deceleration)

    def safeguard_stop(self, reason: str = "safeguard stop") -> None:
        """Enter a safeguard stop (until :meth:`release_safeguard`; the program stays paused)."""
        self.fault_reason = reason
        self.safety_mode = int(SafetyMode.SAFEGUARD_STOP)
        self.safety_status_bits = int(SafetyBit.SAFEGUARD_STOP)
        self.runtime_state = int(RuntimeState.PAUSED)
        self.robot_status_bits = int(RobotStatusBit.POWER_ON)
        self._begin_stop(self.params.stop_deceleration)

    def release_safeguard(self) -> None:
        """The safeguard input is reset: safety back to normal, the program stays paused."""
        if self.safety_mode == SafetyMode.SAFEGUARD_STOP:
            self.safety_mode = int(SafetyMode.NORMAL)
            self.safety_status_bits = int(SafetyBit.NORMAL)

    def emergency_stop(self, reason: str = "robot emergency stop") -> None:
        """Robot e-stop: arm power off, program stopped (latched)."""
        self.fault_reason = reason
        self.safety_mode = int(SafetyMode.ROBOT_EMERGENCY_STOP)
        self.safety_status_bits = int(SafetyBit.ROBOT_EMERGENCY_STOP | SafetyBit.EMERGENCY_STOP)
        self.runtime_state = int(RuntimeState.STOPPED)
        self.robot_mode = int(RobotMode.POWER_OFF)
        self.robot_status_bits = 0
        self._begin_stop(self.params.stop_deceleration)

    def stop_program(self, reason: str = "program stopped") -> None:
        """The control script ends (stopScript, watchdog, runtime error); the arm stops."""
        if self.runtime_state == RuntimeState.STOPPED:
            return
        self.fault_reason = reason
        self.runtime_state = int(RuntimeState.STOPPED)
        self.robot_status_bits &= ~int(RobotStatusBit.PROGRAM_RUNNING)
        self._begin_stop(self.params.stop_deceleration)

    def unlock_protective_stop(self) -> bool:
        """Clear a protective stop once the arm is at rest (the program stays stopped)."""
        if self.safety_mode != SafetyMode.PROTECTIVE_STOP or self.motion != Motion.IDLE:
            return False
        self.safety_mode = int(SafetyMode.NORMAL)
        self.safety_status_bits = int(SafetyBit.NORMAL)
        self.runtime_state = int(RuntimeState.STOPPED)
        self._update_accepting()
        return True

    def start_program(self) -> bool:
        """(Re)start the control script; refused during a safety stop or with power off."""
        if self.safety_mode != SafetyMode.NORMAL or self.robot_mode != RobotMode.RUNNING:
            return False
        self.runtime_state = int(RuntimeState.PLAYING)
        self.robot_status_bits = _RUNNING_BITS
        self.fault_reason = ""
        self._watchdog_last = self.t
        self._update_accepting()
        return True

    # --- commands --------------------------------------------------------------------------
    def servo_l(self, target_pose_base: np.ndarray, lookahead_time: float, gain: float) -> bool:
        """Stream one servoL target (6,) [m, rad rotvec], base frame, at the TCP.

        A non-finite target stops the program (the controller would raise a runtime error).
        Reach and joint limits are checked when the target is tracked (next step).
        """
        if not self._accepting:
            return False
        tp = self.target_pose
        tp[:] = target_pose_base
        if not math.isfinite(sum(tp.tolist())):
            self.stop_program("servoL target is not finite")
            return False
        M = self._M_target  # updated in place (no SE3 allocated per tick)
        M.rotation = pin.exp3(self._target_rot)
        M.translation = self._target_pos
        if lookahead_time != self.lookahead_time or gain != self.gain:
            self.lookahead_time = lookahead_time
            self.gain = gain
            self._phi_dt = 0.0  # the lookahead filter changed
        if self.motion is not _SERVO:
            if self.motion == Motion.IDLE:
                self.q1[:] = self.q
            self.q_cmd[:] = self.q1
            self.motion = Motion.SERVO
        return True

    def servo_stop(self, deceleration: float = 10.0) -> bool:
        """Stop servoing / moving, decelerating the TCP at ``deceleration`` [m/s^2]."""
        if self.motion in (Motion.SERVO, Motion.MOVE):
            self._begin_stop(deceleration)
        return True

    def move_l(self, pose_base: np.ndarray, speed: float, acceleration: float) -> bool:
        """Start a linear move (trapezoidal profile along the line and the rotation geodesic).

        The target is checked first: out of reach or beyond a joint limit -> protective stop and
        False. ``speed`` [m/s] and ``acceleration`` [m/s^2] apply to the path length
        ``|dp| + 0.1 m * |dtheta|``. Poll :attr:`motion` (``Motion.MOVE`` while moving).
        """
        if not self._accepting:
            return False
        pose = np.asarray(pose_base, dtype=float)
        if pose.shape != (6,) or not np.all(np.isfinite(pose)) or speed <= 0 or acceleration <= 0:
            return False
        M_target = pose_to_se3(pose)
        q_goal, dp, dr = self.kin.ik(M_target, self.q, iterations=100, damping=1e-6)
        self._update_kinematics()  # restore the data to the actual q
        if dp > self.params.reach_tolerance or dr > self.params.reach_tolerance_rot:
            self.protective_stop(f"moveL target out of reach (residual {dp * 1e3:.1f} mm)")
            return False
        if not self._within_limits(q_goal):
            self.protective_stop("moveL target beyond a joint limit")
            return False
        self._mv_p0[:] = self._tcp_t
        self._mv_dp[:] = M_target.translation - self._tcp_t
        self._mv_R0[:] = self._tcp_R
        self._mv_w[:] = pin.log3(self._tcp_R.T @ M_target.rotation)
        self._mv_len = float(np.linalg.norm(self._mv_dp) + 0.1 * np.linalg.norm(self._mv_w))
        self._mv_s = 0.0
        self._mv_v = 0.0
        self._mv_speed = float(speed)
        self._mv_acc = float(acceleration)
        self.target_pose[:] = pose
        self.q_cmd[:] = self.q
        self.motion = Motion.MOVE if self._mv_len > 1e-9 else Motion.IDLE
        return True

    def set_tcp(self, tcp_offset_flange: np.ndarray) -> None:
        """Set the TCP (6,) [m, rad rotvec] in the flange frame; the reported pose follows."""
        self.kin.set_tcp(np.asarray(tcp_offset_flange, dtype=float))
        self._update_kinematics()
        if self.motion == Motion.IDLE:
            self.target_pose[:] = self.tcp_pose_base

    def zero_ft_sensor(self) -> bool:
        """zeroFtSensor: later force readings are relative to the current one."""
        self.ft.zero()
        return True

    def set_speed_slider(self, fraction: float) -> None:
        """The speed slider at ``fraction`` (0..1, clipped): servoL, moveL and the controller's
        other motions run slower by this factor from now on (stops do not: they are safety's).
        """
        value = min(max(float(fraction), 0.0), 1.0) if math.isfinite(fraction) else 1.0
        if value != self.speed_scaling:
            self.speed_scaling = value
            self._phi_dt = 0.0  # the servo filter's time constant changed

    def push(self, force_flange: np.ndarray, until: float) -> None:
        """A hand pushes the tool tip with ``force_flange`` (3,) [N], flange axes, until world
        time ``until`` [s]: it adds to the environment's wrench on the tool (what the F/T
        sensor reads)."""
        self._push_flange[:] = force_flange
        self._push_until = float(until)
        self.pushing = True

    def apply_push(self, t: float, zero_first: bool) -> None:
        """Add the push to :attr:`wrench_true_base` (at the TCP, base axes) at world time ``t``;
        ``zero_first``: no contact step wrote the wrench this step (an arm without surfaces)."""
        if zero_first:
            self.wrench_true_base.fill(0.0)
        if t >= self._push_until:
            self.pushing = False
            return
        f = self.flange_base.rotation @ self._push_flange
        r = np.asarray(self.tip_pos_base) - self.tcp_pose_base[:3]
        self.wrench_true_base[:3] += f
        self.wrench_true_base[3:] += np.cross(r, f)

    def set_watchdog(self, min_frequency: float) -> None:
        """Arm the watchdog: stop the program if not kicked within ``1/min_frequency`` [s].

        ``min_frequency <= 0`` disarms it.
        """
        self.watchdog_min_frequency = float(min_frequency)
        self._watchdog_period = 1.0 / min_frequency if min_frequency > 0 else math.inf
        self._watchdog_last = self.t

    def kick_watchdog(self) -> None:
        self._watchdog_last = self.t

    def suspend_watchdog(self, suspended: bool) -> None:
        """While suspended (a blocking call in progress) the watchdog does not fire."""
        self._watchdog_suspended = suspended
        self._watchdog_last = self.t
