"""The simulated arm's motion per world step: IK tracking, the lookahead filter, moveL, stops,
kinematics (the steps of :meth:`ur_surface_sim.plant.SimArm.step_motion`).

:class:`ArmMotion` is the base of :class:`~ur_surface_sim.plant.SimArm`, which sets up the
state these steps use in its ``__init__``.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from ur_surface.drivers.base import RuntimeState
from ur_surface_sim.plant.state import (
    _I_MODE,
    _I_RBITS,
    _I_RUN,
    _I_SBITS,
    _I_SMODE,
    _I_SPEED_SCALING,
    Motion,
    SafetyMode,
)

__all__ = ["ArmMotion"]

_IDLE, _SERVO, _MOVE = Motion.IDLE, Motion.SERVO, Motion.MOVE
_NORMAL = int(SafetyMode.NORMAL)
_PLAYING = int(RuntimeState.PLAYING)

_dgesv = lapack.dgesv
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_LOCAL = pin.ReferenceFrame.LOCAL


class ArmMotion:
    """The per-step motion of one simulated arm (see the module docstring)."""

    # --- per step --------------------------------------------------------------------------
    def _within_limits(self, q: np.ndarray) -> bool:
        for v, (lo, hi) in zip(q.tolist(), self._q_limits, strict=True):  # noqa: SIM110 (faster)
            if not lo <= v <= hi:  # False for NaN too
                return False
        return True

    def _ik_track(self) -> bool:
        """Warm-started Newton / damped-least-squares steps of ``q_cmd`` towards the target.

        Error: the body twist ``log6(M(q_cmd)^-1 M_target)`` with the TCP Jacobian in the TCP
        frame. One plain Newton step per tick while the error is below 1 mm (its residual is
        second order, < 1e-6 m, and is measured at the next tick); damped steps, up to five,
        when the target jumped. False when the residual stays above ``reach_tolerance``
        (position and rotation [rad] counted together): out of reach or singular.
        """
        model, data, q, tcp = self._model, self._data, self.q_cmd, self._tcp_id
        M_tcp, M_target = self._M_tcp, self._M_target
        e2 = 0.0
        for _ in range(5):
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacement(model, data, tcp)
            J = pin.getFrameJacobian(model, data, tcp, _LOCAL)
            err = pin.log6(M_tcp.actInv(M_target)).np
            e2 = float(err.dot(err))
            if e2 < 1e-6:  # < 1 mm: one Newton step
                _, _, x, info = _dgesv(J, err)
                if info != 0:
                    return False
                q += x
                return True
            JJt = J @ J.T  # damped least squares, robust near singularities
            JJt.flat[::7] += self._ik_damping
            x = _dgesv(JJt, err)[2]
            np.dot(J.T, x, out=self._dq)
            q += self._dq
        return math.sqrt(e2) < self._reach_tolerance

    def _filter_matrix(self, dt: float, T: float) -> np.ndarray:
        """(4, 3): [q1', q', qd1', qd'] = phi @ [q_cmd, q1, q] for two lags of T/2 each."""
        if self._phi_key != (dt, T):
            a = 1.0 - math.exp(-2.0 * dt / T) if T > 0 else 1.0
            b = 1.0 - a
            self._phi[:] = [
                [a, b, 0.0],
                [a * a, a * b, b],
                [a / dt, -a / dt, 0.0],
                [a * a / dt, a * b / dt, -a / dt],
            ]
            self._phi_key = (dt, T)
        return self._phi

    def step_motion(self, dt: float) -> None:
        """Advance the motion generator and kinematics by ``dt`` [s] of world time."""
        t = self.t = self.t + dt
        if (
            t - self._watchdog_last > self._watchdog_period
            and not self._watchdog_suspended
            and self.runtime_state == _PLAYING
        ):
            self.stop_program("watchdog: not kicked in time")
        motion = self.motion
        if motion is _IDLE:
            if self._moving:
                self.qd.fill(0.0)
                self.qd1.fill(0.0)
                self.tcp_speed_base.fill(0.0)
                self._moving = False
            return
        self._moving = True
        if motion is _SERVO:
            if not self._ik_track():
                self.protective_stop("servoL target out of reach")
                self._stop_step(dt)
            elif not self._within_limits(self.q_cmd):
                self.protective_stop("servoL target beyond a joint limit")
                self._stop_step(dt)
            else:
                if dt != self._phi_dt:  # dt, lookahead_time, gain or the speed slider changed
                    params = self.params
                    T = (params.lookahead_factor * self.lookahead_time
                         + params.gain_factor / self.gain)
                    scale = self.speed_scaling  # the trajectory's time runs slower: T / scale
                    self._filter_matrix(dt, T / scale if scale > 0.0 else math.inf)
                    self._phi_dt = dt
                tmp = self._tmp46
                np.dot(self._phi, self._q_in, out=tmp)
                self._q_out[:] = tmp
        elif motion is _MOVE:
            self._q_prev[:] = self.q
            self._move_step(dt * self.speed_scaling)  # the profile in the program's time
            self._rate_from_prev(dt)
        else:
            self._stop_step(dt)
        if self.safety_mode == _NORMAL:
            qd = self.qd.tolist()
            if max(map(abs, qd)) > self._qd_max_min:  # cheap pre-check, then per joint
                for i, v in enumerate(qd):
                    if abs(v) > self._qd_max[i]:
                        self.protective_stop(f"joint {i + 1} speed {v:.2f} rad/s over its limit")
                        break
        self._update_kinematics()

    def _rate_from_prev(self, dt: float) -> None:
        np.subtract(self.q, self._q_prev, out=self.qd)
        self.qd *= 1.0 / dt
        self.qd1[:] = self.qd
        self.q1[:] = self.q

    def _move_step(self, dt: float) -> None:
        # trapezoidal profile on the path parameter s in [0, len]; dt: program time (scaled)
        if dt <= 0.0:  # the speed slider at 0: the program's time stands still
            return
        rem = self._mv_len - self._mv_s
        v_brake = math.sqrt(max(2.0 * self._mv_acc * rem, 0.0))
        v = min(self._mv_v + self._mv_acc * dt, self._mv_speed, v_brake)
        if v < 1e-9 or rem <= v * dt:
            self._mv_s = self._mv_len
            done = True
        else:
            self._mv_s += v * dt
            done = False
        self._mv_v = v
        s = self._mv_s / self._mv_len
        self._M_target = pin.SE3(self._mv_R0 @ pin.exp3(s * self._mv_w),
                                 self._mv_p0 + s * self._mv_dp)
        if not self._ik_track():
            self.protective_stop("moveL path out of reach")
            return
        self.q[:] = self.q_cmd
        if done:
            self.motion = Motion.IDLE

    def _stop_step(self, dt: float) -> None:
        """Decelerate: scale the joint velocity so the TCP speed drops by decel * dt."""
        self._q_prev[:] = self.q
        sp = self.tcp_speed_base.tolist()
        v_lin = math.sqrt(sp[0] ** 2 + sp[1] ** 2 + sp[2] ** 2)
        v_ang = math.sqrt(sp[3] ** 2 + sp[4] ** 2 + sp[5] ** 2)
        v = max(v_lin, 0.1 * v_ang)  # rotation counted at a 0.1 m lever
        dv = self._stop_decel * dt
        if v > dv:
            self.q += ((v - dv) / v * dt) * self.qd
        else:
            self.motion = Motion.IDLE
        self._rate_from_prev(dt)
        self.q_cmd[:] = self.q

    def _update_kinematics(self) -> None:
        """FK + TCP Jacobian at the actual q: pose, speed, flange and tool tip (base frame)."""
        model, data = self._model, self._data
        pin.computeJointJacobians(model, data, self.q)
        pin.updateFramePlacements(model, data)
        J = pin.getFrameJacobian(model, data, self._tcp_id, _LWA)
        self._pose_pos[:] = self._tcp_t
        self._pose_rot[:] = pin.log3(self._tcp_R)
        J.dot(self.qd, out=self.tcp_speed_base)

    @property
    def R_tcp_base(self) -> np.ndarray:  # noqa: N802 (the project's frame naming)
        """TCP rotation (3, 3), columns = TCP axes in base coordinates (a live view)."""
        return self._tcp_R

    # --- state record ----------------------------------------------------------------------
    def _write_state(self) -> None:
        """Refresh the scalars of :attr:`state`; its vectors are the arm's own arrays."""
        v = self.state.vec
        v[0] = self.t
        v[_I_MODE] = self.robot_mode
        v[_I_SMODE] = self.safety_mode
        v[_I_SBITS] = self.safety_status_bits
        v[_I_RUN] = self.runtime_state
        v[_I_RBITS] = self.robot_status_bits
        v[_I_SPEED_SCALING] = self.speed_scaling
