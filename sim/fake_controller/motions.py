"""The fake controller's motion generators for moveJ, speedL and forceMode.

servoL and moveL are the sim arm's own motions (:class:`ur_surface_sim.plant.SimArm`); these
three are generated here, one controller cycle at a time, and handed to the arm as servo targets
with a short lookahead (``lookahead_time`` 0.03 s, gain 2000: the stiffest servo UR allows), so the
arm's reach checks, joint limits, speed limits and contact model apply to them as to any motion.

- **moveJ** (URScript ``movej``): joint-space interpolation from the current joints to the
  target, a trapezoidal profile on the leading joint (``speed`` [rad/s], ``acceleration``
  [rad/s^2]); all joints start and stop together, so the TCP path is the image of a straight
  line in joint space (not a line in Cartesian space). A target beyond a joint limit raises a
  protective stop, as the controller's joint-limit check does.
- **speedL** (``speedl``): the TCP twist ramps to ``xd`` (6,) [m/s, rad/s] (base axes) at
  ``acceleration`` [m/s^2] and is held until speedStop / stopL / another command (ur_rtde's
  ``speed_thread`` calls ``speedl`` in a loop, so ``time`` only bounds one call).
- **forceMode** (``force_mode(task_frame, selection, wrench, type, limits)``): along the
  selected axes of the task frame the TCP moves to make the wrench it applies to the
  environment equal ``wrench``: an admittance ``v_i = FORCE_ADMITTANCE * (wrench_i - applied_i)``
  bounded by ``limits[i]`` [m/s or rad/s]; the other axes hold the pose they had when force mode
  started. Only ``type`` 2 (the task frame as given) is modelled; types 1 and 3 are refused
  (logged and ignored), as is a frame that is not finite.

:data:`FORCE_ADMITTANCE` is an assumed figure (UR does not publish its force controller's gains;
``forceModeSetDamping`` defaults to 0.005 on the robot): 2 mm/s per newton settles a
5 kN/m contact in about 0.1 s without overshoot here.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ur_surface.kinematics import URKinematics
from ur_surface_sim.kinematics import pose_to_se3, se3_to_pose

#: servo settings the generators stream with (the stiffest UR allows)
LOOKAHEAD_TIME = 0.03
GAIN = 2000.0
#: [m/s per N] (and rad/s per N m) admittance of the modelled force mode (assumed, see above)
FORCE_ADMITTANCE = 0.002
FORCE_ADMITTANCE_ROT = 0.05


class MotionGenerator:
    """moveJ / speedL / forceMode of one arm, stepped once per controller cycle.

    ``arm`` is a :class:`ur_surface_sim.plant.SimArm`. :meth:`step` returns the servo target
    (6,) for this cycle or None (no generator active).
    """

    def __init__(self, arm, log=print) -> None:
        self.arm = arm
        self.log = log
        self.kind = ""  #: "", "movej", "speedl", "force"
        self._q0 = np.zeros(6)
        self._dq = np.zeros(6)
        self._len = self._s = self._v = 0.0
        self._speed = self._acc = 1.0
        self._twist = np.zeros(6)
        self._twist_cmd = np.zeros(6)
        self._M = pin.SE3.Identity()
        self._frame = pin.SE3.Identity()
        self._sel = np.zeros(6, dtype=bool)
        self._wrench = np.zeros(6)
        self._limits = np.zeros(6)
        self._target = np.zeros(6)
        self._kin = URKinematics(arm.model)  # own model data: the arm's must not be overwritten

    @property
    def active(self) -> bool:
        return bool(self.kind)

    def stop(self) -> None:
        self.kind = ""

    # starting -------------------------------------------------------------------------------
    def move_j(self, q_target: np.ndarray, speed: float, acceleration: float) -> bool:
        arm = self.arm
        q1 = np.asarray(q_target, dtype=float)
        if not (np.all(np.isfinite(q1)) and speed > 0.0 and acceleration > 0.0):
            self.log(f"{arm.name}: moveJ refused: target {q1.tolist()}, speed {speed}, "
                     f"acceleration {acceleration}")
            return False
        lo, hi = arm.kin.q_min, arm.kin.q_max
        if np.any(q1 < lo) or np.any(q1 > hi):
            arm.protective_stop("moveJ target beyond a joint limit")
            return False
        self._kin.set_tcp(arm.kin.tcp_offset_flange)
        self._q0[:] = arm.q
        self._dq[:] = q1 - arm.q
        self._len = float(np.max(np.abs(self._dq)))
        self._s = self._v = 0.0
        self._speed, self._acc = float(speed), float(acceleration)
        self.kind = "movej" if self._len > 1e-12 else ""
        return True

    def speed_l(self, xd_base: np.ndarray, acceleration: float) -> bool:
        xd = np.asarray(xd_base, dtype=float)
        if not (np.all(np.isfinite(xd)) and acceleration > 0.0):
            return False
        if self.kind != "speedl":
            self._twist[:] = 0.0
            self._M = pose_to_se3(self.arm.tcp_pose_base)
        self._twist_cmd[:] = xd
        self._acc = float(acceleration)
        self.kind = "speedl"
        return True

    def force_mode(self, frame_base: np.ndarray, selection: np.ndarray, wrench: np.ndarray,
                   mode: int, limits: np.ndarray) -> bool:
        frame = np.asarray(frame_base, dtype=float)
        if mode != 2 or not np.all(np.isfinite(frame)) or not np.all(np.isfinite(wrench)):
            self.log(f"{self.arm.name}: forceMode type {mode} is not modelled by the fake "
                     "(only type 2): ignored")
            return False
        if self.kind != "force":
            self._M = pose_to_se3(self.arm.tcp_pose_base)
        self._frame = pose_to_se3(frame)
        self._sel[:] = np.asarray(selection) != 0
        self._wrench[:] = wrench
        self._limits[:] = np.abs(limits)
        self.kind = "force"
        return True

    # one cycle ------------------------------------------------------------------------------
    def step(self, dt: float) -> np.ndarray | None:
        """Advance the active generator by ``dt`` [s]; the servo target (6,) or None."""
        if self.kind == "movej":
            return self._step_move_j(dt)
        if self.kind == "speedl":
            return self._step_speed_l(dt)
        if self.kind == "force":
            return self._step_force(dt)
        return None

    def _step_move_j(self, dt: float) -> np.ndarray:
        rem = self._len - self._s
        v = min(self._v + self._acc * dt, self._speed, math.sqrt(max(2.0 * self._acc * rem, 0.0)))
        if v < 1e-12 or rem <= v * dt:
            self._s = self._len
            self.kind = ""
        else:
            self._s += v * dt
        self._v = v
        q = self._q0 + (self._s / self._len) * self._dq
        return self._kin.tcp_pose(q, self._target)

    def _step_speed_l(self, dt: float) -> np.ndarray:
        dv = self._twist_cmd - self._twist
        n = float(np.linalg.norm(dv[:3]) + 0.1 * np.linalg.norm(dv[3:]))
        step = self._acc * dt
        self._twist += dv if n <= step else dv * (step / n)
        self._advance(self._twist, dt)
        return se3_to_pose(self._M, self._target)

    def _step_force(self, dt: float) -> np.ndarray:
        R = self._frame.rotation
        applied_base = -np.asarray(self.arm.wrench_true_base)  # what the tool pushes with
        applied = np.concatenate([R.T @ applied_base[:3], R.T @ applied_base[3:]])
        err = self._wrench - applied
        gains = np.array([FORCE_ADMITTANCE] * 3 + [FORCE_ADMITTANCE_ROT] * 3)
        v_task = np.where(self._sel, np.clip(gains * err, -self._limits, self._limits), 0.0)
        twist = np.concatenate([R @ v_task[:3], R @ v_task[3:]])
        self._advance(twist, dt)
        return se3_to_pose(self._M, self._target)

    def _advance(self, twist_base: np.ndarray, dt: float) -> None:
        M = self._M
        M.translation = M.translation + twist_base[:3] * dt
        M.rotation = pin.exp3(twist_base[3:] * dt) @ M.rotation
