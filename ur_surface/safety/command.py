"""Command limits: the servoL target's step, workspace, deviation and tilt; deadline overruns.

:class:`CommandLimiter` clamps each servoL target to a step and checks it against the
workspace, deviation and tilt limits; :class:`OverrunCounter` counts missed deadlines.
"""

from __future__ import annotations

import math

import numpy as np

from ur_surface.faults import FaultCode
from ur_surface.geometry import (
    quat_wxyz_from_rotvec,
    quat_wxyz_slerp_toward,
    quat_wxyz_z_axis,
    rotvec_from_quat_wxyz,
    vector_angle,
)
from ur_surface.safety._rotation import _all_finite, _quat_from_rotvec
from ur_surface.safety.limits import LimitsConfig

__all__ = ["CommandLimiter", "OverrunCounter"]

_NONE = FaultCode.NONE  # a module global: ``FaultCode.NONE`` costs ~80 ns per look-up


class CommandLimiter:
    """Clamp each servoL target and check it against the workspace, deviation and tilt limits.

    Per tick, relative to the *last command* (so the command never jumps):

    - translation step <= min(max_step_translation, max_tcp_speed * period) [m],
    - rotation step <= min(max_step_rotation, max_tcp_angular_speed * period) [rad] (shortest
      arc, slerp),

    then faults (the target is not sent, ``out`` holds the last command):

    - ``NONFINITE_COMMAND`` target with NaN/inf;
    - ``WORKSPACE`` clamped target or actual position outside the box;
    - ``DEVIATION`` clamped target vs actual position > max_pose_deviation, or orientation >
      max_rotation_deviation;
    - ``TILT`` tool z-axis of the clamped target or of the actual pose > max_tilt from its
      direction at ``reset``.

    ``period`` [s] is the nominal control period.
    """

    def __init__(self, limits: LimitsConfig, period: float) -> None:
        if not (period > 0.0 and math.isfinite(period)):
            raise ValueError(f"period must be a positive number of seconds, got {period!r}")
        self._lim = limits
        self._max_step = min(limits.max_step_translation, limits.max_tcp_speed * period)
        self._max_rot = min(limits.max_step_rotation, limits.max_tcp_angular_speed * period)
        self._lo = tuple(float(v) for v in limits.workspace_min)
        self._hi = tuple(float(v) for v in limits.workspace_max)
        self._last = [0.0] * 6  # the last command, floats (replaced, never changed in place)
        self._last_xyz = (0.0, 0.0, 0.0)
        self._q_last = (1.0, 0.0, 0.0, 0.0)
        self._z_start = (0.0, 0.0, 1.0)
        self._clamped = False
        self._ready = False
        # the angle limits as cosines (angle <= limit <=> cos >= cos(limit) on [0, pi]; a NaN
        # compares False and fails closed): no acos/atan2 per tick
        self._cos_half_rot_dev = math.cos(0.5 * limits.max_rotation_deviation)  # limit <= pi
        self._cos_tilt = math.cos(limits.max_tilt)  # limit <= pi
        self._z_cmd = (0.0, 0.0, 1.0)
        self.deviation = 0.0  #: ``|target - actual|`` position [m] of the last check

    @property
    def tilt(self) -> float:
        """Tilt [rad] of the last checked command's tool z-axis from the start z-axis."""
        return vector_angle(self._z_cmd, self._z_start)

    @property
    def clamped(self) -> bool:
        """True if the last :meth:`limit` reduced the target's step."""
        return self._clamped

    @property
    def last_command(self) -> np.ndarray:
        """The last command written (6,) [m, rad rotvec], base frame (a new array)."""
        return np.array(self._last)

    def reset(self, start_pose_base: np.ndarray) -> FaultCode:
        """Start from ``start_pose_base`` (6,): last command := it, tilt reference := its z-axis.

        Returns ``NONFINITE_POSE`` or ``WORKSPACE`` if the start pose itself is not acceptable.
        """
        self._clamped = False
        if not _all_finite(np.asarray(start_pose_base, dtype=float)):
            self._ready = False
            return FaultCode.NONFINITE_POSE
        self._last = np.broadcast_to(np.asarray(start_pose_base, dtype=float), (6,)).tolist()
        self._last_xyz = (self._last[0], self._last[1], self._last[2])
        self._q_last = _quat_from_rotvec(self._last)
        self._z_start = self._z_cmd = quat_wxyz_z_axis(self._q_last)
        self._ready = True
        return self.check_workspace(self._last)

    def check_workspace(self, pose_base: np.ndarray) -> FaultCode:
        """Check the position of ``pose_base`` (e.g. a move_l target before it is sent).

        Returns ``WORKSPACE`` if it is outside the box or not finite, else ``NONE``.
        """
        for i in range(3):
            v = float(pose_base[i])
            if not (self._lo[i] <= v <= self._hi[i]):  # False for NaN too
                return FaultCode.WORKSPACE
        return _NONE

    def _refuse(self, out: np.ndarray | memoryview, code: FaultCode) -> FaultCode:
        """A refused target: ``out`` is the last command (finite, not to be sent); ``code``."""
        out[0], out[1], out[2], out[3], out[4], out[5] = self._last
        return code

    def limit(self, target_pose_base: np.ndarray | memoryview, actual_pose_base: np.ndarray,
              out: np.ndarray | memoryview, actual_quat: tuple | None = None) -> FaultCode:
        """Write the clamped target into ``out`` (6,) and return the fault, if any.

        ``target_pose_base`` and ``out`` (6,) [m, rad rotvec], base frame: float64 arrays or
        memoryviews of them (the loop passes memoryviews of its log row: cheaper element
        stores). ``actual_quat``: the orientation ``(w, x, y, z)`` of ``actual_pose_base`` if
        the caller has it already (:attr:`SampleGuard.quat`); computed here otherwise. On a
        fault ``out`` is the last command (finite) and must not be sent.
        """
        self._clamped = False
        t = target_pose_base.tolist()
        if not (self._ready and math.isfinite(sum(t))):
            return self._refuse(out, FaultCode.NONFINITE_COMMAND)
        q_target = quat_wxyz_from_rotvec(t[3], t[4], t[5])  # t: floats (tolist)
        if not (q_target[0] == q_target[0] and math.hypot(t[3], t[4], t[5]) <= _MAX_ROTVEC):
            # NaN quaternion (overflow) or an absurd rotation vector
            return self._refuse(out, FaultCode.NONFINITE_COMMAND)
        a = actual_pose_base.tolist()
        q_actual = _quat_from_rotvec(a) if actual_quat is None else actual_quat
        if not (math.isfinite(sum(a)) and q_actual[0] == q_actual[0]):
            return self._refuse(out, FaultCode.NONFINITE_POSE)
        lim = self._lim
        lx, ly, lz = self._last_xyz
        # translation step
        dx, dy, dz = t[0] - lx, t[1] - ly, t[2] - lz
        step = math.hypot(dx, dy, dz)
        if step > self._max_step:
            s = self._max_step / step
            dx, dy, dz = dx * s, dy * s, dz * s
            self._clamped = True
        pos = (lx + dx, ly + dy, lz + dz)
        # rotation step
        q_out, rot_clamped = quat_wxyz_slerp_toward(self._q_last, q_target, self._max_rot)
        # checks on the clamped command and the actual pose
        code = self._check(pos, q_out, a, q_actual, lim)
        if code:
            return self._refuse(out, code)
        # accept
        if rot_clamped:
            t[3], t[4], t[5] = rotvec_from_quat_wxyz(
                q_out, float(t[3]), float(t[4]), float(t[5])
            )  # the equivalent closest to the target's own: no flip near pi
            self._clamped = True
        t[0], t[1], t[2] = pos
        out[0], out[1], out[2], out[3], out[4], out[5] = t
        self._last = t
        self._last_xyz = pos
        self._q_last = q_out
        return _NONE

    def _check(self, pos, q_out, a, q_actual, lim: LimitsConfig) -> FaultCode:
        (lx, ly, lz), (hx, hy, hz) = self._lo, self._hi
        px, py, pz = pos
        ax, ay, az = a[0], a[1], a[2]
        if not (lx <= px <= hx and ly <= py <= hy and lz <= pz <= hz
                and lx <= ax <= hx and ly <= ay <= hy and lz <= az <= hz):
            return FaultCode.WORKSPACE
        self.deviation = math.hypot(px - ax, py - ay, pz - az)
        # rotation deviation: 2 acos|q_out . q_actual| <= max_rotation_deviation
        d = abs(q_out[0] * q_actual[0] + q_out[1] * q_actual[1] + q_out[2] * q_actual[2]
                + q_out[3] * q_actual[3])
        if not (self.deviation <= lim.max_pose_deviation and d >= self._cos_half_rot_dev):
            return FaultCode.DEVIATION
        # tilt of the command's and the actual tool z-axis from the start z-axis (the actual
        # one is quat_wxyz_z_axis(q_actual), spelt out: one call less per tick)
        sx, sy, sz = self._z_start
        cx, cy, cz = self._z_cmd = quat_wxyz_z_axis(q_out)
        w, x, y, z = q_actual
        zx, zy, zz = 2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y)
        c = self._cos_tilt
        if not (cx * sx + cy * sy + cz * sz >= c and zx * sx + zy * sy + zz * sz >= c):
            return FaultCode.TILT
        return _NONE


#: longest rotation vector accepted in a target [rad]: UR and scipy give at most pi; our own
#: clamped output at most 2 pi (the representation closest to the target's)
_MAX_ROTVEC = 2.0 * math.pi + 1e-6


# --- deadline overruns ----------------------------------------------------------------------


class OverrunCounter:
    """``max_consecutive_overruns`` missed deadlines in a row is ``DEADLINE_OVERRUNS``.

    :attr:`total` counts all misses since :meth:`reset`, :attr:`consecutive` the current run.
    """

    def __init__(self, limits: LimitsConfig) -> None:
        self._max = limits.max_consecutive_overruns
        self.consecutive = 0
        self.total = 0

    def reset(self) -> None:
        """Forget the counts (a new run)."""
        self.consecutive = 0
        self.total = 0

    def tick(self, missed: bool) -> FaultCode:
        """Count one tick (``missed``: its deadline was missed); the fault, if any."""
        if not missed:
            self.consecutive = 0
            return _NONE
        self.consecutive += 1
        self.total += 1
        if self.consecutive >= self._max:
            return FaultCode.DEADLINE_OVERRUNS
        return _NONE
